"""The benchmarks page's data (book/data/bench/course) and the numbers it computes from it.

The final-returns table is recomputed here from one run's progress.txt with the standard library only, so a
mistake in spinup_lite.utils.benchmark (which the page uses) cannot hide behind itself.
"""
from __future__ import annotations

import csv
import json
import re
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
    assert std == pytest.approx(statistics.stdev(per_seed) if len(per_seed) > 1 else 0.0, rel=1e-9, abs=1e-9)


ZOO_DATA = REPO_ROOT / "book" / "data" / "bench" / "zoo"


def test_committed_zoo_runs_have_the_zoo_settings_and_seeds():
    """Every committed DQN run (ours and SB3's) has the Zoo's settings for its task, as the page says, and one
    of its library's seeds; only progress.txt and config.json are committed."""
    listed = subprocess.run(["git", "ls-files", "--", str(ZOO_DATA)], cwd=REPO_ROOT, capture_output=True, text=True)
    files = [line for line in listed.stdout.splitlines() if line]
    assert files, "book/data/bench/zoo holds no committed runs"
    assert {Path(name).name for name in files} <= {"progress.txt", "config.json"}
    budget = suite.BUDGETS["zoo"]
    for folder in sorted({Path(name).parent for name in files if name.endswith("config.json")}):
        config = json.loads((REPO_ROOT / folder / "config.json").read_text())
        algo, env = folder.parent.name.split("_")
        assert algo in ("dqn", "sb3-dqn"), folder
        task = next(task for task in suite.DISCRETE_ENVS if task.lower() == env)
        expected = budget.settings(suite.DISCRETE, task)
        for key in ("epochs", "steps_per_epoch", "lr", "batch_size", "replay_size", "learning_starts", "gamma",
                    "target_update_every", "train_every", "gradient_steps", "eps_decay_steps", "eps_end",
                    "num_test_episodes"):
            assert config[key] == expected[key], (folder, key)
        assert config["ac_kwargs"]["hidden_sizes"] == list(expected["hidden_sizes"]), folder
        assert config["seed"] in budget.seeds_of(suite.DISCRETE, algo.replace("-", "_")), folder


def test_zoo_settings_are_the_zoo_file_mapped_to_our_arguments():
    """Two tasks' rows by hand (rl-baselines3-zoo hyperparams/dqn.yml): SB3's gradient_steps -1 becomes
    train_every, exploration_fraction becomes steps."""
    steps, cartpole = suite.zoo_dqn_settings("CartPole-v1")
    assert steps == 50_000 and cartpole == dict(
        steps_per_epoch=5000, lr=2.3e-3, batch_size=64, replay_size=100_000, learning_starts=1000, gamma=0.99,
        target_update_every=10, train_every=256, gradient_steps=128, eps_decay_steps=8000, eps_end=0.04)
    steps, acrobot = suite.zoo_dqn_settings("Acrobot-v1")
    assert steps == 100_000 and (acrobot["train_every"], acrobot["gradient_steps"]) == (4, 4)
    assert acrobot["eps_decay_steps"] == 12_000 and acrobot["target_update_every"] == 250


def test_committed_random_returns_cover_the_tasks_and_are_reproduced():
    """book/data/bench/random_returns.json (python bench/random_returns.py) holds one number per task, and
    recomputing one of them (Hopper: its random episodes are short) gives the committed value."""
    committed = json.loads((REPO_ROOT / "book" / "data" / "bench" / "random_returns.json").read_text())
    assert set(committed["returns"]) == {env.lower() for env in suite.ENVS}
    assert committed["command"] == "python bench/random_returns.py"
    again = benchmark.random_policy_return("Hopper-v5", episodes=committed["episodes"], seed=committed["seed"])
    assert again == pytest.approx(committed["returns"]["hopper-v5"], rel=1e-9)


def test_the_page_draws_its_numbers_from_the_data_not_from_prose():
    """Both languages compute the table with spinup_lite.utils.benchmark from book/data/bench/course."""
    for language in ("en", "zh"):
        text = (REPO_ROOT / "book" / language / "benchmarks.md").read_text(encoding="utf-8")
        assert 'book_data("bench/course")' in text
        assert "benchmark.final_returns(runs)" in text and "benchmark.iqm_with_interval" in text
        assert "benchmark.mean_with_interval(values)" in text and "suite.ZOO_DQN_PUBLISHED[task]" in text
        assert "random_returns.json" in text and "random_policy_return(" not in text   # read, not simulated


def synthetic_run(folder: Path, epochs: int, steps_per_epoch: int, metric: str, final: float,
                  seconds_per_epoch: float = 30.0, first: tuple = ()) -> None:
    """A finished run whose metric is ``final`` at every epoch but the ``first`` ones (whose values it gives),
    so that its final return is ``final``."""
    folder.mkdir(parents=True)
    rows = ["Epoch\t%s\tTotalEnvInteracts\tTime" % metric]
    values = list(first) + [final] * (epochs - len(first))
    rows += ["%d\t%r\t%d\t%r" % (i, values[i], (i + 1) * steps_per_epoch, seconds_per_epoch * (i + 1))
             for i in range(epochs)]
    (folder / "progress.txt").write_text("\n".join(rows) + "\n")
    (folder / "config.json").write_text(json.dumps(dict(epochs=epochs, steps_per_epoch=steps_per_epoch)))


def test_the_page_runs_every_branch_on_complete_data(tmp_path):
    """The committed data may not yet hold a task that every algorithm has finished: run the page on a
    complete synthetic data set (Hopper-v5, all algorithms and seeds, SB3 included) so that the aggregate
    and the SB3 comparison are executed too, and check what they print."""
    import nbformat
    from nbclient import NotebookClient

    course = tmp_path / "course"
    (course / "notebooks" / "en").mkdir(parents=True)
    for name in ("_toc.yml",):
        (course / name).write_text((REPO_ROOT / name).read_text())
    for name in ("spinup_lite", "bench"):
        (course / name).symlink_to(REPO_ROOT / name, target_is_directory=True)
    data = course / "book" / "data" / "bench" / "course"
    data.mkdir(parents=True)
    (data.parent / "random_returns.json").write_text((REPO_ROOT / "book" / "data" / "bench" /
                                                      "random_returns.json").read_text())
    budget = suite.BUDGETS["course"]
    finals = {"vpg": 100.0, "trpo": 200.0, "ppo": 300.0, "ddpg": 400.0, "td3": 500.0, "sac": 600.0,
              "sb3-ppo": 300.0, "sb3-sac": 595.0, "sb3-td3": 495.0}
    for algo, final in finals.items():
        family = suite.OFF_POLICY if algo in ("ddpg", "td3", "sac", "sb3-sac", "sb3-td3") else suite.ON_POLICY
        settings = budget.settings(family)
        for seed in budget.seeds[family]:
            name = f"{algo}_hopper-v5"
            synthetic_run(data / name / f"{name}_s{seed}", settings["epochs"], settings["steps_per_epoch"],
                          suite.METRIC[family], final + seed,
                          seconds_per_epoch=100.0 if family == suite.OFF_POLICY else 3.0)
    # The discrete-control section: every DQN run of the zoo budget, ours 10 above the Zoo's published mean on
    # every task but MountainCar-v0 (10 below it), SB3's at the Zoo's mean.
    zoo = suite.BUDGETS["zoo"]
    for task in suite.DISCRETE_ENVS:
        settings, zoo_mean = zoo.settings(suite.DISCRETE, task), suite.ZOO_DQN_PUBLISHED[task][0]
        for algo, final in (("dqn", zoo_mean + (-10 if task == "MountainCar-v0" else 10)), ("sb3-dqn", zoo_mean)):
            for seed in zoo.seeds_of(suite.DISCRETE, algo.replace("-", "_")):
                name = f"{algo}_{task.lower()}"
                # CartPole: a greedy return that falls from 500 between two evaluations, as the prose says.
                synthetic_run(data.parent / "zoo" / name / f"{name}_s{seed}", settings["epochs"],
                              settings["steps_per_epoch"], "AverageTestEpRet", final,
                              first=(500.0, 100.0) if task == "CartPole-v1" else ())
    notebook = nbformat.read(REPO_ROOT / "notebooks" / "en" / "benchmarks.ipynb", as_version=4)
    NotebookClient(notebook, timeout=300, resources={"metadata": {"path": str(course / "notebooks" / "en")}}).execute()
    text = "".join(output.get("text", "") + output.get("data", {}).get("text/markdown", "")
                   for cell in notebook.cells if cell.cell_type == "code" for output in cell.outputs)
    assert "in all 27 of 108 runs" in text
    assert "tasks in the aggregate: Hopper-v5" in text
    # SAC has the best mean on Hopper (610 with seeds 0, 10, 20): its normalised scores straddle 1.
    assert "SAC   IQM  1.00" in text
    # Our PPO (310 on average) over SB3's (310): ratio 1.00; TD3 (510) over SB3's TD3 (505): 1.01. The
    # spread of seeds 0, 10, 20 is their sample standard deviation, 10 (the population one would be 8).
    assert "| Hopper-v5 | PPO 310 ± 10 (3) | 310 ± 10 (3) | 1.00 |" in text
    assert "| Hopper-v5 | TD3 510 ± 10 (3) | 505 ± 10 (3) | 1.01 |" in text
    assert "epochs in a final return: on-policy 13, off-policy 1" in text
    # A synthetic on-policy run takes 125 epochs of 3 s (6.25 min), an off-policy one 10 of 100 s (16.7 min).
    assert re.search(r"SAC\s+16\.7\s+2\.7×", text) and re.search(r"PPO\s+6\.2\s*\n", text)
    assert "77% of it off-policy" in text
    assert "training time of the 27 finished runs" in text
    # Seeds with the same final return: an interval of zero width; the verdict from the data, task by task.
    assert "| Acrobot-v1 | 100k | -66.6 [-66.6, -66.6] (5) | -76.6 [-76.6, -76.6] (3) | -76.6 ± 11.8 (Acrobot-v1) | yes |" in text
    assert "| MountainCar-v0 | 120k | -110.8 [-110.8, -110.8] (5) |" in text and "(MountainCar-v0) | no |" in text
    assert "LunarLander-v3 | 100k | 164.4" in text and "(LunarLander-v2) | yes |" in text
    assert "goal met on 3 of the 4 tasks with every seed finished" in text
    assert "ours: 20 of 20 runs finished" in text and "SB3 here: 12 of 12 runs finished" in text
