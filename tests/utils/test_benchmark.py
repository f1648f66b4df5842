"""Tests for spinup_lite.utils.benchmark: reading benchmark runs, final returns, normalised scores, the IQM
and its bootstrap interval."""
import json

import numpy as np
import pytest

from spinup_lite.utils import benchmark
from spinup_lite.utils.errors import UserError


def write_run(root, algo, env, seed, returns, steps_per_epoch, epochs=None, metric="AverageEpRet"):
    folder = root / f"{algo}_{env}" / f"{algo}_{env}_s{seed}"
    folder.mkdir(parents=True)
    lines = ["Epoch\t%s\tTotalEnvInteracts\tTime" % metric]
    for i, value in enumerate(returns):
        lines.append("%d\t%r\t%d\t%r" % (i, value, (i + 1) * steps_per_epoch, 2.0 * (i + 1)))
    (folder / "progress.txt").write_text("\n".join(lines) + "\n")
    (folder / "config.json").write_text(json.dumps(dict(epochs=epochs or len(returns), seed=seed)))
    return folder


def test_runs_are_read_with_their_metric_and_unfinished_ones_left_out(tmp_path):
    write_run(tmp_path, "ppo", "hopper-v5", 0, [1.0, 2.0, 3.0], 4000)
    write_run(tmp_path, "ppo", "hopper-v5", 10, [1.0, 2.0], 4000, epochs=3)   # still training
    write_run(tmp_path, "sac", "hopper-v5", 0, [5.0, 7.0], 10000, metric="AverageTestEpRet")
    (tmp_path / "notes").mkdir()                                             # not a run: ignored
    runs = benchmark.load_runs(str(tmp_path))
    assert [(run.algo, run.env, run.seed) for run in runs] == [("ppo", "hopper-v5", 0), ("sac", "hopper-v5", 0)]
    ppo, sac = runs
    assert ppo.metric == "AverageEpRet" and sac.metric == "AverageTestEpRet"
    assert list(sac.steps) == [10000, 20000] and sac.seconds == 4.0
    everything = benchmark.load_runs(str(tmp_path), complete_only=False)
    assert len(everything) == 3 and not [run for run in everything if run.seed == 10][0].complete


def test_a_missing_folder_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="not a folder of benchmark runs"):
        benchmark.load_runs(str(tmp_path / "nowhere"))


def test_final_return_averages_the_last_tenth_of_the_steps(tmp_path):
    # 20 epochs of 4000 steps: the last 10 % (8000 steps) are the last two epochs.
    on = benchmark.load_run(str(write_run(tmp_path, "vpg", "swimmer-v5", 0, list(range(20)), 4000)))
    assert benchmark.final_return(on) == pytest.approx((18 + 19) / 2)
    # 10 epochs of 10000 steps: only the last evaluation.
    off = benchmark.load_run(str(write_run(tmp_path, "td3", "swimmer-v5", 0, list(range(10)), 10000,
                                           metric="AverageTestEpRet")))
    assert benchmark.final_return(off) == 9


def test_final_returns_table_and_curves(tmp_path):
    for seed, last in ((0, 10.0), (10, 20.0)):
        write_run(tmp_path, "ddpg", "ant-v5", seed, [0.0, last], 10000, metric="AverageTestEpRet")
    runs = benchmark.load_runs(str(tmp_path))
    # The sample standard deviation (ddof=1): sqrt(((10 - 15)**2 + (20 - 15)**2) / (2 - 1)) = sqrt(50).
    assert benchmark.final_returns(runs) == {("ddpg", "ant-v5"): (15.0, pytest.approx(50 ** 0.5), 2)}
    steps, returns = benchmark.curves(runs, "ddpg", "ant-v5")
    assert list(steps) == [10000, 20000] and returns.shape == (2, 2)
    with pytest.raises(KeyError):
        benchmark.curves(runs, "sac", "ant-v5")


def test_sample_std_is_the_ddof_1_formula_and_0_for_one_value():
    # A known answer: the squares sum to 32 around the mean 5; 32 / 7 under ddof=1 (32 / 8 = 4 under ddof=0).
    values = [2, 4, 4, 4, 5, 5, 7, 9]
    assert benchmark.sample_std(values) == pytest.approx((32 / 7) ** 0.5)
    assert np.std(values) == 2.0                      # the population formula the page used to print
    assert benchmark.sample_std([3.0]) == 0.0         # one seed: no spread to estimate


def test_final_window_counts_the_epochs_of_the_last_tenth(tmp_path):
    # The course budget: 125 epochs of 4000 steps -> (450000, 500000] holds 13 epochs; 10 of 10000 -> 1.
    on = benchmark.load_run(str(write_run(tmp_path, "ppo", "ant-v5", 0, [0.0] * 125, 4000)))
    off = benchmark.load_run(str(write_run(tmp_path, "sac", "ant-v5", 0, [0.0] * 10, 10000,
                                           metric="AverageTestEpRet")))
    assert benchmark.final_window(on) == 13 and benchmark.final_window(off) == 1


def test_normalized_scores_put_random_at_zero_and_the_reference_at_one(tmp_path):
    write_run(tmp_path, "a", "t-v5", 0, [100.0], 1000)
    write_run(tmp_path, "a", "t-v5", 1, [300.0], 1000)
    write_run(tmp_path, "b", "t-v5", 0, [50.0], 1000)
    runs = benchmark.load_runs(str(tmp_path))
    # random -100, reference 400: x -> (x + 100) / 500
    scores = benchmark.normalized_scores(runs, {"t-v5": -100.0}, {"t-v5": 400.0})
    assert scores["a"]["t-v5"] == [pytest.approx(0.4), pytest.approx(0.8)]
    assert scores["b"]["t-v5"] == [pytest.approx(0.3)]
    with pytest.raises(UserError, match="no random return or no reference score for t-v5"):
        benchmark.normalized_scores(runs, {"t-v5": 0.0}, {})
    with pytest.raises(UserError, match="cannot be the 1 of the scale"):
        benchmark.normalized_scores(runs, {"t-v5": 5.0}, {"t-v5": 5.0})


def test_an_external_scale_pins_no_winner(tmp_path):
    """The old scale put each task's best mean at 1, so adding a stronger algorithm moved everyone's scores and
    the winner's mean was 1 by construction. With an external reference neither happens."""
    write_run(tmp_path, "a", "t-v5", 0, [100.0], 1000)
    write_run(tmp_path, "a", "t-v5", 1, [300.0], 1000)
    before = benchmark.normalized_scores(benchmark.load_runs(str(tmp_path)), {"t-v5": 0.0}, {"t-v5": 1000.0})
    write_run(tmp_path, "c", "t-v5", 0, [900.0], 1000)                     # a much better algorithm joins
    after = benchmark.normalized_scores(benchmark.load_runs(str(tmp_path)), {"t-v5": 0.0}, {"t-v5": 1000.0})
    assert after["a"] == before["a"] == {"t-v5": [pytest.approx(0.1), pytest.approx(0.3)]}
    # The winner of the task (a alone, before) is not at 1, and its bootstrap interval has a width.
    point, low, high = benchmark.iqm_with_interval(before["a"])
    assert point == pytest.approx(0.2) and low < point < high and high < 1


def test_families_are_told_apart_by_their_metric(tmp_path):
    write_run(tmp_path, "ppo", "t-v5", 0, [1.0], 4000)
    write_run(tmp_path, "sb3-ppo", "t-v5", 0, [1.0], 4000)
    write_run(tmp_path, "sac", "t-v5", 0, [1.0], 10000, metric="AverageTestEpRet")
    groups = benchmark.by_family(benchmark.load_runs(str(tmp_path)))
    assert {name: sorted(run.algo for run in members) for name, members in groups.items()} == {
        benchmark.ON_POLICY: ["ppo", "sb3-ppo"], benchmark.OFF_POLICY: ["sac"]}


def test_mean_difference_interval_matches_the_normal_theory_on_large_samples():
    # Known answer: two normal samples of 400 whose means differ by 0.5, sd 1; the 95 % interval of the
    # difference is about mean_a - mean_b -/+ 1.96 * sqrt(1/400 + 1/400) = -/+ 0.139.
    rng = np.random.default_rng(1)
    a, b = rng.normal(0.5, 1.0, 400), rng.normal(0.0, 1.0, 400)
    diff, low, high = benchmark.mean_difference_interval(a, b)
    assert diff == pytest.approx(a.mean() - b.mean())
    half = 1.96 * np.sqrt(a.var(ddof=1) / 400 + b.var(ddof=1) / 400)
    assert low == pytest.approx(diff - half, abs=0.015) and high == pytest.approx(diff + half, abs=0.015)
    assert benchmark.interval_verdict(low, high) == "a"
    # No spread: the interval is the point. Same seed, same interval.
    assert benchmark.mean_difference_interval([3.0, 3.0], [1.0]) == (2.0, 2.0, 2.0)
    assert benchmark.mean_difference_interval(a, b) == (diff, low, high)
    with pytest.raises(ValueError):
        benchmark.mean_difference_interval([], [1.0])


def test_mean_difference_interval_holds_zero_when_the_samples_overlap():
    # Two seeds' worth of bimodal returns (Hopper at 100k: falls near 300 or hops near 3000): the interval of
    # the difference spans 0 and the verdict is undecided; swapping the samples flips the interval.
    a, b = [300.0, 3000.0, 2900.0], [320.0, 2950.0, 400.0]
    diff, low, high = benchmark.mean_difference_interval(a, b)
    assert low < 0 < high and benchmark.interval_verdict(low, high) is None
    flipped = benchmark.mean_difference_interval(b, a)
    assert flipped[0] == pytest.approx(-diff)
    assert benchmark.interval_verdict(-1.0, -0.5) == "b"


def test_interquartile_mean():
    assert benchmark.interquartile_mean([1, 2, 3, 4]) == 2.5
    # Five values: the middle half is [1.25, 3.75) of the sorted positions, the edge values count 0.75.
    assert benchmark.interquartile_mean([5, 1, 4, 2, 3]) == pytest.approx((0.75 * 2 + 3 + 0.75 * 4) / 2.5)
    # One wild value among eight changes the IQM little and the mean a lot.
    values = [1.0] * 7 + [1000.0]
    assert benchmark.interquartile_mean(values) == 1.0 and np.mean(values) > 100
    with pytest.raises(ValueError):
        benchmark.interquartile_mean([])


def test_bootstrap_interval_contains_the_point_and_grows_with_the_spread():
    tight = {"x": [0.9, 1.0, 1.1], "y": [0.95, 1.0, 1.05]}
    loose = {"x": [0.2, 1.0, 1.8], "y": [0.5, 1.0, 1.5]}
    point, low, high = benchmark.iqm_with_interval(tight)
    assert low <= point <= high
    _, loose_low, loose_high = benchmark.iqm_with_interval(loose)
    assert loose_high - loose_low > 2 * (high - low)
    assert benchmark.iqm_with_interval({"x": [0.5, 0.5]}) == (0.5, 0.5, 0.5)
    # Fixed seed: the same interval every time.
    assert benchmark.iqm_with_interval(loose) == benchmark.iqm_with_interval(loose)


def test_mean_interval_is_the_percentile_bootstrap_of_the_seeds_mean():
    mean, low, high = benchmark.mean_with_interval([100.0, 200.0, 300.0, 400.0, 500.0])
    assert mean == 300.0 and 100.0 < low < mean < high < 500.0
    # The interval of the mean of 5 values with this spread: about mean +- 1.96 * std / sqrt(5), a bit less.
    half = 1.96 * np.std([100, 200, 300, 400, 500]) / np.sqrt(5)
    assert high - low == pytest.approx(2 * half, rel=0.15)
    assert benchmark.mean_with_interval([7.0, 7.0, 7.0]) == (7.0, 7.0, 7.0)
    assert benchmark.mean_with_interval([3.0]) == (3.0, 3.0, 3.0)
    with pytest.raises(ValueError):
        benchmark.mean_with_interval([])


def test_task_ids_and_the_random_baseline():
    assert benchmark.task_id("halfcheetah-v5") == "HalfCheetah-v5"
    with pytest.raises(UserError, match="no Gymnasium environment"):
        benchmark.task_id("nothing-v0")
    # Pendulum's random return is strongly negative; the same seed gives the same number.
    first = benchmark.random_policy_return("Pendulum-v1", episodes=2)
    assert first < -500 and first == benchmark.random_policy_return("Pendulum-v1", episodes=2)
