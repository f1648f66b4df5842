"""ExperimentGrid: every combination of hyperparameter values, each run named after the values that differ.

How the runs are then started (one by one, in a local pool, on Ray, incrementally) is
:func:`spinup_lite.utils.grid_runner.run_grids`. Part of :mod:`spinup_lite.utils.run_utils`, which gathers
the launcher's public names.
"""
import itertools
import re

from spinup_lite import user_config
from spinup_lite.utils import checks
from spinup_lite.utils.errors import UserError
from spinup_lite.utils.experiment import _banner, resolve_num_cpu
from spinup_lite.utils.grid_runner import run_grids
from spinup_lite.utils.grid_runs import GridRun
from spinup_lite.utils.run_folder import check_output_dir, setup_logger_kwargs

# Names that ExperimentGrid.run passes to call_experiment itself, so they cannot be grid parameters.
_RESERVED_GRID_KEYS = ("exp_name", "thunk", "num_cpu", "data_dir", "datestamp")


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
