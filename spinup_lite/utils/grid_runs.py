"""Where each run of a grid stands (done, running elsewhere, interrupted with a checkpoint, new), read from
its folder: :class:`GridRun` and :func:`run_state`. Part of :mod:`spinup_lite.utils.run_utils`.
"""
import inspect
import json
import os.path as osp

from spinup_lite.utils import run_lock
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.run_folder import LAUNCH_FILE, launch_record

# Where a run stands (run_state): finished, in another process's hands, interrupted with a checkpoint to
# continue from, or with nothing to continue from.
RUN_DONE, RUN_RUNNING, RUN_PARTIAL, RUN_NEW = "done", "running", "partial", "new"


class GridRun:
    """One run of a grid: what to call, where it saves, and how far it got (after :meth:`refresh`).

    Attributes:
        name (str): the run's name, which its seeds share; ``label`` is its folder's name (with the seed).
        function (callable), kwargs (dict, seed included): the training call.
        output_dir (str): its run folder.
        epochs (int or None): how many epochs it trains (None when the function has no ``epochs``).
        state (str), epochs_done (int), seconds_per_epoch (float or None): see :func:`run_state`.
    """

    def __init__(self, name, function, kwargs, output_dir):
        self.name, self.function, self.kwargs, self.output_dir = name, function, kwargs, output_dir
        self.label = osp.basename(output_dir)
        self.epochs = _epochs_of(function, kwargs)
        self.state, self.epochs_done, self.seconds_per_epoch = RUN_NEW, 0, None

    def refresh(self):
        """Read the run's state from its folder again; returns it."""
        self.state, self.epochs_done, self.seconds_per_epoch = run_state(self.output_dir, self.epochs)
        return self.state

    def epochs_left(self):
        """Epochs still to train (None when unknown: the function has no ``epochs`` argument)."""
        if self.state == RUN_DONE:
            return 0
        return None if self.epochs is None else max(self.epochs - self.epochs_done, 0)


def _epochs_of(function, kwargs):
    """The ``epochs`` a call trains for: the given value, else the function's default (None if neither)."""
    if "epochs" in kwargs:
        return kwargs["epochs"]
    try:
        parameter = inspect.signature(function).parameters.get("epochs")
    except (TypeError, ValueError):
        return None
    default = None if parameter is None else parameter.default
    return default if isinstance(default, int) and not isinstance(default, bool) else None


def _whole_rows(path):
    """``(header, rows)`` of a tab-separated progress file, keeping only whole rows (ending with a newline,
    one cell per column): a row cut short by a crash does not count as an epoch."""
    try:
        with open(path) as f:
            lines = f.readlines()
    except OSError:
        return [], []
    if not lines or not lines[0].endswith("\n"):
        return [], []
    header = lines[0].rstrip("\n").split("\t")
    rows = [line.rstrip("\n").split("\t") for line in lines[1:] if line.endswith("\n")]
    return header, [row for row in rows if len(row) == len(header)]


def run_state(output_dir, epochs):
    """Where the run in ``output_dir`` stands: ``(state, epochs_done, seconds_per_epoch)``.

    ``state`` is ``'running'`` while another process holds its ``run.lock``; else ``'done'`` when
    ``progress.txt`` has a whole row for each of its ``epochs`` epochs (or any row, when ``epochs`` is None);
    else ``'partial'`` when ``pyt_save/checkpoint.pt`` exists to continue from; else ``'new'`` (no folder, or
    a run stopped before its first epoch ended: it starts again). ``epochs_done`` counts the whole rows, and
    ``seconds_per_epoch`` is the training time per epoch so far (the last row's ``Time`` over the rows;
    None without rows), which leaves out the few seconds each launch takes to start.
    """
    try:
        run_lock.check_not_locked(output_dir)
        running = False
    except UserError:
        running = True
    header, rows = _whole_rows(osp.join(output_dir, "progress.txt"))
    seconds = None
    if rows and "Time" in header:
        try:
            seconds = float(rows[-1][header.index("Time")]) / len(rows)
        except ValueError:
            seconds = None
    if running:
        state = RUN_RUNNING
    elif rows and (epochs is None or len(rows) >= epochs):
        state = RUN_DONE
    elif osp.isfile(osp.join(output_dir, "pyt_save", "checkpoint.pt")):
        state = RUN_PARTIAL
    else:
        state = RUN_NEW
    return state, len(rows), seconds


def _launch_differences(run, num_cpu):
    """The arguments in which ``run`` differs from the launch that its folder recorded (launch.json).

    ``epochs`` may change (a larger value trains a finished run further) and so may ``num_cpu`` (a
    checkpoint resumes with another number of processes); anything else would mix two experiments in one
    folder. Arguments that JSON cannot hold are compared by name only.
    """
    path = osp.join(run.output_dir, LAUNCH_FILE)
    try:
        with open(path) as f:
            saved = json.load(f)
    except FileNotFoundError:
        return []
    except (OSError, ValueError) as err:
        raise UserError("%s is damaged (%s); move the run folder away to start it again" % (path, err))
    seed = run.kwargs.get("seed", 0)
    current = launch_record(run.name, run.function, seed, num_cpu,
                            {key: value for key, value in run.kwargs.items() if key != "seed"})
    current = json.loads(json.dumps(current))  # tuples become lists, as in the file
    differences = [field for field in ("thunk", "exp_name", "seed", "env_name")
                   if saved.get(field) != current[field]]
    saved_kwargs, current_kwargs = saved.get("kwargs") or {}, current["kwargs"]
    missing = object()
    differences += sorted(key for key in set(saved_kwargs) | set(current_kwargs)
                          if key != "epochs" and saved_kwargs.get(key, missing) != current_kwargs.get(key, missing))
    differences += sorted(set(saved.get("not_saved") or {}) ^ set(current["not_saved"]))
    return differences
