"""Run experiments: one call, or a whole grid of hyperparameter combinations.

* :func:`setup_logger_kwargs` decides where a run saves its results.
* :func:`call_experiment` runs one training function in a fresh Python subprocess (so nothing leaks from one
  run into the next), after writing ``launch.json`` so that the run can be resumed later. The call is checked
  before anything is created; the subprocess dies with its launcher, and the run folder is locked against a
  second writer while it runs.
* :class:`ExperimentGrid` runs every combination of the hyperparameter values you give it, one after the
  other, and names each run after the values that differ.

Where results go (``data_dir`` defaults to ``DEFAULT_DATA_DIR`` in ``spinup_lite/user_config.py``)::

    data_dir/[outer_prefix]exp_name[suffix]/[inner_prefix]exp_name[suffix]_s[seed]

``outer_prefix`` is ``YY-MM-DD_`` and ``inner_prefix`` is ``YY-MM-DD_HH-MM-SS-`` when ``datestamp`` is on
(or ``FORCE_DATESTAMP`` is set), otherwise both are empty. The ``suffix`` names the hyperparameters that take
several values in a grid (never the seed): ``_cli0-1_h32-32`` for ``clip_ratio=0.1`` and ``hid=[32,32]``.
Runs that differ only in their seed share the outer folder, which is how the plotter groups them.
"""
import base64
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


def write_launch_file(output_dir, exp_name, thunk, seed, num_cpu, kwargs):
    """Write ``output_dir/launch.json`` describing this call, and return the dict written.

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
    launch = dict(
        algo=getattr(thunk, "__name__", None),
        thunk="%s.%s" % (getattr(thunk, "__module__", "?"), getattr(thunk, "__qualname__", repr(thunk))),
        exp_name=exp_name,
        seed=seed,
        num_cpu=num_cpu,
        env_name=kwargs.get("env_name"),
        kwargs=saved,
        not_saved=not_saved,
    )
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

    def run(self, thunk, num_cpu=1, data_dir=None, datestamp=False):
        """Run every variant with :func:`call_experiment`, one after another.

        All variants are checked (as :func:`call_experiment` checks one) before the first one starts.

        Args:
            thunk (callable or str): the training function, or the name of a grid parameter whose values
                are training functions.
            num_cpu (int or 'auto'), data_dir (str), datestamp (bool): as in :func:`call_experiment`.

        Raises:
            UserError: a variant cannot work, or its folder is in use; nothing was started.
            ExperimentFailed: a run failed; the runs after it are not started.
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
        for (function, kwargs), name in zip(calls, names):
            checks.check_training_call(function, kwargs, processes)
            output_dir = setup_logger_kwargs(name, kwargs.get("seed", 0), data_dir, datestamp)["output_dir"]
            check_output_dir(output_dir)
            run_lock.check_not_locked(output_dir)
        self.print()
        unique_names = sorted(set(names))
        print("The runs are saved under these names (each once per seed):\n" +
              "\n".join("  " + name for name in unique_names), flush=True)

        wait = _wait_before_launch()
        if len(variants) > 1 and wait > 0:
            print("Launching %d runs in %g seconds; press Ctrl-C to stop." % (len(variants), wait), flush=True)
            time.sleep(wait)

        for index, ((function, kwargs), name) in enumerate(zip(calls, names)):
            try:
                call_experiment(name, function, num_cpu=num_cpu, data_dir=data_dir, datestamp=datestamp, **kwargs)
            except ExperimentFailed:
                left = len(variants) - index - 1
                if left:
                    print("spinup_lite: the %d run(s) after it in the grid were not started" % left,
                          file=sys.stderr, flush=True)
                raise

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
