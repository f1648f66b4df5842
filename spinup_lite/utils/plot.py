"""Plot learning curves from training runs: the ``plot`` command.

    python -m spinup_lite.run plot data/ppo_cartpole data/vpg_cartpole --save curves.png

Every run folder holds a tab-separated ``progress.txt`` with one row per epoch. The plotter

1. expands each LOGDIR argument: a path that ends in ``/`` and is a folder is used as it is; any other
   path is a *prefix*: ``data/bench_algo`` matches every folder in ``data/`` whose name starts with
   ``bench_algo`` (``bench_algo1``, ``bench_algo2``, ...);
2. keeps only the matches that contain every ``--select`` substring and none of the ``--exclude`` ones;
3. searches each match recursively for run folders (folders containing ``progress.txt``);
4. groups the runs: by the ``--legend`` name given for their LOGDIR match, else by the ``exp_name`` in
   their ``config.json``, else by the name of the LOGDIR match they were found in. Runs in one group are
   usually the same experiment with different seeds;
5. smooths each run's curve with a moving average over ``--smooth`` points, then draws, per group, the
   ``--est`` (mean by default) across runs with a shaded band of plus/minus one standard deviation.
   ``--count`` draws every run on its own instead.

``Performance`` (the default value) is not a real column: it means ``AverageTestEpRet`` for runs that have
it (off-policy algorithms measure performance on separate test episodes) and ``AverageEpRet`` otherwise
(on-policy algorithms), chosen run by run.

From Python or a notebook, :func:`make_plots` does the same and returns the matplotlib figures.
"""
import argparse
import csv
import json
import os
import os.path as osp
import sys
import warnings

import numpy as np

from spinup_lite.utils import write_errors
from spinup_lite.utils.errors import UserError

DEFAULT_XAXIS = "TotalEnvInteracts"
PERFORMANCE = "Performance"
SAVE_FORMATS = (".png", ".svg", ".pdf")

# Estimators across the runs of a group, at each x value. The nan-aware versions skip runs that have
# no value there (a shorter run, or an epoch in which no episode finished).
ESTIMATORS = dict(mean=np.nanmean, median=np.nanmedian, min=np.nanmin, max=np.nanmax)

# Above this many steps the x axis switches to scientific notation (1e6 reads better than 1000000).
SCI_NOTATION_ABOVE = 5e3


# ----------------------------------------------------------------------------------------------------------
# Reading runs
# ----------------------------------------------------------------------------------------------------------

def _to_float(text):
    """A progress.txt cell as a float; empty or non-numeric cells become nan."""
    try:
        return float(text)
    except ValueError:
        return float("nan")


def read_progress(path):
    """Read a tab-separated ``progress.txt``.

    Returns:
        dict mapping each column name (in file order) to a float array of shape ``[rows]``. A row with the
        wrong number of cells (e.g. a half-written last line after a crash) is skipped.
    """
    with open(path, newline="") as f:
        rows = list(csv.reader(f, delimiter="\t", quoting=csv.QUOTE_NONE))
    rows = [row for row in rows if row]
    if not rows:
        return {}
    header, body = rows[0], [row for row in rows[1:] if len(row) == len(rows[0])]
    return {name: np.array([_to_float(row[i]) for row in body], dtype=float)
            for i, name in enumerate(header)}


def moving_average(values, window):
    """Moving average of ``values`` over ``window`` points centred on each point.

    Each output point is the mean of the (up to) ``window`` input points around it; near the ends fewer
    points are available and the mean is over those only. This equals
    ``convolve(y, ones(window), 'same') / convolve(ones_like(y), ones(window), 'same')``; nan entries are
    left out of the means, and a point with no finite neighbour stays nan.

    Args:
        values: array-like of shape ``[n]``.
        window (int): number of points to average; 1 returns a copy of the input.

    Returns:
        float array of shape ``[n]``.
    """
    values = np.asarray(values, dtype=float)
    if window <= 1 or len(values) == 0:
        return values.copy()
    kernel = np.ones(window)
    finite = np.isfinite(values)
    # 'full' convolution sliced by hand = numpy's 'same' mode, also when window > len(values).
    start = (window - 1) // 2
    sums = np.convolve(np.where(finite, values, 0.0), kernel, mode="full")[start:start + len(values)]
    counts = np.convolve(finite.astype(float), kernel, mode="full")[start:start + len(values)]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def expand_logdirs(all_logdirs, select=None, exclude=None):
    """Turn LOGDIR arguments into the list of folders to search, after prefix autocomplete and filters.

    Returns:
        list of (argument, folder) pairs, in argument order, matches of one argument sorted by name.

    Raises:
        UserError: an argument matches no folder containing a progress.txt, or the filters remove all.
    """
    matches = []
    for logdir in all_logdirs:
        if osp.isdir(logdir) and logdir.endswith(os.sep):
            found = [logdir]
        else:
            parent, prefix = osp.split(logdir)
            parent = parent or "."
            names = sorted(os.listdir(parent)) if osp.isdir(parent) else []
            found = [osp.join(parent, name) for name in names
                     if name.startswith(prefix) and osp.isdir(osp.join(parent, name))]
        found = [folder for folder in found if find_runs(folder)]
        if not found:
            raise UserError("no run folders found for %r: give a folder (or the start of folder names) that "
                            "contains, at any depth, a run folder with a progress.txt" % logdir)
        matches += [(logdir, folder) for folder in found]
    kept = [(arg, folder) for arg, folder in matches
            if all(s in folder for s in select or []) and not any(s in folder for s in exclude or [])]
    if not kept:
        raise UserError("--select %s / --exclude %s removed all %d matching folders (%s); loosen them"
                        % (select or [], exclude or [], len(matches), ", ".join(f for _, f in matches)))
    return kept


def find_runs(folder):
    """Every folder at or below ``folder`` that contains a ``progress.txt``, sorted by path."""
    runs = [root for root, _, files in os.walk(folder) if "progress.txt" in files]
    return sorted(runs)


def _exp_name(run_dir):
    """``exp_name`` from the run's config.json, or None when there is none."""
    try:
        with open(osp.join(run_dir, "config.json")) as f:
            return json.load(f).get("exp_name") or None
    except (OSError, ValueError, AttributeError):
        return None


def load_runs(all_logdirs, legend=None, select=None, exclude=None):
    """Find and read every run, and name the group each belongs to.

    Args:
        all_logdirs (list of str): LOGDIR arguments (see the module docstring for autocomplete).
        legend (list of str): one group name per matching folder (after autocomplete and filters).
        select, exclude (list of str): substrings a matching folder must / must not contain.

    Returns:
        list of dicts with ``path`` (run folder), ``group`` (str) and ``columns`` (from :func:`read_progress`).
    """
    matches = expand_logdirs(all_logdirs, select, exclude)
    if legend is not None and len(legend) != len(matches):
        raise UserError("got %d legend names for %d matching folders (%s); give exactly one name per folder"
                        % (len(legend), len(matches), ", ".join(folder for _, folder in matches)))
    runs = []
    for i, (_, folder) in enumerate(matches):
        for run_dir in find_runs(folder):
            columns = read_progress(osp.join(run_dir, "progress.txt"))
            if not columns or len(next(iter(columns.values()))) == 0:
                print("Note: skipping %s: its progress.txt has no rows yet" % run_dir)
                continue
            if legend is not None:
                group = legend[i]
            else:
                group = _exp_name(run_dir) or osp.basename(osp.normpath(folder))
            runs.append(dict(path=run_dir, group=group, columns=columns))
    if not runs:
        raise UserError("every run found (%s) has an empty progress.txt; wait for the first epoch to finish"
                        % ", ".join(folder for _, folder in matches))
    return runs


def column_for(run, value):
    """The progress.txt column that ``value`` means for this run (resolving ``Performance``)."""
    columns = run["columns"]
    if value == PERFORMANCE:
        for name in ("AverageTestEpRet", "AverageEpRet"):
            if name in columns:
                return name
        raise UserError("%s has neither AverageTestEpRet nor AverageEpRet, so 'Performance' is undefined; "
                        "pick a column with --value; available: %s" % (run["path"], ", ".join(columns)))
    if value not in columns:
        raise UserError("%s has no column %r; available: %s" % (run["path"], value, ", ".join(columns)))
    return value


# ----------------------------------------------------------------------------------------------------------
# Combining runs and drawing
# ----------------------------------------------------------------------------------------------------------

def aggregate(curves, estimator="mean"):
    """Combine several runs' curves into one: the estimator and the standard deviation at each x.

    Runs need not share every x value: at each x, only the runs that have a (finite) value there count.

    Args:
        curves (list of (x, y) array pairs): one pair per run, each of shape ``[n_i]``.
        estimator (str): a key of :data:`ESTIMATORS`.

    Returns:
        ``(x, center, std)``, float arrays of shape ``[n_x]`` over the sorted union of x values; ``std`` is
        the population standard deviation (numpy's default, ddof=0) across runs, nan where no run has data.
    """
    xs = np.unique(np.concatenate([x[np.isfinite(x)] for x, _ in curves]))
    table = np.full((len(curves), len(xs)), np.nan)     # [runs, x values]
    for row, (x, y) in enumerate(curves):
        finite_x = np.isfinite(x)
        table[row, np.searchsorted(xs, x[finite_x])] = y[finite_x]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # "mean of empty slice" where no run has data
        center = ESTIMATORS[estimator](table, axis=0)
        std = np.nanstd(table, axis=0)
    return xs, center, std


def _check_options(values, smooth_window, estimator, save):
    if estimator not in ESTIMATORS:
        raise UserError("unknown estimator %r; choose one of: %s" % (estimator, ", ".join(ESTIMATORS)))
    if int(smooth_window) != smooth_window or smooth_window < 1:
        raise UserError("--smooth must be a whole number of points >= 1, got %r" % smooth_window)
    if not values:
        raise UserError("--value needs at least one column name (or Performance)")
    if save is not None and osp.splitext(save)[1].lower() not in SAVE_FORMATS:
        raise UserError("cannot save a plot as %r; use a file name ending in %s" % (save, ", ".join(SAVE_FORMATS)))


def save_path_for(save, value, n_values):
    """``curves.png`` -> ``curves_<value>.png`` when several values are plotted, else ``save`` itself."""
    if n_values == 1:
        return save
    root, ext = osp.splitext(save)
    return "%s_%s%s" % (root, value, ext)


def make_plots(all_logdirs, legend=None, xaxis=None, values=None, count=False, smooth=1,
               select=None, exclude=None, estimator="mean", save=None, title=None):
    """Plot learning curves, one figure per value; the Python face of the ``plot`` command.

    Args:
        all_logdirs (str or list of str): folders or folder-name prefixes to search for runs.
        legend (list of str): one name per matching folder, replacing the ``exp_name`` grouping.
        xaxis (str): column for the x axis (default ``TotalEnvInteracts``).
        values (str or list of str): columns for the y axis, one figure each (default ``Performance``).
        count (bool): draw every run separately instead of one curve per group.
        smooth (int): moving-average window, in points (epochs), applied to each run before combining.
        select, exclude (list of str): substrings a matching folder must / must not contain.
        estimator (str): how to combine a group's runs at each x: ``mean``, ``median``, ``min``, ``max``.
        save (str): write each figure to this file (.png, .svg or .pdf); with several values the value
            name is inserted before the extension (``curves_LossPi.png``).
        title (str): optional figure title.

    Returns:
        list of ``matplotlib.figure.Figure``, one per value, in the order of ``values``.
    """
    import matplotlib.pyplot as plt

    if isinstance(all_logdirs, str):
        all_logdirs = [all_logdirs]
    if isinstance(values, str):
        values = [values]
    xaxis = xaxis or DEFAULT_XAXIS
    values = list(values or [PERFORMANCE])
    _check_options(values, smooth, estimator, save)
    runs = load_runs(all_logdirs, legend, select, exclude)
    for run in runs:
        if xaxis not in run["columns"]:
            raise UserError("%s has no column %r for the x axis; available: %s"
                            % (run["path"], xaxis, ", ".join(run["columns"])))

    figures = []
    for value in values:
        # Resolve every run's column first, so a missing column fails before any drawing.
        y_columns = [column_for(run, value) for run in runs]
        fig, ax = plt.subplots(figsize=(8, 5), layout="constrained")
        groups = {}                                   # group name -> list of (x, smoothed y); keeps order
        for i, (run, y_column) in enumerate(zip(runs, y_columns)):
            curve = (run["columns"][xaxis], moving_average(run["columns"][y_column], smooth))
            label = "%s-%d" % (run["group"], i) if count else run["group"]
            groups.setdefault(label, []).append(curve)
        for label, curves in groups.items():
            x, center, std = aggregate(curves, estimator)
            line, = ax.plot(x, center, label=label, linewidth=1.5)
            if len(curves) > 1:
                ax.fill_between(x, center - std, center + std, color=line.get_color(), alpha=0.2, linewidth=0)
        shown = sorted(set(y_columns))
        ax.set_xlabel(xaxis)
        ax.set_ylabel(value if value != PERFORMANCE else "%s (%s)" % (value, ", ".join(shown)))
        if title:
            ax.set_title(title)
        ax.grid(True, alpha=0.3)
        x_max = max(np.nanmax(np.abs(run["columns"][xaxis]), initial=0) for run in runs)
        if x_max > SCI_NOTATION_ABOVE:
            ax.ticklabel_format(style="sci", axis="x", scilimits=(0, 0))
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0, frameon=False)
        if save is not None:
            path = save_path_for(save, value, len(values))
            _save_figure(fig, path)
            print("Saved %s" % path)
        figures.append(fig)
    return figures


def _save_figure(fig, path):
    """``fig.savefig(path)``; a write that fails is one line, and leaves no half-written file behind."""
    with write_errors.writing_in_place(path, "no figure was saved there", "{when}, run the plot command again"):
        fig.savefig(path, dpi=150, bbox_inches="tight")


# ----------------------------------------------------------------------------------------------------------
# Command line
# ----------------------------------------------------------------------------------------------------------

def has_display():
    """Whether a window can be opened: always assumed off Linux; on Linux, X11 or Wayland must be set."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def build_parser():
    parser = argparse.ArgumentParser(
        prog="python -m spinup_lite.run plot",
        description="Plot learning curves (mean and std across seeds) from run folders.")
    parser.add_argument("logdir", nargs="+",
                        help="run folders or folder-name prefixes (autocompleted), searched recursively")
    parser.add_argument("-l", "--legend", nargs="*", help="one legend name per matching folder")
    parser.add_argument("-x", "--xaxis", default=DEFAULT_XAXIS, help="column for the x axis")
    parser.add_argument("-y", "--value", nargs="*", default=[PERFORMANCE],
                        help="columns for the y axis, one figure each (Performance = AverageEpRet or "
                             "AverageTestEpRet, chosen per run)")
    parser.add_argument("--count", action="store_true", help="draw every run separately")
    parser.add_argument("-s", "--smooth", type=int, default=1, help="moving-average window in epochs")
    parser.add_argument("--select", nargs="*", help="keep only folders containing all these substrings")
    parser.add_argument("--exclude", nargs="*", help="drop folders containing any of these substrings")
    parser.add_argument("--est", default="mean", help="estimator across runs: %s" % ", ".join(ESTIMATORS))
    parser.add_argument("--save", metavar="FILE", help="write the figure(s) to FILE (.png, .svg, .pdf) "
                                                        "instead of opening a window")
    return parser


def main(argv=None):
    """The ``plot`` command: ``argv`` are its arguments (without the program name)."""
    args = build_parser().parse_args(argv)
    import matplotlib

    interactive = args.save is None and has_display()
    if not interactive:
        matplotlib.use("Agg")          # draw without any window system
    figures = make_plots(args.logdir, legend=args.legend, xaxis=args.xaxis, values=args.value,
                         count=args.count, smooth=args.smooth, select=args.select, exclude=args.exclude,
                         estimator=args.est, save=args.save)
    import matplotlib.pyplot as plt

    if interactive:
        plt.show()
    elif args.save is None:
        print("Note: no display found, so no window can open; use --save FILE to write the plot to a file.")
    for fig in figures:
        plt.close(fig)


if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except UserError as err:
        print("spinup_lite: error: %s" % err, file=sys.stderr)
        sys.exit(2)
