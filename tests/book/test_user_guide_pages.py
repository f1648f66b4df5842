"""The user-guide chapters document the tools as they are: every flag the tools accept is on its page.

* running_experiments (en and zh) mentions every flag of the launcher (``spinup_lite/run.py``): its
  shorthand flags and what they stand for, its configuration flags, ``--resume`` and ``--help``, plus every
  algorithm and subcommand it accepts. An algorithm's own arguments are covered by its ``--help`` output,
  which the page executes, so they are not listed here.
* plotting mentions every option of the ``plot`` command's parser, experiment_outputs every option of
  ``test_policy``'s parser.
* experiment_outputs' table of progress.txt columns says, for each column, which algorithms log it; the
  test trains every algorithm for one tiny epoch and compares the table with the columns really written.

The flag lists are read from the code, so a new flag fails this test until its page mentions it.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
BOOK = REPO_ROOT / "book"
LANGUAGES = ("en", "zh")


def page_text(language: str, name: str) -> str:
    return (BOOK / language / f"{name}.md").read_text(encoding="utf-8")


def mentions(text: str, option: str) -> bool:
    """Whether ``option`` (e.g. ``-l``, ``--ac_kwargs:hidden_sizes``) occurs as a whole word in ``text``:
    ``-l`` inside ``--legend`` or ``--hid`` inside ``--hidden`` does not count."""
    return re.search(r"(?<![\w:-])" + re.escape(option) + r"(?![\w:-])", text) is not None


def launcher_flags() -> list[str]:
    """Every flag ``python -m spinup_lite.run`` itself gives a meaning to, read from spinup_lite/run.py."""
    from spinup_lite import run

    names = set(run.FLAG_ALIASES) | set(run.FLAG_ALIASES.values()) | set(run.CONFIG_FLAGS)
    assert {"env", "hid", "act", "cpu", "exp_name", "data_dir", "datestamp"} <= names, (
        "spinup_lite/run.py no longer names its shorthand and configuration flags in FLAG_ALIASES and "
        "CONFIG_FLAGS; update this test to read them from where they are now")
    return sorted("--" + name for name in names) + ["--resume", "--help"]


def parser_options(module_name: str) -> list[str]:
    """Every option string (``-l``, ``--legend``, ...) of a subcommand's argparse parser."""
    import importlib

    parser = importlib.import_module(module_name).build_parser()
    return sorted({option for action in parser._actions for option in action.option_strings})


def test_the_flag_lists_are_not_empty():
    assert len(launcher_flags()) >= 10
    assert {"--legend", "--count", "--smooth", "--save"} <= set(parser_options("spinup_lite.utils.plot"))
    assert {"--len", "--video", "--deterministic"} <= set(parser_options("spinup_lite.utils.test_policy"))


def test_mentions_matches_whole_flags_only():
    assert mentions("use `--hid [32]`", "--hid")
    assert not mentions("use `--hidden_sizes`", "--hid")
    assert not mentions("--legend", "-l")
    assert mentions("`-l`, `--legend`", "-l")
    assert not mentions("--ac_kwargs:hidden_sizes", "--ac_kwargs")


@pytest.mark.parametrize("language", LANGUAGES)
def test_running_experiments_mentions_every_launcher_flag(language):
    import spinup_lite
    from spinup_lite import run

    text = page_text(language, "running_experiments")
    missing = [flag for flag in launcher_flags() if not mentions(text, flag)]
    assert not missing, f"book/{language}/running_experiments.md never mentions the launcher flags {missing}"
    words = list(spinup_lite.ALGOS) + list(run.SUBCOMMANDS)
    missing = [word for word in words if f"`{word}`" not in text]
    assert not missing, f"book/{language}/running_experiments.md never names {missing} (in backticks)"
    assert "ppo --help" in text, f"book/{language}/running_experiments.md must run an algorithm's --help"


@pytest.mark.parametrize("language", LANGUAGES)
def test_plotting_mentions_every_plot_option(language):
    text = page_text(language, "plotting")
    missing = [option for option in parser_options("spinup_lite.utils.plot") if not mentions(text, option)]
    assert not missing, f"book/{language}/plotting.md never mentions the plot options {missing}"


@pytest.mark.parametrize("language", LANGUAGES)
def test_experiment_outputs_mentions_every_test_policy_option(language):
    text = page_text(language, "experiment_outputs")
    options = parser_options("spinup_lite.utils.test_policy")
    missing = [option for option in options if not mentions(text, option)]
    assert not missing, f"book/{language}/experiment_outputs.md never mentions the test_policy options {missing}"


# ----------------------------------------------------------------------------------------------------------
# The table of progress.txt columns
# ----------------------------------------------------------------------------------------------------------

STATISTICS = ("Average", "Std", "Max", "Min")
ALL_WORDS = {"all", "全部"}


def column_table(language: str) -> dict[str, tuple[set[str], set[str]]]:
    """The table of experiment_outputs: base name -> (columns it stands for, algorithms that log it).

    A row looks like ``| `EpRet` (Average, Std, Max, Min) | meaning | all |`` or, in Chinese,
    ``| `EpRet`（Average、Std、Max、Min） | 含义 | 全部 |``; a first cell may name several base names.
    """
    import spinup_lite

    table = {}
    for line in page_text(language, "experiment_outputs").splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) != 3 or not cells[0].startswith("`") or "." in cells[0]:
            continue                                  # not a row of the column table (e.g. file names)
        bases = re.findall(r"`(\w+)`", cells[0])
        statistics = re.findall(r"\b(" + "|".join(STATISTICS) + r")\b", cells[0])
        if cells[2] in ALL_WORDS:
            algos = set(spinup_lite.ALGOS)
        else:
            algos = {word.lower() for word in re.findall(r"[A-Z][A-Z0-9]+", cells[2])}
        for base in bases:
            columns = {statistic + base for statistic in statistics} if statistics else {base}
            # A lone "(Average)" means the column is written as the bare name, e.g. EpLen.
            if statistics == ["Average"]:
                columns = {base}
            table[base] = (columns, algos)
    return table


def tiny_run_columns(algo: str, tmp_path: Path, **extra) -> list[str]:
    """Train ``algo`` for one very small epoch and return the header of its progress.txt."""
    import gymnasium as gym

    import spinup_lite

    on_policy = algo in spinup_lite.ON_POLICY
    env_id = "CartPole-v1" if on_policy or algo == "dqn" else "Pendulum-v1"
    if algo == "dqn":
        kwargs = dict(steps_per_epoch=60, learning_starts=30, batch_size=16, num_test_episodes=1, max_ep_len=30)
    elif on_policy:
        kwargs = dict(steps_per_epoch=100, train_v_iters=2)
        if algo == "ppo":
            kwargs["train_pi_iters"] = 2
    else:
        kwargs = dict(steps_per_epoch=60, start_steps=30, batch_size=16, num_test_episodes=1, max_ep_len=30)
    kwargs.update(extra, epochs=1, ac_kwargs=dict(hidden_sizes=(8,)))
    out = tmp_path / (algo + "".join(f"_{key}" for key in extra))
    with contextlib.redirect_stdout(io.StringIO()):
        getattr(spinup_lite, algo)(lambda: gym.make(env_id), logger_kwargs=dict(output_dir=str(out)), **kwargs)
    return (out / "progress.txt").read_text().splitlines()[0].split("\t")


@pytest.fixture(scope="module")
def logged_columns(tmp_path_factory):
    """algorithm (and 'sac' with alpha='auto') -> the columns of its progress.txt."""
    import spinup_lite

    tmp_path = tmp_path_factory.mktemp("columns")
    columns = {algo: tiny_run_columns(algo, tmp_path) for algo in spinup_lite.ALGOS}
    columns["sac_auto_alpha"] = tiny_run_columns("sac", tmp_path, alpha="auto")
    return columns


@pytest.mark.parametrize("language", LANGUAGES)
def test_progress_column_table_matches_the_logged_columns(language, logged_columns):
    table = column_table(language)
    assert len(table) >= 15, f"book/{language}/experiment_outputs.md: the table of columns was not found"
    for run, header in logged_columns.items():
        algo = run.split("_")[0]
        documented = set()
        for base, (columns, algos) in table.items():
            if algo in algos:
                documented |= columns
        optional = table.get("Alpha", (set(), set()))[0] if run == "sac" else set()
        logged = set(header)
        assert logged <= documented, (
            f"book/{language}/experiment_outputs.md: {run} logs {sorted(logged - documented)}, which the table "
            f"does not list for {algo.upper()}")
        assert documented - optional <= logged, (
            f"book/{language}/experiment_outputs.md: the table says {algo.upper()} logs "
            f"{sorted(documented - optional - logged)}, but {run}'s progress.txt has no such column")
