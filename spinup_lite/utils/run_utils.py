"""Run experiments: one call, or a whole grid of hyperparameter combinations.

* :func:`setup_logger_kwargs` decides where a run saves its results.
* :func:`call_experiment` runs one training function in a fresh Python subprocess (so nothing leaks from one
  run into the next), after writing ``launch.json`` so that the run can be resumed later. The call is checked
  before anything is created; the subprocess dies with its launcher, and the run folder is locked against a
  second writer while it runs.
* :class:`ExperimentGrid` runs every combination of the hyperparameter values you give it, and names each
  run after the values that differ: one after the other, several at a time in a pool of local processes
  (``num_workers=N``), or as Ray tasks on a cluster (``backend='ray'``). With ``incremental=True`` a grid can be
  stopped and started again: finished runs are skipped and interrupted ones continue from their checkpoint.
  :func:`run_grids` runs several grids as one set of runs.

Where results go (``data_dir`` defaults to ``DEFAULT_DATA_DIR`` in ``spinup_lite/user_config.py``)::

    data_dir/[outer_prefix]exp_name[suffix]/[inner_prefix]exp_name[suffix]_s[seed]

``outer_prefix`` is ``YY-MM-DD_`` and ``inner_prefix`` is ``YY-MM-DD_HH-MM-SS-`` when ``datestamp`` is on
(or ``FORCE_DATESTAMP`` is set), otherwise both are empty. The ``suffix`` names the hyperparameters that take
several values in a grid (never the seed): ``_cli0-1_h32-32`` for ``clip_ratio=0.1`` and ``hid=[32,32]``.
Runs that differ only in their seed share the outer folder, which is how the plotter groups them.

Each job lives in a module of its own; this one gathers their public names, so that
``from spinup_lite.utils.run_utils import ...`` works in scripts:

* :mod:`~spinup_lite.utils.run_folder`: where a run saves its results, and its ``launch.json``;
* :mod:`~spinup_lite.utils.experiment`: one run in a subprocess (:func:`call_experiment`);
* :mod:`~spinup_lite.utils.experiment_grid`: :class:`ExperimentGrid` and the names of its runs;
* :mod:`~spinup_lite.utils.grid_runner`: :func:`run_grids`, which starts the runs of grids;
* :mod:`~spinup_lite.utils.grid_backends`: one by one, in a local pool of processes, or as Ray tasks;
* :mod:`~spinup_lite.utils.grid_runs` and :mod:`~spinup_lite.utils.grid_progress`: where the runs of a grid
  stand, and the table and lines that show it.
"""
from spinup_lite.utils.experiment import ExperimentFailed, call_experiment, resolve_num_cpu
from spinup_lite.utils.experiment_grid import ExperimentGrid, default_shorthand, value_to_str
from spinup_lite.utils.grid_backends import BACKENDS, RUN_LOG_FILE
from spinup_lite.utils.grid_runner import run_grids
from spinup_lite.utils.grid_runs import RUN_DONE, RUN_NEW, RUN_PARTIAL, RUN_RUNNING, GridRun, run_state
from spinup_lite.utils.run_folder import (LAUNCH_FILE, check_output_dir, launch_record, read_launch_file,
                                          setup_logger_kwargs, write_launch_file)

__all__ = ["BACKENDS", "LAUNCH_FILE", "RUN_DONE", "RUN_LOG_FILE", "RUN_NEW", "RUN_PARTIAL", "RUN_RUNNING",
           "ExperimentFailed", "ExperimentGrid", "GridRun", "call_experiment", "check_output_dir",
           "default_shorthand", "launch_record", "read_launch_file", "resolve_num_cpu", "run_grids", "run_state",
           "setup_logger_kwargs", "value_to_str", "write_launch_file"]
