"""Tests for spinup_lite.utils.plot: grouping, statistics, smoothing, autocomplete and errors.

The run folders are written by the real EpochLogger (tests/utils/fake_run.py) with known curves, and the
checks read the numbers back from the matplotlib artists the plotter drew.
"""
import os
import os.path as osp
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

sys.path.insert(0, osp.dirname(osp.abspath(__file__)))   # so that `import fake_run` works in any pytest mode
import fake_run  # noqa: E402

from spinup_lite.utils import plot  # noqa: E402
from spinup_lite.utils.errors import UserError  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture
def bench(tmp_path):
    """(data folder, known curves): 2 groups x 2 seeds under bench_algo*, plus one 'other' run."""
    root = tmp_path / "data"
    curves = fake_run.bench_tree(str(root))
    return root, curves


def lines_by_label(fig):
    ax = fig.axes[0]
    return {line.get_label(): line for line in ax.get_lines()}


def band_limits(collection, x):
    """Lowest and highest y of the band's polygon at each x (fill_between's PolyCollection)."""
    vertices = collection.get_paths()[0].vertices
    lows, highs = [], []
    for xi in x:
        ys = vertices[np.isclose(vertices[:, 0], xi), 1]
        lows.append(ys.min())
        highs.append(ys.max())
    return np.array(lows), np.array(highs)


def test_group_mean_and_std_band_across_seeds(bench):
    root, curves = bench
    fig, = plot.make_plots([str(root / "bench_algo")])
    lines = lines_by_label(fig)
    assert sorted(lines) == ["bench_algo1", "bench_algo2"]
    ax = fig.axes[0]
    assert len(ax.collections) == 2
    bands = dict(zip([line.get_label() for line in ax.get_lines()], ax.collections))
    for group, seeds in curves.items():
        x = seeds[0][0]
        ys = np.stack([y for _, y in seeds])
        np.testing.assert_allclose(lines[group].get_xdata(), x)
        np.testing.assert_allclose(lines[group].get_ydata(), ys.mean(axis=0))
        low, high = band_limits(bands[group], x)
        np.testing.assert_allclose(low, ys.mean(axis=0) - ys.std(axis=0))
        np.testing.assert_allclose(high, ys.mean(axis=0) + ys.std(axis=0))
    # seeds 0 and 4 apart (algo1) and 2 apart (algo2): std 2 and 1 at every x.
    np.testing.assert_allclose(np.stack([y for _, y in curves["bench_algo1"]]).std(axis=0), 2.0)
    assert ax.get_xlabel() == "TotalEnvInteracts"
    assert ax.get_ylabel() == "Performance (AverageEpRet)"
    assert fig.axes[0].get_legend() is not None


def test_count_draws_every_run_without_bands(bench):
    root, curves = bench
    fig, = plot.make_plots([str(root / "bench_algo")], count=True)
    ax = fig.axes[0]
    assert len(ax.get_lines()) == 4
    assert len(ax.collections) == 0
    drawn = sorted(tuple(line.get_ydata()) for line in ax.get_lines())
    expected = sorted(tuple(y) for seeds in curves.values() for _, y in seeds)
    np.testing.assert_allclose(drawn, expected)
    assert len({line.get_label() for line in ax.get_lines()}) == 4


@pytest.mark.parametrize("estimator, reduce", [("median", np.median), ("max", np.max), ("min", np.min)])
def test_other_estimators(bench, estimator, reduce):
    root, curves = bench
    fig, = plot.make_plots([str(root / "bench_algo1")], estimator=estimator)
    line, = fig.axes[0].get_lines()
    ys = np.stack([y for _, y in curves["bench_algo1"]])
    np.testing.assert_allclose(line.get_ydata(), reduce(ys, axis=0))


def test_prefix_autocomplete_select_and_exclude(bench):
    root, _ = bench
    # Contains "bench_algo" but does not start with it: a prefix must not match it.
    fake_run.write_progress_run(root / "old_bench_algo1" / "s0", dict(TotalEnvInteracts=[1], AverageEpRet=[0]))
    prefix = str(root / "bench_algo")
    assert [f for _, f in plot.expand_logdirs([prefix])] == [str(root / "bench_algo1"), str(root / "bench_algo2")]
    # A folder named exactly, without a trailing slash, still autocompletes to its prefix siblings.
    assert len(plot.expand_logdirs([str(root / "bench_algo1")])) == 1
    assert len(plot.expand_logdirs([str(root / "bench_alg")])) == 2
    # A folder with a trailing separator is searched as it is, recursively: every group, and the run
    # without an exp_name is named after that folder.
    fig, = plot.make_plots([str(root) + os.sep])
    assert sorted(lines_by_label(fig)) == ["bench_algo1", "bench_algo2", "data", "other"]
    fig, = plot.make_plots([prefix], select=["algo2"])
    assert sorted(lines_by_label(fig)) == ["bench_algo2"]
    fig, = plot.make_plots([prefix], exclude=["algo2"])
    assert sorted(lines_by_label(fig)) == ["bench_algo1"]
    with pytest.raises(UserError, match="removed all 2 matching folders"):
        plot.make_plots([prefix], select=["algo1"], exclude=["bench"])


def test_relative_prefix_in_current_folder(bench, monkeypatch):
    root, _ = bench
    monkeypatch.chdir(root)
    assert [f for _, f in plot.expand_logdirs(["bench"])] == [osp.join(".", "bench_algo1"), osp.join(".", "bench_algo2")]


def test_legend_names_one_per_matching_folder(bench):
    root, _ = bench
    fig, = plot.make_plots([str(root / "bench_algo")], legend=["first", "second"])
    assert [line.get_label() for line in fig.axes[0].get_lines()] == ["first", "second"]
    with pytest.raises(UserError, match=r"got 1 legend names for 2 matching folders"):
        plot.make_plots([str(root / "bench_algo")], legend=["only-one"])


def test_performance_picks_test_return_for_off_policy_runs(tmp_path):
    epochs = np.arange(4)
    fake_run.write_progress_run(tmp_path / "sac_run", dict(
        Epoch=epochs, AverageEpRet=epochs * 0 - 100, AverageTestEpRet=epochs * 3.0, TotalEnvInteracts=epochs + 1),
        exp_name="sac")
    fake_run.write_progress_run(tmp_path / "ppo_run", dict(
        Epoch=epochs, AverageEpRet=epochs * 5.0, TotalEnvInteracts=epochs + 1), exp_name="ppo")
    fig, = plot.make_plots([str(tmp_path / "sac_run"), str(tmp_path / "ppo_run")])
    lines = lines_by_label(fig)
    np.testing.assert_allclose(lines["sac"].get_ydata(), epochs * 3.0)
    np.testing.assert_allclose(lines["ppo"].get_ydata(), epochs * 5.0)
    assert fig.axes[0].get_ylabel() == "Performance (AverageEpRet, AverageTestEpRet)"


def test_moving_average_matches_the_convolution_formula():
    rng = np.random.default_rng(0)
    y = rng.normal(size=11)
    for window in (1, 2, 3, 4, 5):
        kernel = np.ones(window)
        expected = np.convolve(y, kernel, "same") / np.convolve(np.ones_like(y), kernel, "same")
        np.testing.assert_allclose(plot.moving_average(y, window), expected)
    # Odd windows: the mean of the neighbours within window // 2 on each side, clipped at the ends.
    half = 2
    by_hand = [y[max(0, i - half):i + half + 1].mean() for i in range(len(y))]
    np.testing.assert_allclose(plot.moving_average(y, 5), by_hand)
    # A window longer than the data still gives one value per point.
    assert plot.moving_average(y[:3], 7).shape == (3,)
    np.testing.assert_allclose(plot.moving_average(y[:3], 7), y[:3].mean())


def test_moving_average_skips_nan():
    y = np.array([1.0, np.nan, 3.0, 5.0])
    np.testing.assert_allclose(plot.moving_average(y, 3), [1.0, 2.0, 4.0, 4.0])
    assert np.isnan(plot.moving_average([np.nan, np.nan], 1)).all()


def test_smoothing_is_applied_per_run_before_the_mean(bench):
    root, curves = bench
    fig, = plot.make_plots([str(root / "bench_algo2")], smooth=3)
    line, = fig.axes[0].get_lines()
    smoothed = [plot.moving_average(y, 3) for _, y in curves["bench_algo2"]]
    np.testing.assert_allclose(line.get_ydata(), np.mean(smoothed, axis=0))
    # Not the raw mean: the ends of a straight line move towards the middle.
    assert not np.allclose(line.get_ydata(), np.mean([y for _, y in curves["bench_algo2"]], axis=0))


def test_runs_of_different_length_and_nan_epochs(tmp_path):
    fake_run.write_progress_run(tmp_path / "exp" / "s0", dict(
        TotalEnvInteracts=[1, 2, 3, 4], AverageEpRet=[np.nan, 2.0, 4.0, 6.0]), exp_name="exp")
    fake_run.write_progress_run(tmp_path / "exp" / "s1", dict(
        TotalEnvInteracts=[1, 2], AverageEpRet=[1.0, 4.0]), exp_name="exp")
    fig, = plot.make_plots([str(tmp_path / "exp")])
    line, = fig.axes[0].get_lines()
    np.testing.assert_allclose(line.get_xdata(), [1, 2, 3, 4])
    # x=1: only s1 has a number; x=2: both; x=3, 4: only s0 reached them.
    np.testing.assert_allclose(line.get_ydata(), [1.0, 3.0, 4.0, 6.0])


def test_group_falls_back_to_folder_name_without_exp_name(tmp_path):
    for seed in (0, 1):
        fake_run.write_progress_run(tmp_path / "mystery" / ("s%d" % seed), dict(
            TotalEnvInteracts=[1, 2], AverageEpRet=[seed, seed]), exp_name=None)
    fig, = plot.make_plots([str(tmp_path / "mystery")])
    line, = fig.axes[0].get_lines()
    assert line.get_label() == "mystery"
    np.testing.assert_allclose(line.get_ydata(), [0.5, 0.5])


def test_several_values_give_several_figures_and_files(bench, tmp_path):
    root, curves = bench
    save = str(tmp_path / "out" / "curves.png")
    os.makedirs(osp.dirname(save))
    figs = plot.make_plots([str(root / "bench_algo1")], values=["Performance", "LossPi"], save=save)
    assert len(figs) == 2
    assert figs[1].axes[0].get_ylabel() == "LossPi"
    line, = figs[1].axes[0].get_lines()
    np.testing.assert_allclose(line.get_ydata(), np.mean([-y / 10 for _, y in curves["bench_algo1"]], axis=0))
    for value in ("Performance", "LossPi"):
        path = str(tmp_path / "out" / ("curves_%s.png" % value))
        with open(path, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert not osp.exists(save)


def test_command_line_saves_png_and_svg(bench, tmp_path, capsys):
    root, _ = bench
    png = tmp_path / "perf.png"
    plot.main([str(root / "bench_algo"), "-s", "2", "--save", str(png)])
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    svg = tmp_path / "perf.svg"
    plot.main([str(root / "bench_algo"), "--count", "-x", "Epoch", "-y", "AverageEpRet", "--save", str(svg)])
    assert b"<svg" in svg.read_bytes()[:2000]
    assert "Saved" in capsys.readouterr().out


def test_command_line_without_display_notes_and_does_not_block(bench, monkeypatch, capsys):
    root, _ = bench
    monkeypatch.setattr(plot.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    plot.main([str(root / "bench_algo")])
    assert "no display" in capsys.readouterr().out


def test_empty_progress_file_is_skipped(bench, capsys):
    root, _ = bench
    empty = root / "bench_algo3" / "bench_algo3_s0"
    empty.mkdir(parents=True)
    (empty / "progress.txt").write_text("")
    fig, = plot.make_plots([str(root / "bench_algo")], legend=["a", "b", "c"])
    assert [line.get_label() for line in fig.axes[0].get_lines()] == ["a", "b"]
    assert "no rows yet" in capsys.readouterr().out


def test_error_no_matching_logdir(tmp_path):
    with pytest.raises(UserError, match=r"no run folders found for '.*nothing_here'.*progress\.txt"):
        plot.make_plots([str(tmp_path / "nothing_here")])
    (tmp_path / "no_runs").mkdir()
    with pytest.raises(UserError, match="no run folders found"):
        plot.make_plots([str(tmp_path / "no_runs") + os.sep])


def test_error_missing_column_lists_available(bench):
    root, _ = bench
    with pytest.raises(UserError, match=r"no column 'LossQ'; available: Epoch, AverageEpRet, LossPi, TotalEnvInteracts"):
        plot.make_plots([str(root / "bench_algo")], values=["LossQ"])
    with pytest.raises(UserError, match=r"no column 'Time' for the x axis; available: Epoch"):
        plot.make_plots([str(root / "bench_algo")], xaxis="Time")


def test_error_performance_undefined(tmp_path):
    fake_run.write_progress_run(tmp_path / "run", dict(TotalEnvInteracts=[1], LossV=[0.5]))
    with pytest.raises(UserError, match=r"neither AverageTestEpRet nor AverageEpRet.*available: TotalEnvInteracts, LossV"):
        plot.make_plots([str(tmp_path / "run")])


@pytest.mark.parametrize("kwargs, message", [
    (dict(estimator="average"), r"unknown estimator 'average'; choose one of: mean, median, min, max"),
    (dict(smooth=0), r"--smooth must be a whole number of points >= 1"),
    (dict(save="plot.jpg"), r"cannot save a plot as 'plot.jpg'; use a file name ending in .png, .svg, .pdf"),
])
def test_error_bad_options(bench, kwargs, message):
    root, _ = bench
    with pytest.raises(UserError, match=message):
        plot.make_plots([str(root / "bench_algo")], **kwargs)
