"""spinup_lite.book: the page's language, and train_once reusing a page's training run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from spinup_lite import book

CALLS = []


def fake_train(env_fn, logger_kwargs, epochs=1, seed=0):
    """Stands in for a training function: records the call, prints a log line, writes progress.txt."""
    env = env_fn()
    CALLS.append((env.spec.id, epochs, seed))
    env.close()
    print(f"training {epochs} epochs, seed {seed}")
    Path(logger_kwargs["output_dir"], "progress.txt").write_text("Epoch\n0\n")


@pytest.fixture
def runs(tmp_path, monkeypatch):
    monkeypatch.setenv("SPINUP_LITE_BOOK_RUNS", str(tmp_path / "runs"))
    CALLS.clear()
    return tmp_path / "runs"


@pytest.mark.parametrize("folder, expected", [("zh", "zh"), ("en", "en"), ("elsewhere", "en")])
def test_language_comes_from_the_folder_the_page_runs_in(tmp_path, monkeypatch, folder, expected):
    monkeypatch.delenv("SPINUP_LITE_LANG", raising=False)
    (tmp_path / folder).mkdir()
    monkeypatch.chdir(tmp_path / folder)
    assert book.language() == expected
    assert book.tr("return", "回报") == ("回报" if expected == "zh" else "return")


def test_language_can_be_chosen_by_environment_variable(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SPINUP_LITE_LANG", "zh")
    assert book.tr("return", "回报") == "回报"


def test_train_once_trains_then_reuses_the_run_and_replays_its_log(runs, capsys):
    first = book.train_once("page_run", fake_train, "CartPole-v1", epochs=2, seed=3)
    assert first == runs / "page_run" and (first / "progress.txt").is_file()
    assert CALLS == [("CartPole-v1", 2, 3)]
    assert capsys.readouterr().out == "training 2 epochs, seed 3\n"

    again = book.train_once("page_run", fake_train, "CartPole-v1", epochs=2, seed=3)
    assert again == first and len(CALLS) == 1, "the same call must reuse the finished run"
    assert capsys.readouterr().out == "training 2 epochs, seed 3\n", "a reused run prints the same log"
    assert json.loads((first / "train_once.json").read_text())["env_id"] == "CartPole-v1"


def test_train_once_retrains_when_the_call_changes_or_the_run_is_unfinished(runs, capsys):
    book.train_once("page_run", fake_train, "CartPole-v1", quiet=True, epochs=1)
    book.train_once("page_run", fake_train, "CartPole-v1", quiet=True, epochs=2)
    assert [epochs for _, epochs, _ in CALLS] == [1, 2]
    (runs / "page_run" / "train_once.json").unlink()  # as if the process had died while training
    book.train_once("page_run", fake_train, "CartPole-v1", quiet=True, epochs=2)
    assert len(CALLS) == 3
    assert capsys.readouterr().out == "", "quiet=True prints nothing"
    assert (runs / "page_run" / "stdout.txt").read_text() == "training 2 epochs, seed 0\n"


def test_train_once_key_includes_the_package_code(runs, monkeypatch):
    book.train_once("page_run", fake_train, "CartPole-v1", quiet=True)
    monkeypatch.setattr(book, "_package_fingerprint", lambda: "changed code")
    book.train_once("page_run", fake_train, "CartPole-v1", quiet=True)
    assert len(CALLS) == 2, "a run made by other code of spinup_lite must not be reused"


def test_book_data_finds_committed_data_from_a_page_folder(monkeypatch):
    monkeypatch.chdir(Path(__file__).resolve().parents[1] / "book" / "zh")
    assert book.book_data("ex2_1").is_dir()
    with pytest.raises(FileNotFoundError, match="book/data/no_such_data"):
        book.book_data("no_such_data")


def test_offline_player_loads_nothing_from_another_host():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation

    fig, ax = plt.subplots()
    animation = FuncAnimation(fig, lambda frame: ax.plot([0, frame]), frames=[1, 2])
    html = book.offline_player(animation, default_mode="once")
    plt.close(fig)
    assert "font-awesome" in animation.to_jshtml(), "matplotlib's player no longer uses the CDN icons"
    assert "://" not in html.split("<img", 1)[0] and "font-awesome" not in html
    assert "\u25b6" in html and 'class="fa' not in html  # the play button as a Unicode symbol


def test_display_width_counts_han_and_full_width_punctuation_as_two_columns():
    assert book.display_width("ppo") == 3
    assert book.display_width("同轨") == 4
    assert book.display_width("算法（a）") == 9
    assert book.display_width(12.5) == 4


def test_pad_aligns_by_display_width_and_never_cuts():
    assert book.pad("同轨", 6) == "同轨  "
    assert book.pad("同轨", 6, ">") == "  同轨"
    assert book.pad("同", 5, "^") == " 同  "
    assert book.pad("太长的文字", 4) == "太长的文字"
    with pytest.raises(ValueError, match="align"):
        book.pad("x", 3, "=")


def test_format_table_lines_up_chinese_and_english_cells():
    table = book.format_table([("算法", "类别", "epochs"), ("ppo", "同轨", 50), ("sac", "off-policy", 100)],
                              align="<<>")
    lines = table.split("\n")
    assert lines == ["算法  类别        epochs",
                     "ppo   同轨            50",
                     "sac   off-policy     100"]
    # every column ends at the same display column on every line
    assert len({book.display_width(line) for line in lines}) == 1
    assert book.format_table([("a", "b")], align="<<") == "a  b"
    # by default the first column is left-aligned and the others right-aligned (numbers)
    assert book.format_table([("类别", "n"), ("a", 10)]) == "类别   n\na     10"
    with pytest.raises(ValueError, match="align"):
        book.format_table([("a", "b")], align="<")
