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


# The seeds the page asks for on Hopper-v5 for SAC and TD3 (ours and SB3's matched), beside the budget's three.
EIGHT_SEEDS = (0, 10, 20, 30, 40, 50, 60, 70)


def test_committed_runs_are_the_course_budget_experiment():
    """Every committed run has the budget's settings for its family, so the page compares like with like (the
    RL Zoo runs keep the budget's length and rows, with the Zoo's own settings for the rest)."""
    spinup = {name for names in suite.FAMILIES.values() for name in names}
    for folder in sorted({Path(name).parent for name in committed_files() if name.endswith("config.json")}):
        config = json.loads((REPO_ROOT / folder / "config.json").read_text())
        algo = folder.name.split("_")[0]
        family = next((fam for fam, names in suite.FAMILIES.items() if algo in names),
                      suite.ON_POLICY if algo.startswith("sb3-ppo") else suite.OFF_POLICY)
        expected = suite.BUDGETS["course"].settings(family)
        matched = not algo.endswith("-zoo")
        for key in ("epochs", "steps_per_epoch") + (("batch_size", "num_test_episodes")
                                                    if family == suite.OFF_POLICY and matched else ()):
            assert config[key] == expected[key], (folder, key)
        if algo in spinup:
            assert config["ac_kwargs"]["hidden_sizes"] == list(expected["hidden_sizes"]), folder
            assert config["ac_kwargs"]["activation"].endswith(expected["activation"]), folder
        seed = int(folder.name.rsplit("_s", 1)[1])
        more_seeds = algo in ("sac", "td3", "sb3-sac", "sb3-td3") and "hopper-v5" in folder.name
        assert seed in (EIGHT_SEEDS if more_seeds else suite.BUDGETS["course"].seeds[family]), folder


def test_committed_diagnosis_runs_are_progress_and_config_only():
    """book/data/bench/diagnosis holds the PPO diagnosis runs (Hopper-v5, seed 0), progress and config only; the
    SB3 rerun with diagnostics has the committed SB3 run's returns, epoch for epoch (the page says so)."""
    listed = subprocess.run(["git", "ls-files", "--", "book/data/bench/diagnosis"], cwd=REPO_ROOT,
                            capture_output=True, text=True).stdout.split()
    if not listed:
        pytest.skip("no diagnosis run committed yet")
    assert {Path(name).name for name in listed} <= {"progress.txt", "config.json"}
    rerun = REPO_ROOT / "book" / "data" / "bench" / "diagnosis" / "sb3-ppo_hopper-v5" / "sb3-ppo_hopper-v5_s0"
    if (rerun / "progress.txt").is_file():
        columns = benchmark.read_progress_columns(str(rerun / "progress.txt"))
        original = benchmark.read_progress_columns(str(DATA / "sb3-ppo_hopper-v5" / "sb3-ppo_hopper-v5_s0" /
                                                       "progress.txt"))
        n = len(columns["AverageEpRet"])
        assert n > 0 and list(columns["AverageEpRet"]) == list(original["AverageEpRet"][:n])
        assert {"train/approx_kl", "train/explained_variance", "train/n_updates"} <= set(columns)


def test_published_scores_name_their_source_and_cover_the_scale():
    """Every published number has a source with its versions and budget; the reference of each family (the 1 of
    the normalised scores) has a score on every task of the suite."""
    published = json.loads((REPO_ROOT / "book" / "data" / "bench" / "published.json").read_text())
    for name, source in published["sources"].items():
        assert {"title", "where", "task_versions", "budget_steps", "statistic", "has_no"} <= set(source), name
    for score in published["scores"]:
        assert score["source"] in published["sources"] and score["steps"] in (1_000_000, 3_000_000), score
        assert isinstance(score["mean"], (int, float))
    for family in ("on-policy", "off-policy"):
        reference = published["reference"][family]
        tasks = {score["task"] for score in published["scores"]
                 if (score["source"], score["algo"], score["steps"]) ==
                 (reference["source"], reference["algo"], reference["steps"])}
        assert tasks == {env.split("-")[0] for env in suite.ENVS}, family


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
                  seconds_per_epoch: float = 30.0, extra: dict | None = None, first: tuple = ()) -> None:
    """A finished run whose metric is ``final`` at every epoch but the ``first`` ones (whose values it gives),
    so that its final return is ``final``; ``extra``: column -> function of the epoch, for diagnostics
    columns."""
    folder.mkdir(parents=True)
    extra = extra or {}
    values = list(first) + [final] * (epochs - len(first))
    rows = ["\t".join(["Epoch", metric, "TotalEnvInteracts", "Time"] + list(extra))]
    rows += ["\t".join(["%d" % i, repr(values[i]), "%d" % ((i + 1) * steps_per_epoch), repr(seconds_per_epoch * (i + 1))]
                       + [repr(float(f(i))) for f in extra.values()]) for i in range(epochs)]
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
    for name in ("random_returns.json", "published.json"):
        (data.parent / name).write_text((REPO_ROOT / "book" / "data" / "bench" / name).read_text())
    budget = suite.BUDGETS["course"]
    finals = {"vpg": 100.0, "trpo": 200.0, "ppo": 300.0, "ddpg": 400.0, "td3": 500.0, "sac": 600.0,
              "sb3-ppo": 150.0, "sb3-sac": 595.0, "sb3-td3": 495.0}
    on_settings = budget.settings(suite.ON_POLICY)
    for algo, final in finals.items():
        family = suite.OFF_POLICY if algo in ("ddpg", "td3", "sac", "sb3-sac", "sb3-td3") else suite.ON_POLICY
        settings = budget.settings(family)
        for seed in budget.seeds[family]:
            name = f"{algo}_hopper-v5"
            synthetic_run(data / name / f"{name}_s{seed}", settings["epochs"], settings["steps_per_epoch"],
                          suite.METRIC[family], final + seed,
                          seconds_per_epoch=100.0 if family == suite.OFF_POLICY else 3.0,
                          extra={"StopIter": lambda i: 50} if algo == "ppo" else None)
    # The diagnosis: SB3's rerun (30 epochs, 60 gradient epochs per update, a useless critic) and our PPO with
    # SB3's value regime, finished at 170: nearer SB3's 150 than our 300, so the verdict is the value regime.
    diagnosis = data.parent / "diagnosis"
    synthetic_run(diagnosis / "sb3-ppo_hopper-v5" / "sb3-ppo_hopper-v5_s0", 30, on_settings["steps_per_epoch"],
                  "AverageEpRet", 150.0, extra={"train/n_updates": lambda i: 60 * (i + 1),
                                                "train/explained_variance": lambda i: 0.02})
    (diagnosis / "sb3-ppo_hopper-v5" / "sb3-ppo_hopper-v5_s0" / "config.json").write_text(
        json.dumps(dict(epochs=on_settings["epochs"], steps_per_epoch=on_settings["steps_per_epoch"])))
    synthetic_run(diagnosis / "ppo-sb3-value_hopper-v5" / "ppo-sb3-value_hopper-v5_s0", on_settings["epochs"],
                  on_settings["steps_per_epoch"], "AverageEpRet", 170.0)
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
    assert "in all 27 of 126 runs" in text
    assert "on-policy: tasks in the aggregate: Hopper-v5" in text
    # The external scale: Hopper's random return is 0, Spinning Up's PPO (1850) and SAC (3150) at 1M are 1.
    # PPO's seeds 300, 310, 320 -> IQM (310 - 31.09) / (1850 - 31.09) = 0.15; SAC's 610 -> 0.19.
    assert "PPO   IQM  0.15" in text and "SAC   IQM  0.19" in text
    # Equal settings: our PPO 310 against SB3's 160 (seeds 0, 10, 20: sample std 10, the population one 8).
    assert re.search(r"\| Hopper-v5 \| PPO \| 310 ± 10 \(3\) \| 160 ± 10 \(3\) \| \+150 \[\+1\d\d, \+1\d\d\] \| "
                     r"spinup_lite higher \|", text)
    assert re.search(r"\| Hopper-v5 \| TD3 \| 510 ± 10 \(3\) \| 505 ± 10 \(3\) \| \+5 \[-\d+, \+\d+\] \| undecided \|", text)
    assert "SB3 PPO Zoo Hopper-v5: python bench/sb3_returns.py --budget course --algos sb3_ppo_zoo" in text
    assert "SAC      Hopper-v5: 3 of 8 seeds; python bench/returns_suite.py --budget course --algos sac" in text
    # The diagnosis, computed from the synthetic runs.
    assert re.search(r"policy gradient steps\s+60\.0\s+50\.0", text)
    # (300 - 170) / (300 - 150) of the gap closed by the variant
    assert "verdict: SB3's value regime alone closes 87% of the gap, so it accounts for most of it" in text
    assert "epochs in a final return: on-policy 13, off-policy 1" in text
    # A synthetic on-policy run takes 125 epochs of 3 s (6.25 min), an off-policy one 10 of 100 s (16.7 min).
    assert re.search(r"SAC\s+16\.7\s+2\.7×", text) and re.search(r"PPO\s+6\.2\s*\n", text)
    assert "77% of it off-policy" in text
    assert "training time of the 27 finished runs" in text
    # Priced: 3 × 15 runs × 6.25 min × 6 + 3 × 50 runs × 16.67 min × 30 = 28.1 + 1250 core-hours.
    assert "the full budget: about 1,278 core-hours, 53 core-days" in text
    assert "| Hopper-v5 | PPO | 2,383 ± 272 | CleanRL, v4 | 1M | 310 ± 10 (3) | 0.50 |" in text
    # Seeds with the same final return: an interval of zero width; the verdict from the data, task by task.
    assert "| Acrobot-v1 | 100k | -66.6 [-66.6, -66.6] (5) | -76.6 [-76.6, -76.6] (3) | -76.6 ± 11.8 (Acrobot-v1) | yes |" in text
    assert "| MountainCar-v0 | 120k | -110.8 [-110.8, -110.8] (5) |" in text and "(MountainCar-v0) | no |" in text
    assert "LunarLander-v3 | 100k | 164.4" in text and "(LunarLander-v2) | yes |" in text
    assert "goal met on 3 of the 4 tasks with every seed finished" in text
    assert "ours: 20 of 20 runs finished" in text and "SB3 here: 12 of 12 runs finished" in text
