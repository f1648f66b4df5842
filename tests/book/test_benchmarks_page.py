"""The benchmarks page's data (book/data/bench/course) and the numbers it computes from it.

The final-returns table is recomputed here from one run's progress.txt with the standard library only, so a
mistake in spinup_lite.utils.benchmark (which the page uses) cannot hide behind itself.
"""
from __future__ import annotations

import csv
import json
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

from spinup_lite.utils import benchmark

REPO_ROOT = Path(__file__).resolve().parents[2]
DATA = REPO_ROOT / "book" / "data" / "bench" / "course"
sys.path.insert(0, str(REPO_ROOT / "bench"))
import returns_suite as suite  # noqa: E402


def committed_files() -> list[str]:
    listed = subprocess.run(["git", "ls-files", "--", str(DATA)], cwd=REPO_ROOT, capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    return [line for line in listed.stdout.splitlines() if line]


def finished_run_folders() -> list[Path]:
    """Run folders whose progress.txt has a row for every epoch of their config.json."""
    folders = []
    for progress in sorted(DATA.glob("*/*/progress.txt")):
        epochs = json.loads((progress.parent / "config.json").read_text())["epochs"]
        with open(progress, newline="") as f:
            if sum(1 for _ in csv.DictReader(f, delimiter="\t")) >= epochs:
                folders.append(progress.parent)
    return folders


def test_only_progress_and_config_files_are_committed():
    files = committed_files()
    assert files, "book/data/bench/course holds no committed runs"
    names = {Path(name).name for name in files}
    assert names <= {"progress.txt", "config.json", "README.md"}, names


def test_committed_runs_are_the_course_budget_experiment():
    """Every committed run has the budget's settings for its family, so the page compares like with like."""
    spinup = {name for names in suite.FAMILIES.values() for name in names}
    for folder in sorted({Path(name).parent for name in committed_files() if name.endswith("config.json")}):
        config = json.loads((REPO_ROOT / folder / "config.json").read_text())
        algo = folder.name.split("_")[0]
        family = next((fam for fam, names in suite.FAMILIES.items() if algo in names),
                      suite.ON_POLICY if algo == "sb3-ppo" else suite.OFF_POLICY)
        expected = suite.BUDGETS["course"].settings(family)
        for key in ("epochs", "steps_per_epoch") + (("batch_size", "num_test_episodes")
                                                    if family == suite.OFF_POLICY else ()):
            assert config[key] == expected[key], (folder, key)
        if algo in spinup:
            assert config["ac_kwargs"]["hidden_sizes"] == list(expected["hidden_sizes"]), folder
            assert config["ac_kwargs"]["activation"].endswith(expected["activation"]), folder
        assert int(folder.name.rsplit("_s", 1)[1]) in suite.BUDGETS["course"].seeds[family]


def test_final_returns_table_recomputed_from_a_progress_file():
    folders = finished_run_folders()
    assert folders, "no finished run in book/data/bench/course"
    folder = folders[0]
    with open(folder / "progress.txt", newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    metric = "AverageTestEpRet" if "AverageTestEpRet" in rows[0] else "AverageEpRet"
    last = float(rows[-1]["TotalEnvInteracts"])
    by_hand = statistics.fmean(float(row[metric]) for row in rows if float(row["TotalEnvInteracts"]) > 0.9 * last)
    run = benchmark.load_run(str(folder))
    assert run.metric == metric and benchmark.final_return(run) == pytest.approx(by_hand, rel=1e-12)

    # The table's mean over seeds for that algorithm and task, also by hand.
    group = folder.parent
    seeds = [f for f in folders if f.parent == group]
    per_seed = []
    for seed_folder in seeds:
        with open(seed_folder / "progress.txt", newline="") as f:
            seed_rows = list(csv.DictReader(f, delimiter="\t"))
        end = float(seed_rows[-1]["TotalEnvInteracts"])
        per_seed.append(statistics.fmean(float(r[metric]) for r in seed_rows
                                         if float(r["TotalEnvInteracts"]) > 0.9 * end))
    table = benchmark.final_returns(benchmark.load_runs(str(DATA)))
    mean, std, n = table[(run.algo, run.env)]
    assert n == len(per_seed)
    assert mean == pytest.approx(statistics.fmean(per_seed), rel=1e-12)
    assert std == pytest.approx(statistics.pstdev(per_seed), rel=1e-9, abs=1e-9)


def test_the_page_draws_its_numbers_from_the_data_not_from_prose():
    """Both languages compute the table with spinup_lite.utils.benchmark from book/data/bench/course."""
    for language in ("en", "zh"):
        text = (REPO_ROOT / "book" / language / "benchmarks.md").read_text(encoding="utf-8")
        assert 'book_data("bench/course")' in text
        assert "benchmark.final_returns(runs)" in text and "benchmark.iqm_with_interval" in text
