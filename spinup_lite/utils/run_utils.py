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
"""
import base64
import contextlib
import inspect
import itertools
import json
import os
import os.path as osp
import re
import shlex
import subprocess
import sys
import time
import zlib

from spinup_lite import user_config
from spinup_lite.utils import checks, run_lock
from spinup_lite.utils.errors import UserError

LAUNCH_FILE = "launch.json"
# Names that ExperimentGrid.run passes to call_experiment itself, so they cannot be grid parameters.
_RESERVED_GRID_KEYS = ("exp_name", "thunk", "num_cpu", "data_dir", "datestamp")
_RULE = "=" * 80


def _wait_before_launch():
    """Seconds to wait before a grid starts: $SPINUP_LITE_WAIT if set, else user_config.WAIT_BEFORE_LAUNCH."""
    text = os.environ.get("SPINUP_LITE_WAIT")
    if text is None:
        return float(user_config.WAIT_BEFORE_LAUNCH)
    try:
        return float(text)
    except ValueError:
        raise UserError("SPINUP_LITE_WAIT must be a number of seconds, got %r" % text)


# ----------------------------------------------------------------------------------------------------------
# Where a run saves its results
# ----------------------------------------------------------------------------------------------------------

def setup_logger_kwargs(exp_name, seed=None, data_dir=None, datestamp=False):
    """Choose the output folder of a run and return the logger kwargs for it.

    ``output_dir`` is ``data_dir/exp_name`` without a seed and ``data_dir/exp_name/exp_name_s[seed]`` with
    one. With ``datestamp`` (or ``FORCE_DATESTAMP = True`` in user_config.py) the outer folder becomes
    ``YY-MM-DD_exp_name`` and the inner one ``YY-MM-DD_HH-MM-SS-exp_name_s[seed]``.

    Args:
        exp_name (str): name of the experiment.
        seed (int): seed of this run, or None.
        data_dir (str): folder that holds all experiments; None means ``DEFAULT_DATA_DIR``.
        datestamp (bool): put the date (outer folder) and time (inner folder) in the names.

    Returns:
        dict with ``output_dir`` (str) and ``exp_name`` (str), ready for ``logger_kwargs=``.
    """
    datestamp = datestamp or user_config.FORCE_DATESTAMP
    now = time.localtime()  # one reading of the clock, so the two prefixes cannot disagree at midnight
    outer = (time.strftime("%y-%m-%d_", now) if datestamp else "") + exp_name
    relative_path = outer
    if seed is not None:
        inner_prefix = time.strftime("%y-%m-%d_%H-%M-%S-", now) if datestamp else ""
        relative_path = osp.join(outer, "%s%s_s%s" % (inner_prefix, exp_name, seed))
    data_dir = osp.expanduser(data_dir if data_dir is not None else user_config.DEFAULT_DATA_DIR)
    return dict(output_dir=osp.join(data_dir, relative_path), exp_name=exp_name)


def check_output_dir(output_dir):
    """Raise UserError unless ``output_dir`` is a folder, or can be made one, that this user can write in.

    Nothing is created: the check walks up to the first part of the path that exists, which must be a
    folder (not a file) with write permission.
    """
    existing = osp.abspath(output_dir)
    while not osp.lexists(existing) and osp.dirname(existing) != existing:
        existing = osp.dirname(existing)
    if not osp.isdir(existing):
        raise UserError("cannot save the run in %s: %s is a file, not a folder; move it away, or choose another "
                        "--data_dir or --exp_name" % (output_dir, existing))
    if not os.access(existing, os.W_OK | os.X_OK):
        raise UserError("cannot save the run in %s: the folder %s is not writable by you; choose a --data_dir "
                        "you can write to" % (output_dir, existing))


# ----------------------------------------------------------------------------------------------------------
# launch.json: enough about a launch, as plain JSON, to start it again with --resume
# ----------------------------------------------------------------------------------------------------------

class _NotJSON(Exception):
    """A keyword argument that launch.json cannot hold (a lambda, an environment object, ...)."""


def _to_launch_json(value):
    """Encode a kwarg value as JSON; torch.nn activation classes become ``{"__callable__": "torch.nn.ReLU"}``."""
    from spinup_lite.utils.safe_eval import activation_path

    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (list, tuple)):
        return [_to_launch_json(item) for item in value]
    if isinstance(value, dict) and all(isinstance(key, str) for key in value):
        return {key: _to_launch_json(item) for key, item in value.items()}
    path = activation_path(value)
    if path is not None:
        return {"__callable__": path}
    raise _NotJSON(repr(value))


def _from_launch_json(value):
    """Inverse of :func:`_to_launch_json`; callables are looked up by the restricted evaluator only."""
    from spinup_lite.utils.safe_eval import safe_eval

    if isinstance(value, list):
        return [_from_launch_json(item) for item in value]
    if isinstance(value, dict):
        if set(value) == {"__callable__"}:
            return safe_eval(value["__callable__"])
        return {key: _from_launch_json(item) for key, item in value.items()}
    return value


def launch_record(exp_name, thunk, seed, num_cpu, kwargs):
    """What ``launch.json`` holds for this call, as a dict of plain JSON values (nothing is written).

    Fields: ``algo`` (the function's name, e.g. ``"ppo"``), ``thunk`` (its dotted path), ``exp_name``,
    ``seed``, ``num_cpu``, ``env_name`` (or None), ``kwargs`` (the other JSON-able keyword arguments; activation
    classes as ``{"__callable__": "torch.nn.ReLU"}``) and ``not_saved`` (names of kwargs that JSON cannot
    hold, with their repr; a launch with any of them cannot be resumed from the command line).
    """
    saved, not_saved = {}, {}
    for key, value in kwargs.items():
        if key in ("logger_kwargs", "env_name"):
            continue  # logger_kwargs is rebuilt from the run folder on resume; env_name has its own field
        try:
            saved[key] = _to_launch_json(value)
        except _NotJSON:
            not_saved[key] = repr(value)
    return dict(
        algo=getattr(thunk, "__name__", None),
        thunk="%s.%s" % (getattr(thunk, "__module__", "?"), getattr(thunk, "__qualname__", repr(thunk))),
        exp_name=exp_name,
        seed=seed,
        num_cpu=num_cpu,
        env_name=kwargs.get("env_name"),
        kwargs=saved,
        not_saved=not_saved,
    )


def write_launch_file(output_dir, exp_name, thunk, seed, num_cpu, kwargs):
    """Write ``output_dir/launch.json`` describing this call (see :func:`launch_record`), return the dict."""
    launch = launch_record(exp_name, thunk, seed, num_cpu, kwargs)
    os.makedirs(output_dir, exist_ok=True)
    with open(osp.join(output_dir, LAUNCH_FILE), "w") as f:
        json.dump(launch, f, indent=2, sort_keys=False)
    return launch


def read_launch_file(run_dir):
    """Read ``run_dir/launch.json`` back; ``kwargs`` are decoded (activation names become classes again).

    Raises:
        UserError: when the file is missing or unreadable.
    """
    path = osp.join(run_dir, LAUNCH_FILE)
    if not osp.isfile(path):
        raise UserError("%s has no %s, so it was not started by the spinup_lite launcher; give the folder of "
                        "one run (the one holding progress.txt)" % (run_dir, LAUNCH_FILE))
    try:
        with open(path) as f:
            launch = json.load(f)
        launch["kwargs"] = _from_launch_json(launch["kwargs"])
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise UserError("%s is damaged (%s); it cannot be used to resume the run" % (path, err))
    return launch


# ----------------------------------------------------------------------------------------------------------
# Running one experiment in a subprocess
# ----------------------------------------------------------------------------------------------------------

class ExperimentFailed(SystemExit):
    """The subprocess of an experiment exited with an error.

    It is a ``SystemExit``: left uncaught, a script stops with the subprocess's exit code and no extra
    traceback (the subprocess already printed its own). Catch it to carry on after a failed run.

    Attributes:
        exp_name (str), output_dir (str), returncode (int): what failed, where, and its exit code.
    """

    def __init__(self, exp_name, output_dir, returncode):
        super().__init__(returncode if returncode > 0 else 1)
        self.exp_name = exp_name
        self.output_dir = output_dir
        self.returncode = returncode

    def __str__(self):
        how = ("was stopped by signal %d" % -self.returncode if self.returncode < 0
               else "exited with code %d" % self.returncode)
        return ("experiment %s failed: its process %s (its own messages are above); what it saved so far is "
                "in %s" % (self.exp_name, how, self.output_dir))


def resolve_num_cpu(num_cpu):
    """``'auto'`` -> ``os.cpu_count()``; an int >= 1 is returned as is; anything else is a UserError."""
    if num_cpu == "auto":
        return os.cpu_count() or 1
    if isinstance(num_cpu, bool) or not isinstance(num_cpu, int) or num_cpu < 1:
        raise UserError("num_cpu must be a whole number of processes (1 or more) or 'auto', got %r" % (num_cpu,))
    return num_cpu


def _banner(lines, color):
    """Print ``lines`` between two rules, in colour when stdout is a terminal."""
    text = "\n".join([_RULE] + lines + [_RULE])
    if sys.stdout.isatty():
        from spinup_lite.utils.logx import colorize
        text = colorize(text, color, bold=True)
    print(text, flush=True)


def _encode_thunk(fn):
    """cloudpickle ``fn`` and make it a single command-line-safe word (zlib + urlsafe base64)."""
    import cloudpickle

    return base64.urlsafe_b64encode(zlib.compress(cloudpickle.dumps(fn))).decode("ascii")


def _subprocess_env():
    """os.environ plus a PYTHONPATH that lets the subprocess import spinup_lite and the caller's modules."""
    package_root = osp.dirname(osp.dirname(osp.dirname(osp.abspath(__file__))))
    paths = [package_root, os.getcwd()] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(dict.fromkeys(paths)))


def call_experiment(exp_name, thunk, seed=0, num_cpu=1, data_dir=None, datestamp=False, **kwargs):
    """Run ``thunk(seed=seed, logger_kwargs=..., **kwargs)`` in a fresh Python subprocess.

    First the call is checked without creating anything: the arguments of spinup_lite's algorithms and the
    environment's spaces (:func:`spinup_lite.utils.checks.check_training_call`) and the output folder
    (:func:`check_output_dir`). Then the output folder is locked (``run.lock``, see
    :mod:`spinup_lite.utils.run_lock`) for as long as the subprocess runs, a banner shows the name, the
    output folder and the kwargs, and ``launch.json`` is written into the output folder. After the run, a
    second banner says how to watch and plot the result. The subprocess dies with this process: killing the
    launcher stops the training.

    ``env_name`` is special: if it is one of the kwargs, the thunk gets ``env_fn`` instead, a function that
    calls ``gymnasium.make(env_name)`` (inside the subprocess). ``logger_kwargs``, when not given, comes from
    :func:`setup_logger_kwargs`; give it yourself to choose the folder (``--resume`` does this).

    The thunk is serialized with cloudpickle and run by ``python -m spinup_lite.utils.run_entrypoint``,
    which starts ``num_cpu`` processes linked by torch.distributed when ``num_cpu > 1``.

    Args:
        exp_name (str): name of the experiment (used for the output folder).
        thunk (callable): the training function, e.g. ``spinup_lite.ppo``.
        seed (int): seed for the random number generators, passed on to the thunk.
        num_cpu (int or 'auto'): number of processes; 'auto' uses every CPU.
        data_dir (str): folder for the results; None means ``DEFAULT_DATA_DIR`` from user_config.py.
        datestamp (bool): put the date and time into the folder names.
        **kwargs: passed on to the thunk.

    Returns:
        str: the output folder of the run.

    Raises:
        UserError: the call cannot work (bad arguments, spaces or output folder), or another process is
            writing into the output folder; nothing was created or started.
        ExperimentFailed: the subprocess exited with an error (after printing its own message).
    """
    num_cpu = resolve_num_cpu(num_cpu)
    kwargs["seed"] = seed
    if "logger_kwargs" not in kwargs:
        kwargs["logger_kwargs"] = setup_logger_kwargs(exp_name, seed, data_dir, datestamp)
    output_dir = kwargs["logger_kwargs"]["output_dir"]
    checks.check_training_call(thunk, {key: value for key, value in kwargs.items() if key != "logger_kwargs"},
                               num_cpu)
    check_output_dir(output_dir)

    lock = run_lock.lock_run_dir(output_dir)
    try:
        _run_in_subprocess(exp_name, thunk, num_cpu, output_dir, kwargs)
    finally:
        if lock is not None:
            lock.release()

    folder = shlex.quote(output_dir)
    _banner(["Finished experiment %s; its results are in %s" % (exp_name, output_dir),
             "",
             "Watch the trained agent:  python -m spinup_lite.run test_policy %s" % folder,
             "Plot the learning curve:  python -m spinup_lite.run plot %s" % folder,
             "Train it for longer:      python -m spinup_lite.run --resume %s --epochs N" % folder],
            color="green")
    return output_dir


def _run_in_subprocess(exp_name, thunk, num_cpu, output_dir, kwargs):
    """The part of :func:`call_experiment` that runs while the lock of ``output_dir`` is held."""
    from spinup_lite.utils.logx import convert_json
    from spinup_lite.utils.run_entrypoint import PARENT_PID_ENV

    seed = kwargs["seed"]
    shown = {key: value for key, value in kwargs.items() if key != "logger_kwargs"}
    _banner(["Running experiment: %s" % exp_name,
             "Results go to:      %s" % output_dir,
             "Processes:          %d" % num_cpu,
             "with these arguments:",
             json.dumps(convert_json(shown), indent=4, sort_keys=True)], color="cyan")
    write_launch_file(output_dir, exp_name, thunk, seed, num_cpu,
                      {key: value for key, value in kwargs.items() if key != "seed"})

    def thunk_with_env():
        # Runs inside the subprocess: only there is the environment made.
        if "env_name" in kwargs:
            import gymnasium

            env_name = kwargs.pop("env_name")
            kwargs["env_fn"] = lambda: gymnasium.make(env_name)
        thunk(**kwargs)

    command = [sys.executable, "-m", "spinup_lite.utils.run_entrypoint", "--num_cpu", str(num_cpu),
               _encode_thunk(thunk_with_env)]
    # The subprocess must not outlive this process (PARENT_PID_ENV), and this process holds the folder's
    # lock for it (HELD_BY_LAUNCHER_ENV), so its logger does not try to take the lock a second time.
    env = dict(_subprocess_env(), **{PARENT_PID_ENV: str(os.getpid()),
                                     run_lock.HELD_BY_LAUNCHER_ENV: osp.realpath(output_dir)})
    returncode = subprocess.run(command, env=env).returncode
    if returncode != 0:
        failure = ExperimentFailed(exp_name, output_dir, returncode)
        print("spinup_lite: error: %s" % failure, file=sys.stderr, flush=True)
        raise failure


# ----------------------------------------------------------------------------------------------------------
# Names of variants
# ----------------------------------------------------------------------------------------------------------

def default_shorthand(key):
    """The automatic shorthand of a parameter: first three letters of each ':'-separated part, joined by '-'.

    Only letters and digits of those three characters are kept:
    ``'clip_ratio'`` -> ``'cli'``, ``'ac_kwargs:activation'`` -> ``'ac-act'``.
    """
    return "-".join(re.sub(r"[^A-Za-z0-9]", "", part[:3]) for part in key.split(":"))


def value_to_str(value):
    """Write a value the way it appears in a folder name: lower case, only letters, digits and '-'.

    ``0.1`` -> ``'0-1'``, ``[32, 32]`` -> ``'32-32'``, ``torch.nn.ReLU`` -> ``'relu'``, ``-0.5`` -> ``'neg0-5'``.
    """
    if callable(value) and hasattr(value, "__name__"):  # classes and functions by their name
        text = value.__name__
    else:
        text = str(value)
    prefix = "neg" if isinstance(value, (int, float)) and not isinstance(value, bool) and value < 0 else ""
    return prefix + re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def _lookup(variant, key):
    """``variant[key]``, following ':'-separated parts into nested dicts when the variant is nested."""
    if key in variant:
        return variant[key]
    node = variant
    for part in key.split(":"):
        node = node[part]
    return node


def _nest(flat):
    """``{'a:b': 1, 'a:c': 2, 'd': 3}`` -> ``{'a': {'b': 1, 'c': 2}, 'd': 3}``.

    Shallow keys are set first, so ``'ac_kwargs'`` (a whole dict) and ``'ac_kwargs:activation'`` combine:
    the sub-key is added to (a copy of) the dict. Dicts are copied, never changed in place, because the
    same value object is shared by several variants.
    """
    nested = {}
    for key in sorted(flat, key=lambda k: k.count(":")):
        value = flat[key]
        parts = key.split(":")
        node = nested
        for depth, part in enumerate(parts[:-1]):
            child = node.get(part, {})
            if not isinstance(child, dict):
                raise UserError("%s sets a part of %s, but %s is also given as %r, which is not a dict"
                                % (key, ":".join(parts[:depth + 1]), ":".join(parts[:depth + 1]), child))
            node[part] = child = dict(child)
            node = child
        node[parts[-1]] = dict(value) if isinstance(value, dict) else value
    return nested


# ----------------------------------------------------------------------------------------------------------
# ExperimentGrid
# ----------------------------------------------------------------------------------------------------------

class ExperimentGrid:
    """Run a training function for every combination of hyperparameter values, one run after another.

    Example::

        grid = ExperimentGrid(name="ppo-cartpole")
        grid.add("env_name", "CartPole-v1", "", True)
        grid.add("seed", [0, 10])
        grid.add("ac_kwargs:hidden_sizes", [(32,), (64, 64)], "hid")
        grid.run(ppo)   # 4 runs, in data/ppo-cartpole_cartpole-v1_hid32/... and ..._hid64-64/...
    """

    def __init__(self, name=""):
        """
        Args:
            name (str): the start of every run's name (may be empty if each run has something in its name).
        """
        if not isinstance(name, str):
            raise UserError("the name of an ExperimentGrid must be a string, got %r" % (name,))
        self.name = name
        self.keys, self.vals, self.shorthands, self.in_names = [], [], [], []

    def add(self, key, vals, shorthand=None, in_name=False):
        """Add a parameter and the values it takes.

        Args:
            key (str): the keyword argument of the thunk; ``'a:b'`` means ``a=dict(b=...)``.
            vals: one value, or a list of values (a tuple counts as one value, e.g. hidden sizes).
            shorthand (str): how the parameter is written in run names. None builds one from the key
                (first three letters of each ':'-separated part; ``DEFAULT_SHORTHAND = False`` in
                user_config.py uses the whole key instead). ``''`` writes the value alone.
            in_name (bool): put this parameter in run names even if it takes only one value.
        """
        if not isinstance(key, str) or not key:
            raise UserError("a grid parameter needs a name (a non-empty string), got %r" % (key,))
        if key in self.keys:
            raise UserError("the grid parameter %s was added twice; give all its values in one add()" % key)
        if key in _RESERVED_GRID_KEYS:
            raise UserError("%s cannot be a grid parameter: pass it to ExperimentGrid.run() instead" % key)
        if not isinstance(vals, list):
            vals = [vals]
        if not vals:
            raise UserError("the grid parameter %s was given no values" % key)
        if shorthand is None:
            shorthand = default_shorthand(key) if user_config.DEFAULT_SHORTHAND else key.replace(":", "-")
        self.keys.append(key)
        self.vals.append(vals)
        self.shorthands.append(shorthand)
        self.in_names.append(bool(in_name))

    def print(self):
        """Print the grid: each parameter with its shorthand and values, and how many runs it makes."""
        lines = ["ExperimentGrid %r: every combination of the values below, %d run(s)"
                 % (self.name, self._count())]
        key_width = max([len(key) for key in self.keys] + [3])
        short_width = max([len(shorthand) for shorthand in self.shorthands] + [5]) + 2
        lines.append("  %s  %s  %s" % ("key".ljust(key_width), "short".ljust(short_width), "values"))
        for key, vals, shorthand in zip(self.keys, self.vals, self.shorthands):
            shown = ", ".join(_describe(value) for value in vals)
            lines.append("  %s  %s  %s" % (key.ljust(key_width), ("[%s]" % shorthand).ljust(short_width), shown))
        _banner(lines, color="cyan")

    def _count(self):
        count = 1
        for vals in self.vals:
            count *= len(vals)
        return count

    def variants(self):
        """Every combination of values, as a list of kwargs dicts (the first parameter added varies slowest).

        Keys with colons become nested dicts: ``'base:param:a'`` = 1 and ``'base:param:b'`` = 2 give
        ``{'base': {'param': {'a': 1, 'b': 2}}}``.
        """
        return [_nest(dict(zip(self.keys, combination))) for combination in itertools.product(*self.vals)]

    def variant_name(self, variant):
        """The run name of a variant: the grid's name, then ``shorthand + value`` for each parameter that
        takes several values (or has ``in_name``), joined by underscores. The seed is never included.

        Args:
            variant (dict): one element of :meth:`variants` (nested or with ':' keys).
        """
        parts = [self.name] if self.name else []
        for key, vals, shorthand, in_name in zip(self.keys, self.vals, self.shorthands, self.in_names):
            if key == "seed" or not (in_name or len(vals) > 1):
                continue
            part = shorthand + value_to_str(_lookup(variant, key))
            if part:
                parts.append(part)
        return "_".join(parts)

    def run(self, thunk, num_cpu=1, data_dir=None, datestamp=False, num_workers=1, backend="local",
            ray_address=None, incremental=False, status_only=False):
        """Run every variant with :func:`call_experiment`: one after another, in a pool of local processes,
        or as Ray tasks.

        All variants are checked (as :func:`call_experiment` checks one) before the first one starts. This is
        :func:`run_grids` with this grid alone, which documents the options in full.

        Args:
            thunk (callable or str): the training function, or the name of a grid parameter whose values
                are training functions.
            num_cpu (int or 'auto'), data_dir (str), datestamp (bool): as in :func:`call_experiment`.
            num_workers (int): with the local backend, how many runs go at once (each in a worker process,
                with one torch thread per training process). 1 runs them in this process, one by one.
            backend (str): ``'local'`` (this machine) or ``'ray'`` (one Ray task per run, needing ``num_cpu``
                CPUs; ``pip install ray``).
            ray_address (str): the Ray cluster to join (``'auto'``, ``'HOST:6379'``); None starts a Ray
                instance on this machine unless ``ray.init`` was called already.
            incremental (bool): skip finished runs, continue interrupted ones from their checkpoint, leave
                alone the ones another process is running; print a line per run with its progress.
            status_only (bool): with ``incremental``, only print where every run stands.

        Returns:
            dict: outcome (``'finished'``, ``'resumed'``, ``'done'``, ``'running'``, ``'failed'``) -> list of
            the output folders of the runs with that outcome (with ``status_only``: state -> folders).

        Raises:
            UserError: a variant cannot work, its folder is in use, or the options do not fit together;
                nothing was started.
            ExperimentFailed: a run failed. One by one, the runs after it are not started; in parallel, the
                other runs go on, and the first failure is raised at the end.
        """
        return run_grids([(self, thunk)], num_cpu=num_cpu, data_dir=data_dir, datestamp=datestamp,
                         num_workers=num_workers, backend=backend, ray_address=ray_address,
                         incremental=incremental, status_only=status_only)

    def jobs(self, thunk, num_cpu=1, data_dir=None, datestamp=False):
        """The runs of this grid, checked, with their folders; nothing is created or started.

        Returns:
            list of :class:`GridRun`, in the order of :meth:`variants`.

        Raises:
            UserError: a variant cannot work (bad arguments or spaces, a folder that cannot be written,
                two variants in one folder, an empty name, shared shorthands).
        """
        if isinstance(thunk, str) and thunk not in self.keys:
            raise UserError("thunk %r is not a grid parameter; give a function or the name of a parameter "
                            "whose values are functions" % thunk)
        if not isinstance(thunk, str) and not callable(thunk):
            raise UserError("thunk must be a function (or the name of a grid parameter), got %r" % (thunk,))
        processes = resolve_num_cpu(num_cpu)
        variants = self.variants()
        names = [self.variant_name(variant) for variant in variants]
        if not all(names):
            raise UserError("some runs would have an empty name; give the ExperimentGrid a name")
        self._check_shorthands()
        self._check_distinct_folders(variants, names)
        # Every run is checked before the first one starts (or anything is printed or created), so that a
        # mistake in the last variant does not show up hours later.
        calls = [self._call_of(thunk, variant) for variant in variants]
        runs = []
        for (function, kwargs), name in zip(calls, names):
            checks.check_training_call(function, kwargs, processes)
            output_dir = setup_logger_kwargs(name, kwargs.get("seed", 0), data_dir, datestamp)["output_dir"]
            check_output_dir(output_dir)
            runs.append(GridRun(name, function, kwargs, output_dir))
        return runs

    @staticmethod
    def _call_of(thunk, variant):
        """``(function, kwargs)`` of one variant: ``thunk`` itself, or the variant's value of it."""
        kwargs = dict(variant)
        function = kwargs.pop(thunk) if isinstance(thunk, str) else thunk
        if not callable(function):
            raise UserError("the value %r of the grid parameter %s is not a function" % (function, thunk))
        return function, kwargs

    def _check_shorthands(self):
        """Parameters that appear in run names must not share a shorthand (``train_pi_iters`` and
        ``train_v_iters`` are both ``tra``), or their values could not be told apart."""
        seen = {}
        for key, vals, shorthand, in_name in zip(self.keys, self.vals, self.shorthands, self.in_names):
            if key == "seed" or not (in_name or len(vals) > 1) or not shorthand:
                continue
            if shorthand in seen:
                raise UserError("%s and %s would both be written %r in run names; give one of them another "
                                "shorthand (on the command line: --%s[short] ...)"
                                % (seen[shorthand], key, shorthand, key))
            seen[shorthand] = key

    def _check_distinct_folders(self, variants, names):
        """Two variants must not write into the same folder (same name and seed)."""
        seen = {}
        for variant, name in zip(variants, names):
            where = (name, repr(variant.get("seed")))
            if where in seen:
                raise UserError("two runs would be saved in the same folder %r (seed %s): their values look the "
                                "same in a folder name; make the values or shorthands distinct"
                                % (name, where[1]))
            seen[where] = variant


def _describe(value):
    """Short text for a value in the grid printout (activation classes by their torch.nn name)."""
    from spinup_lite.utils.safe_eval import activation_path

    path = activation_path(value) if isinstance(value, type) else None
    if path:
        return path
    if callable(value) and hasattr(value, "__name__"):
        return value.__name__
    return repr(value)


# ----------------------------------------------------------------------------------------------------------
# Running the runs of grids: one by one, in a pool of local processes, or as Ray tasks; incrementally
# ----------------------------------------------------------------------------------------------------------

BACKENDS = ("local", "ray")
# What a run printed, when it ran in a worker process or a Ray task (appended to on every launch).
RUN_LOG_FILE = "stdout.txt"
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


def _duration(seconds):
    """``'0.4 s'``, ``'45 s'``, ``'12 min'``, ``'3.4 h'``, ``'2.1 days'``."""
    if seconds < 10:
        return "%.1f s" % seconds
    if seconds < 90:
        return "%d s" % round(seconds)
    if seconds < 90 * 60:
        return "%d min" % round(seconds / 60)
    if seconds < 48 * 3600:
        return "%.1f h" % (seconds / 3600)
    return "%.1f days" % (seconds / 86400)


class _Progress:
    """Prints where the runs stand: a table before the launch, and a line each time a run comes back.

    The training time left is estimated from measured epochs: a run's own seconds per epoch, else the mean
    of the runs of the same name (its other seeds), else of the runs of the same function. Runs with nothing
    measured yet are left out of the estimate, which then says so.
    """

    def __init__(self, runs, at_once):
        self.runs, self.at_once = runs, at_once
        self.outcomes = {}   # index in runs -> outcome word
        self.failures = []   # (run, message, returncode)

    def _seconds_left(self, indices):
        measured = {}
        for run in self.runs:
            if run.seconds_per_epoch:
                for key in (("name", run.name), ("function", _function_name(run.function))):
                    measured.setdefault(key, []).append(run.seconds_per_epoch)
        total, complete = 0.0, True
        for index in indices:
            run = self.runs[index]
            left = run.epochs_left()
            if left == 0:
                continue
            same_name = measured.get(("name", run.name))
            same_function = measured.get(("function", _function_name(run.function)))
            per_epoch = run.seconds_per_epoch or _mean(same_name) or _mean(same_function)
            if left is None or per_epoch is None:
                complete = False
                continue
            total += left * per_epoch
        return total, complete

    def _estimate(self, indices):
        seconds, complete = self._seconds_left(indices)
        if not complete and not seconds:
            return "no estimate of the time left until an epoch has been measured"
        if complete and not seconds:
            return "nothing left to train"
        text = "about %s of training left" % _duration(seconds)
        if self.at_once > 1 and seconds:
            text += " (about %s with %d at a time)" % (_duration(seconds / self.at_once), self.at_once)
        if not complete:
            text += ", not counting the runs with no epoch measured yet"
        return text

    def print_table(self, title):
        """One line per run (done, running or left, with epochs, time per epoch and time left), a summary."""
        width = max(len(run.label) for run in self.runs)
        lines = [title]
        for index, run in enumerate(self.runs):
            word = {RUN_DONE: "done", RUN_RUNNING: "running"}.get(run.state, "left")
            epochs = "%d/%s epochs" % (run.epochs_done, "?" if run.epochs is None else run.epochs)
            details = []
            if run.seconds_per_epoch:
                details.append("%s per epoch" % _duration(run.seconds_per_epoch))
            if run.state == RUN_RUNNING:
                pid, _ = run_lock.read_holder(run.output_dir)
                details.append("by process %s" % pid if pid else "by another process")
            elif run.state == RUN_PARTIAL:
                details.append("continues from its checkpoint")
            if run.state != RUN_DONE:
                seconds, complete = self._seconds_left([index])
                if complete:
                    details.append("about %s left" % _duration(seconds))
            lines.append(("  %-7s  %s  %-16s %s" % (word, run.label.ljust(width), epochs, ", ".join(details))).rstrip())
        states = [run.state for run in self.runs]
        lines.append("%d done, %d running elsewhere, %d left (%d to continue from a checkpoint); %s."
                     % (states.count(RUN_DONE), states.count(RUN_RUNNING),
                        states.count(RUN_NEW) + states.count(RUN_PARTIAL), states.count(RUN_PARTIAL),
                        self._estimate(range(len(self.runs)))))
        print("\n".join(lines), flush=True)

    def report(self, index, outcome, message=None, seconds=None, returncode=1):
        """A run came back: print one line with its outcome and where the whole grid stands."""
        run = self.runs[index]
        self.outcomes[index] = outcome
        if outcome == "failed":
            self.failures.append((run, message, returncode))
        waiting = [i for i in range(len(self.runs)) if i not in self.outcomes]
        for i in waiting:
            self.runs[i].refresh()
        words = list(self.outcomes.values())
        done = sum(words.count(word) for word in ("finished", "resumed", "done"))
        # A run waiting its turn whose folder is locked is being trained now, by one of our workers or not.
        running = words.count("running") + sum(self.runs[i].state == RUN_RUNNING for i in waiting)
        how = {"finished": "finished", "resumed": "finished (continued from its checkpoint)",
               "done": "was done already", "running": "is running in another process: left alone",
               "failed": "FAILED"}[outcome]
        took = " in %s" % _duration(seconds) if seconds is not None and outcome in ("finished", "resumed") else ""
        print("[%d/%d] %s %s%s. %d done, %d running, %d left, %d failed; %s." % (
            len(self.outcomes), len(self.runs), run.label, how, took, done, running,
            len(self.runs) - done - running - words.count("failed"), words.count("failed"),
            self._estimate(waiting)), flush=True)
        if message:
            print("  %s" % message, flush=True)


def _mean(values):
    return sum(values) / len(values) if values else None


def _function_name(function):
    return "%s.%s" % (getattr(function, "__module__", "?"), getattr(function, "__qualname__", repr(function)))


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


def _launch(run, options):
    """Start, continue or skip one run, in this process; returns the outcome word.

    Raises what :func:`call_experiment` raises.
    """
    resume = False
    if options["incremental"]:
        state = run.refresh()   # decided now, not when the grid started: another grid may have run it since
        if state in (RUN_DONE, RUN_RUNNING):
            return state
        resume = state == RUN_PARTIAL
    kwargs = dict(run.kwargs)
    if resume:
        # The resume of `python -m spinup_lite.run --resume`: the same folder, with resume=True.
        kwargs["logger_kwargs"] = dict(output_dir=run.output_dir, exp_name=run.name, resume=True)
    elif options["fixed_folders"]:
        kwargs["logger_kwargs"] = dict(output_dir=run.output_dir, exp_name=run.name)
    call_experiment(run.name, run.function, num_cpu=options["num_cpu"], data_dir=options["data_dir"],
                    datestamp=options["datestamp"], **kwargs)
    return "resumed" if resume else "finished"


def _run_one_by_one(runs, todo, options, progress):
    for position, index in enumerate(todo):
        start = time.time()
        try:
            outcome = _launch(runs[index], options)
        except ExperimentFailed:
            left = len(todo) - position - 1
            if left:
                print("spinup_lite: the %d run(s) after it in the grid were not started" % left,
                      file=sys.stderr, flush=True)
            raise
        if options["incremental"] or len(todo) > 1:
            progress.report(index, outcome, seconds=time.time() - start)


@contextlib.contextmanager
def _output_to(path):
    """Send everything this process and its children write to stdout and stderr to the file ``path``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(path, "ab") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])


@contextlib.contextmanager
def _one_torch_thread():
    """Training processes started meanwhile use one thread each: several runs share the machine's cores."""
    before = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = before


def _launch_in_worker(payload):
    """What a pool worker or a Ray task runs: one run, its output in its folder's stdout.txt.

    Args:
        payload (bytes): cloudpickled ``(index, GridRun, options)``.

    Returns:
        ``(index, outcome, message, seconds, returncode)``; it never raises, so one broken run does not take
        the pool down.
    """
    import cloudpickle

    index, run, options = cloudpickle.loads(payload)
    start = time.time()
    if options["incremental"] and run.refresh() in (RUN_DONE, RUN_RUNNING):
        return index, run.state, None, None, 0
    try:
        os.makedirs(run.output_dir, exist_ok=True)
        with _one_torch_thread(), _output_to(osp.join(run.output_dir, RUN_LOG_FILE)):
            outcome = _launch(run, options)
        return index, outcome, None, time.time() - start, 0
    except ExperimentFailed as failure:
        return index, "failed", str(failure), time.time() - start, failure.code
    except UserError as err:
        if run.refresh() == RUN_RUNNING:   # another process took its lock since we looked
            return index, "running", None, None, 0
        return index, "failed", " ".join(str(err).split()), None, 2


def _pool_worker_init(parent_pid):
    """A pool worker dies with the process that made the pool, even when that one is killed with SIGKILL."""
    from spinup_lite.utils import run_entrypoint

    os.environ[run_entrypoint.PARENT_PID_ENV] = str(parent_pid)
    run_entrypoint.die_with_parent()


def _run_in_pool(runs, todo, options, num_workers, progress):
    import concurrent.futures
    import multiprocessing

    import cloudpickle

    # spawn: a fresh interpreter per worker, rather than a fork of this one (which has torch and an
    # environment loaded, and maybe threads).
    pool = concurrent.futures.ProcessPoolExecutor(num_workers, mp_context=multiprocessing.get_context("spawn"),
                                                  initializer=_pool_worker_init, initargs=(os.getpid(),))
    try:
        futures = {pool.submit(_launch_in_worker, cloudpickle.dumps((index, runs[index], options))): index
                   for index in todo}
        for future in concurrent.futures.as_completed(futures):
            try:
                index, outcome, message, seconds, returncode = future.result()
            except Exception as err:   # the worker process itself died
                index, outcome, message, seconds, returncode = futures[future], "failed", repr(err), None, 1
            progress.report(index, outcome, message, seconds, returncode)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _connect_ray(address):
    """Import ray (an optional extra) and join the cluster at ``address``, or start a local instance.

    Nothing is done when ``ray.init`` was called already (a test's ``ray.init(num_cpus=2)``, say).

    Returns:
        ``(ray, started_here)``: the module, and whether this call connected (so must disconnect).
    """
    try:
        import ray
    except ImportError:
        raise UserError("the Ray backend needs the ray package: pip install \"spinup_lite[ray]\" (or pip install "
                        "ray), or use the local backend with --workers N")
    if ray.is_initialized():
        return ray, False
    try:
        if address is None:
            ray.init(include_dashboard=False)
        else:
            ray.init(address=address)
    except (ConnectionError, ValueError, RuntimeError) as err:
        raise UserError("cannot join the Ray cluster at %s (%s); start it with `ray start --head`, or leave the "
                        "address out to start Ray on this machine only"
                        % (address, " ".join(str(err).split())[:200]))
    return ray, True


def _run_on_ray(ray, runs, todo, options, progress):
    import cloudpickle

    task = ray.remote(_launch_in_worker)
    refs = {}
    for index in todo:
        payload = cloudpickle.dumps((index, runs[index], options))
        ref = task.options(num_cpus=options["num_cpu"], name="spinup_lite " + runs[index].label).remote(payload)
        refs[ref] = index
    pending = list(refs)
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for ref in ready:
            try:
                index, outcome, message, seconds, returncode = ray.get(ref)
            except Exception as err:   # the task's worker died, or Ray gave up on it
                text = " ".join(str(err).split())[:300]
                index, outcome, message, seconds, returncode = refs[ref], "failed", text, None, 1
            progress.report(index, outcome, message, seconds, returncode)
