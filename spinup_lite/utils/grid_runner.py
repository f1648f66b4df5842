"""Running the runs of grids as one set of runs: :func:`run_grids` checks them all, prints where they stand,
and hands them to a backend (:mod:`spinup_lite.utils.grid_backends`); incremental grids skip finished runs and
continue interrupted ones. Part of :mod:`spinup_lite.utils.run_utils`.
"""
import os
import os.path as osp
import sys
import time

from spinup_lite import user_config
from spinup_lite.utils import run_lock
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.experiment import ExperimentFailed, resolve_num_cpu
from spinup_lite.utils.grid_backends import (BACKENDS, RUN_LOG_FILE, _connect_ray, _run_in_pool, _run_on_ray,
                                             _run_one_by_one)
from spinup_lite.utils.grid_progress import _Progress
from spinup_lite.utils.grid_runs import RUN_DONE, RUN_RUNNING, _launch_differences


def _wait_before_launch():
    """Seconds to wait before a grid starts: $SPINUP_LITE_WAIT if set, else user_config.WAIT_BEFORE_LAUNCH."""
    text = os.environ.get("SPINUP_LITE_WAIT")
    if text is None:
        return float(user_config.WAIT_BEFORE_LAUNCH)
    try:
        return float(text)
    except ValueError:
        raise UserError("SPINUP_LITE_WAIT must be a number of seconds, got %r" % text)


def _check_run_options(num_workers, backend, ray_address, incremental, status_only, datestamp):
    if backend not in BACKENDS:
        raise UserError("backend must be 'local' or 'ray', got %r" % (backend,))
    if isinstance(num_workers, bool) or not isinstance(num_workers, int) or num_workers < 1:
        raise UserError("num_workers must be a whole number of runs at once (1 or more), got %r" % (num_workers,))
    if backend == "ray" and num_workers != 1:
        raise UserError("with the Ray backend the cluster decides how many runs go at once (each takes num_cpu "
                        "CPUs); leave num_workers at 1")
    if ray_address is not None and backend != "ray":
        raise UserError("ray_address=%r only means something with backend='ray'" % (ray_address,))
    if status_only and not incremental:
        raise UserError("status_only shows the progress of an incremental grid; give incremental=True too")
    if incremental and (datestamp or user_config.FORCE_DATESTAMP):
        raise UserError("an incremental grid finds its runs again by their folder names, so they cannot carry "
                        "the date and time: drop datestamp (and FORCE_DATESTAMP in user_config.py)")


def run_grids(grids, num_cpu=1, data_dir=None, datestamp=False, num_workers=1, backend="local",
              ray_address=None, incremental=False, status_only=False):
    """Run the variants of several grids as one set of runs (so a pool never waits for one grid to end).

    Each run is a :func:`call_experiment` (a training subprocess, its folder locked while it runs), started:

    * ``backend='local'``, ``num_workers=1``: in this process, one after the other, printing as it goes;
    * ``backend='local'``, ``num_workers=N``: ``N`` at a time, each by a worker process of a local pool;
    * ``backend='ray'``: as one Ray task each, asking for ``num_cpu`` CPUs; Ray places the tasks on the
      machines of its cluster. Every machine needs spinup_lite installed and must see ``data_dir`` under the
      same path (a shared file system). ``ray`` is imported only here.

    In a worker or a Ray task, each training process uses one torch thread (``OMP_NUM_THREADS=1``), and what
    a run prints goes to ``RUN_DIR/stdout.txt`` instead of the console, where one line per finished run says
    where the grid stands.

    With ``incremental=True`` the grid can be stopped at any moment and started again with the same call:
    finished runs (:func:`run_state`) are skipped, interrupted runs continue from their last checkpoint
    (as ``python -m spinup_lite.run --resume`` does: same folder, ``resume=True``), and runs that another
    process holds the lock of are reported as running and left alone. Whether a run is done is decided again
    right before it would start, so two grids sharing a data directory do not repeat each other's runs. A
    table printed first shows every run as done, running or left, with an estimate of the training time
    left. A folder whose launch.json records other arguments (but ``epochs``) is refused.

    Args:
        grids (list): ``(ExperimentGrid, thunk)`` pairs; ``thunk`` as in :meth:`ExperimentGrid.run`.
        num_cpu, data_dir, datestamp: as in :func:`call_experiment`, the same for every run.
        num_workers, backend, ray_address, incremental, status_only: see :meth:`ExperimentGrid.run`.

    Returns, Raises: as :meth:`ExperimentGrid.run`.
    """
    _check_run_options(num_workers, backend, ray_address, incremental, status_only, datestamp)
    processes = resolve_num_cpu(num_cpu)
    in_workers = backend == "ray" or num_workers > 1
    if in_workers:
        # Workers may run elsewhere (Ray) or start in another folder: give them an absolute path.
        data_dir = osp.abspath(osp.expanduser(data_dir if data_dir is not None else user_config.DEFAULT_DATA_DIR))
    runs = []
    for grid, thunk in grids:
        runs += grid.jobs(thunk, num_cpu=processes, data_dir=data_dir, datestamp=datestamp)
    folders = {}
    for run in runs:
        if run.output_dir in folders:
            raise UserError("two runs would be saved in the same folder %s (%s and %s); give the grids distinct "
                            "names" % (run.output_dir, folders[run.output_dir], run.name))
        folders[run.output_dir] = run.name
    for run in runs:
        if incremental:
            run.refresh()
            differences = _launch_differences(run, processes)
            if differences:
                raise UserError("%s holds a run launched with other values of %s; use another data_dir, or move "
                                "that folder away" % (run.output_dir, ", ".join(differences)))
        else:
            run_lock.check_not_locked(run.output_dir)

    ray, ray_started_here = (_connect_ray(ray_address) if backend == "ray" and not status_only
                             else (None, False))
    try:
        if ray is not None:
            at_once = max(1, int(ray.cluster_resources().get("CPU", 1) // processes))
        else:
            at_once = num_workers
        progress = _Progress(runs, at_once)
        if status_only:
            progress.print_table("Where the %d runs stand:" % len(runs))
            return _outcomes(runs, {index: run.state for index, run in enumerate(runs)})
        for grid, _ in grids:
            grid.print()
        print("The runs are saved under these names (each once per seed):\n" +
              "\n".join("  " + name for name in sorted(set(run.name for run in runs))), flush=True)
        todo = list(range(len(runs)))
        if incremental:
            progress.print_table("Where the %d runs stand:" % len(runs))
            todo = [index for index in todo if runs[index].state not in (RUN_DONE, RUN_RUNNING)]
            for index in set(range(len(runs))) - set(todo):
                progress.outcomes[index] = runs[index].state
            if not todo:
                print("Nothing to start: every run is done or running elsewhere.", flush=True)
                return _outcomes(runs, progress.outcomes)
        if in_workers and at_once * processes > (os.cpu_count() or 1) and ray is None:
            print("Note: %d runs at once with %d process(es) each are more than the %d CPUs of this machine"
                  % (at_once, processes, os.cpu_count() or 1), flush=True)

        wait = _wait_before_launch()
        if len(todo) > 1 and wait > 0:
            print("Launching %d runs in %g seconds; press Ctrl-C to stop." % (len(todo), wait), flush=True)
            time.sleep(wait)

        options = dict(num_cpu=processes, data_dir=data_dir, datestamp=datestamp, incremental=incremental,
                       fixed_folders=in_workers)
        if ray is not None:
            _run_on_ray(ray, runs, todo, options, progress)
        elif num_workers > 1:
            _run_in_pool(runs, todo, options, num_workers, progress)
        else:
            _run_one_by_one(runs, todo, options, progress)
    finally:
        if ray_started_here:
            ray.shutdown()

    if progress.failures:
        print("spinup_lite: error: %d run(s) failed (their own messages are in %s of each folder):\n%s"
              % (len(progress.failures), RUN_LOG_FILE,
                 "\n".join("  %s" % run.output_dir for run, _, _ in progress.failures)), file=sys.stderr, flush=True)
        run, _, returncode = progress.failures[0]
        raise ExperimentFailed(run.name, run.output_dir, returncode)
    return _outcomes(runs, progress.outcomes)


def _outcomes(runs, outcomes):
    """outcome word -> output folders, from ``{index in runs: word}``."""
    grouped = {}
    for index in sorted(outcomes):
        grouped.setdefault(outcomes[index], []).append(runs[index].output_dir)
    return grouped
