"""Helpers for the course's pages: the page's language, Chinese-capable plots, and training runs that
are kept and reused.

Every chapter exists in English (``book/en``) and Chinese (``book/zh``) with byte-identical code cells,
and is also a notebook (``notebooks/en``, ``notebooks/zh``). A page learns its language from the folder it
runs in, so the same code draws English labels on the English page and Chinese labels on the Chinese one::

    from spinup_lite.book import tr
    plt.xlabel(tr("environment steps", "环境步数"))

Training in a page goes through :func:`train_once`: the first execution trains and keeps the run folder
under ``data/book/NAME`` at the root of the course; any later execution of the same call, with the same
code of ``spinup_lite``, reuses that folder and prints the same training log again. The English and the
Chinese page (and the notebook test and the book build, which execute every page once each) therefore
share one training run instead of repeating it four times, while everything a cell prints or draws still
comes from that run.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import io
import json
import os
import shutil
import sys
import tempfile
import unicodedata
from pathlib import Path
from typing import Callable

LANGUAGES = ("en", "zh")
CJK_FONT = "Noto Sans CJK SC"  # Debian's fonts-noto-cjk; scripts/system_deps.sh installs it
PACKAGE_DIR = Path(__file__).resolve().parent


def language() -> str:
    """``'en'`` or ``'zh'``: ``SPINUP_LITE_LANG`` if set, else the name of the folder the page runs in
    (``book/zh`` or ``notebooks/zh`` give ``'zh'``); English anywhere else."""
    chosen = os.environ.get("SPINUP_LITE_LANG", "").strip().lower() or Path.cwd().name
    return chosen if chosen in LANGUAGES else "en"


def tr(en: str, zh: str) -> str:
    """The text for the page's language: ``tr("return", "回报")``."""
    return zh if language() == "zh" else en


def display_width(text) -> int:
    """How many terminal columns ``str(text)`` takes in a monospaced font: two for each wide or full-width
    character (Han characters, full-width punctuation such as ``，`` and ``（``), one for everything else.
    ``len()`` counts characters, so a table padded with it loses its columns as soon as a cell holds Chinese."""
    return sum(2 if unicodedata.east_asian_width(ch) in "WF" else 1 for ch in str(text))


def pad(text, width: int, align: str = "<") -> str:
    """``str(text)`` padded with spaces to ``width`` display columns (see :func:`display_width`):
    ``align`` is ``"<"`` (left), ``">"`` (right) or ``"^"`` (centre), as in a format spec. Text wider than
    ``width`` is returned whole, never cut."""
    if align not in ("<", ">", "^"):
        raise ValueError(f"pad: align must be '<', '>' or '^', not {align!r}")
    text = str(text)
    gap = max(0, width - display_width(text))
    if align == "<":
        return text + " " * gap
    if align == ">":
        return " " * gap + text
    return " " * (gap // 2) + text + " " * (gap - gap // 2)


def format_table(rows, align=None, sep: str = "  ") -> str:
    """Rows of cells (the first row may be the header) as aligned text: each column as wide as its widest
    cell in display columns, so that English and Chinese cells line up alike. ``align`` is one character per
    column (``"<"``, ``">"``, ``"^"``; default: left for the first column, right for the others). Cells are
    formatted with ``str()``: format numbers before passing them in. Returns the lines joined by newlines,
    without trailing spaces."""
    rows = [[str(cell) for cell in row] for row in rows]
    if not rows:
        return ""
    columns = max(len(row) for row in rows)
    rows = [row + [""] * (columns - len(row)) for row in rows]
    align = align or "<" + ">" * (columns - 1)
    if len(align) != columns:
        raise ValueError(f"format_table: align has {len(align)} characters for {columns} columns")
    widths = [max(display_width(row[i]) for row in rows) for i in range(columns)]
    return "\n".join(sep.join(pad(cell, widths[i], align[i]) for i, cell in enumerate(row)).rstrip()
                     for row in rows)


def use_cjk_font() -> None:
    """Let matplotlib draw Chinese text: Latin glyphs from DejaVu Sans, CJK glyphs from Noto Sans CJK SC.

    The one place where the course sets plot fonts. matplotlib (3.6+) falls back glyph by glyph along
    ``font.sans-serif``; without a CJK font installed it warns "Glyph ... missing" and draws boxes.
    """
    import matplotlib
    from matplotlib import font_manager

    if not any(font.name == CJK_FONT for font in font_manager.fontManager.ttflist):
        # matplotlib's font list was cached before the font was installed: add it from the system's fonts.
        for path in font_manager.findSystemFonts():
            if "NotoSansCJK" in Path(path).name:
                font_manager.fontManager.addfont(path)
    families = list(matplotlib.rcParams["font.sans-serif"])
    for name in (CJK_FONT, "DejaVu Sans"):
        if name in families:
            families.remove(name)
    matplotlib.rcParams["font.sans-serif"] = ["DejaVu Sans", CJK_FONT, *families]
    # Glyph fallback walks font.family itself, so name both fonts there (a generic "sans-serif" would
    # resolve to DejaVu Sans alone).
    matplotlib.rcParams["font.family"] = ["DejaVu Sans", CJK_FONT]
    matplotlib.rcParams["axes.unicode_minus"] = False  # the CJK font has no U+2212 minus sign


def course_root() -> Path | None:
    """The root of the course repository above the current folder (it holds ``_toc.yml`` and
    ``spinup_lite/``), or None when the pages run elsewhere."""
    for folder in (Path.cwd(), *Path.cwd().parents):
        if (folder / "_toc.yml").is_file() and (folder / "spinup_lite").is_dir():
            return folder
    return None


def book_data(name: str) -> Path:
    """The committed data folder ``book/data/NAME``, found from wherever a page runs."""
    root = course_root()
    folder = root / "book" / "data" / name if root else None
    if folder is None or not folder.is_dir():
        raise FileNotFoundError(f"book/data/{name} not found: run the page from inside the course repository")
    return folder


def _package_fingerprint() -> str:
    """A hash of the source files of spinup_lite that training runs (all but the autograder and the
    stand-alone examples): a run made by older code is never reused."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        if path.relative_to(PACKAGE_DIR).parts[0] in ("grade", "examples"):
            continue
        digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _runs_dir() -> Path:
    override = os.environ.get("SPINUP_LITE_BOOK_RUNS")
    if override:
        return Path(override)
    root = course_root()
    return (root / "data" / "book") if root else Path.cwd() / "data" / "book"


class _Tee(io.TextIOBase):
    """Writes to several streams at once (the cell's output and the saved log)."""

    def __init__(self, *streams):
        self.streams = streams

    def write(self, text):
        for stream in self.streams:
            stream.write(text)
        return len(text)

    def flush(self):
        for stream in self.streams:
            stream.flush()


def train_once(name: str, train: Callable, env_id: str, quiet: bool = False, bugs: tuple = (), **kwargs) -> Path:
    """Run ``train(lambda: gym.make(env_id), logger_kwargs=..., **kwargs)`` once and return its run folder.

    Args:
        name: the run's folder name under ``data/book/`` (unique per page and run).
        train: a training function of ``spinup_lite`` (``ppo``, ``sac``, ...).
        env_id: a Gymnasium id, e.g. ``"CartPole-v1"``.
        quiet: do not print the training log (it is still saved as ``stdout.txt`` in the run folder).
        bugs: names of bug switches of :mod:`spinup_lite.debug.bugs` to turn on for this run (the debugging
            atlas's runs); they are part of the run's key, so a bugged and a healthy run are never mixed up.
        **kwargs: the training function's arguments (``epochs``, ``seed``, ``ac_kwargs``, ...).

    The run is reused when a finished run of the same call (same function, environment and arguments)
    made by the same code of ``spinup_lite`` is there already; otherwise it trains from scratch. Two
    processes asking for the same run at once (the en and zh notebooks) train it once: the second waits.
    """
    import gymnasium as gym
    import torch

    from spinup_lite.debug import bugs as bug_switches

    bugs = sorted(bug_switches.check_names(bugs))   # a misspelt name fails here, before anything trains
    call = {"train": f"{train.__module__}.{train.__qualname__}", "env_id": env_id,
            "kwargs": {key: repr(value) for key, value in sorted(kwargs.items())},
            "code": _package_fingerprint()}
    if bugs:
        call["bugs"] = bugs   # only when set: the keys of the book's existing (healthy) runs stay as they were
    key = hashlib.sha256(json.dumps(call, sort_keys=True).encode()).hexdigest()
    run_dir = _runs_dir() / name
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    done_file, log_file = run_dir / "train_once.json", run_dir / "stdout.txt"
    with open(run_dir.parent / f".{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        finished = done_file.is_file() and json.loads(done_file.read_text()).get("key") == key
        if finished:
            if not quiet:
                sys.stdout.write(log_file.read_text(encoding="utf-8"))
            return run_dir
        shutil.rmtree(run_dir, ignore_errors=True)
        run_dir.mkdir(parents=True)
        with open(log_file, "w", encoding="utf-8") as log:
            out = log if quiet else _Tee(sys.stdout, log)
            threads = torch.get_num_threads()
            torch.set_num_threads(1)  # the page's networks are small: one thread is faster and steadier
            try:
                with contextlib.redirect_stdout(out), bug_switches.switched_on(*bugs):
                    train(lambda: gym.make(env_id),
                          logger_kwargs=dict(output_dir=str(run_dir), exp_name=name), **kwargs)
            finally:
                torch.set_num_threads(threads)
        done_file.write_text(json.dumps({"key": key, **call}, indent=1))
    return run_dir


# The icons of matplotlib's animation player (to_jshtml) come from Font Awesome on a CDN, which the
# course's offline site must not load: the same buttons as plain Unicode symbols.
_PLAYER_ICONS = {"fa fa-minus": "\u2212", "fa fa-fast-backward": "\u23ee", "fa fa-step-backward": "\u23f4",
                 "fa fa-play fa-flip-horizontal": "\u25c0", "fa fa-pause": "\u23f8", "fa fa-play": "\u25b6",
                 "fa fa-step-forward": "\u23f5", "fa fa-fast-forward": "\u23ed", "fa fa-plus": "+"}


def offline_player(animation, **kwargs) -> str:
    """``animation.to_jshtml(**kwargs)`` without the stylesheet it fetches from a CDN: the frames, the slider
    and the buttons work in a browser with no network and no kernel (the static site)."""
    import re

    html = animation.to_jshtml(**kwargs)
    html = re.sub(r'<link rel="stylesheet"\s+href="https?://[^"]*font-awesome[^"]*">', "", html)
    for icon, symbol in _PLAYER_ICONS.items():
        html = html.replace(f'<i class="{icon}"></i>', symbol)
    if "://" in re.sub(r"data:[^\"']*", "", html).split("<script", 1)[0]:
        raise RuntimeError("the animation player still links to another host")
    return html


def record_gif(run_dir: Path | str, max_ep_len: int = 200, seed: int = 0, deterministic: bool = True,
               file_name: str = "agent.gif"):
    """Record one episode of the policy saved in ``run_dir`` as ``run_dir/file_name`` (kept, like the
    run) and return it as an image to show in the page, with the episode's return and length."""
    from IPython.display import Image

    from .utils.test_policy import load_policy, prepare_mujoco_offscreen, read_env_description, run_policy

    run_dir = Path(run_dir)
    gif, summary = run_dir / file_name, run_dir / (file_name + ".json")
    # Like train_once: two pages (en and zh) asking at once record the episode once, the second waits.
    with open(run_dir.parent / f".{run_dir.name}.{file_name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (gif.is_file() and summary.is_file()):
            with tempfile.TemporaryDirectory() as test_dir, contextlib.redirect_stdout(io.StringIO()), \
                    contextlib.redirect_stderr(io.StringIO()):
                prepare_mujoco_offscreen(read_env_description(str(run_dir))["id"])
                env, get_action = load_policy(str(run_dir), deterministic=deterministic,
                                              render_mode="rgb_array")
                returns, lengths = run_policy(env, get_action, max_ep_len=max_ep_len, num_episodes=1,
                                              render=False, video=str(gif), seed=seed, output_dir=test_dir)
                env.close()
            summary.write_text(json.dumps({"return": float(returns[0]), "length": int(lengths[0])}))
    episode = json.loads(summary.read_text())
    return Image(filename=str(gif)), episode["return"], episode["length"]


use_cjk_font()
