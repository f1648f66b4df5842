"""Logging, saving and checkpointing for training runs.

A training function creates one :class:`EpochLogger` and uses it for everything it writes to disk:

* diagnostics: ``store`` values during an epoch, ``log_tabular`` their statistics at its end, and
  ``dump_tabular`` prints an aligned table and appends one row to ``progress.txt``;
* the configuration: ``save_config(locals())`` writes ``config.json``;
* the trained model: ``setup_pytorch_saver`` once, then ``save_state`` every few epochs writes the
  actor-critic's ``state_dict`` plus a JSON description of how to rebuild it (no pickled objects), and the
  environment as its Gymnasium id and kwargs;
* resume points: ``save_checkpoint`` at the end of every epoch, ``load_checkpoint`` at the start of a
  resumed run.

Only the process with rank 0 prints or writes; statistics are computed over the values of all processes.
A write that fails (a full disk, a read-only or vanished folder) raises a one-line UserError naming the file,
what was kept and how to continue (:mod:`spinup_lite.utils.write_errors`); nothing half-written is left in
place of a good file.
"""
import atexit
import contextlib
import errno
import importlib
import json
import os
import os.path as osp
import random
import time

import numpy as np
import torch

from spinup_lite.utils import parallel, run_lock, write_errors
from spinup_lite.utils.errors import UserError

_COLORS = dict(gray=30, red=31, green=32, yellow=33, blue=34, magenta=35, cyan=36, white=37, crimson=38)


def colorize(string, color, bold=False, highlight=False):
    """Wrap ``string`` in ANSI escape codes for a terminal colour (``color`` is a name in ``_COLORS``)."""
    code = _COLORS[color] + (10 if highlight else 0)
    attrs = [str(code)] + (["1"] if bold else [])
    return "\x1b[%sm%s\x1b[0m" % (";".join(attrs), string)


# ----------------------------------------------------------------------------------------------------------
# JSON helpers: configs, model descriptions and environments are stored as JSON, never as pickles.
# ----------------------------------------------------------------------------------------------------------

def dotted_path(obj):
    """``torch.nn.ReLU`` -> ``'torch.nn.modules.activation.ReLU'``: an importable name for a class/function."""
    return "%s.%s" % (obj.__module__, obj.__qualname__)


def import_dotted(path):
    """Inverse of :func:`dotted_path`: import ``'package.module.Name'`` and return ``Name``."""
    module_name, _, attr = path.rpartition(".")
    try:
        return getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError, ValueError) as err:
        raise UserError("cannot import %r (%s); is the package that defines it installed?" % (path, err))


def convert_json(obj):
    """Turn ``obj`` into something ``json.dump`` accepts, keeping as much information as possible.

    Numbers, strings, lists and dicts pass through; numpy scalars become numbers; classes and functions
    become their dotted path; a lambda or other object becomes its ``repr``, plus its ``__dict__`` when it
    has one (so a config shows *what* was passed even when it cannot be rebuilt from the file).
    """
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {str(convert_json(k)): convert_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [convert_json(x) for x in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, type) or (callable(obj) and hasattr(obj, "__qualname__") and "<" not in obj.__qualname__):
        return dotted_path(obj)
    if hasattr(obj, "__dict__") and obj.__dict__ and not callable(obj):
        return {repr(obj): convert_json(vars(obj))}
    return repr(obj)


def space_to_json(space):
    """Describe a Gymnasium ``Box`` or ``Discrete`` space as a JSON-able dict."""
    from gymnasium import spaces

    if isinstance(space, spaces.Box):
        return dict(type="Box", low=space.low.tolist(), high=space.high.tolist(),
                    shape=list(space.shape), dtype=str(space.dtype))
    if isinstance(space, spaces.Discrete):
        return dict(type="Discrete", n=int(space.n), start=int(space.start))
    raise UserError("only Box and Discrete spaces can be saved, got %s" % type(space).__name__)


def space_from_json(desc):
    """Rebuild a space written by :func:`space_to_json`."""
    from gymnasium import spaces

    if desc["type"] == "Box":
        return spaces.Box(low=np.array(desc["low"], dtype=desc["dtype"]),
                          high=np.array(desc["high"], dtype=desc["dtype"]), dtype=desc["dtype"])
    return spaces.Discrete(desc["n"], start=desc.get("start", 0))


def env_to_json(env):
    """The Gymnasium id, kwargs and time limit that rebuild ``env`` with ``gymnasium.make``, or None.

    Returns None for an environment that was not made by ``gymnasium.make`` (it has no ``spec``) or whose
    kwargs cannot be written as JSON (an object passed as a kwarg).
    """
    spec = getattr(env, "spec", None)
    if spec is None:
        return None
    desc = dict(id=spec.id, kwargs=dict(spec.kwargs), max_episode_steps=spec.max_episode_steps)
    try:
        json.dumps(desc)
    except TypeError:
        return None
    return desc


def make_env_from_json(desc, **make_kwargs):
    """``gymnasium.make`` the environment described by :func:`env_to_json` (extra kwargs such as render_mode)."""
    import gymnasium as gym

    kwargs = dict(desc.get("kwargs") or {}, **make_kwargs)
    return gym.make(desc["id"], max_episode_steps=desc.get("max_episode_steps"), **kwargs)


def _atomic_write(path, write, binary=False):
    """Write a file so that a crash mid-way leaves the previous version intact (tmp file + rename).

    ``write(f)`` fills the open tmp file. If it fails (a full disk, say), the tmp file is removed again, so
    that it takes no space, and the error goes on.
    """
    tmp = path + ".tmp"
    try:
        with open(tmp, "wb" if binary else "w") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise


def _atomic_json(path, data):
    _atomic_write(path, lambda f: json.dump(data, f, indent=4, sort_keys=True))


def _atomic_torch(path, obj):
    _atomic_write(path, lambda f: write_errors.torch_save(obj, f), binary=True)


def _append_all(file, data):
    """Append the bytes ``data`` to the unbuffered ``file``, all of them or up to the write that fails.

    Unbuffered, so that a row the disk has no room for is not kept in memory and tried again at exit; a
    row cut short by a full disk is left out when the run resumes, like one cut short by a crash.
    """
    view = memoryview(data)
    while view:
        view = view[file.write(view):]


# What to do about a checkpoint.pt that cannot be read (the launcher's --resume says the same).
DAMAGED_CHECKPOINT_ADVICE = ("the run cannot be resumed from it: start it over (with another --exp_name, or "
                             "after deleting the folder); its saved model can still be watched with test_policy")


def _damaged(path, err, advice):
    reason = " ".join(str(err).split()) or type(err).__name__
    if len(reason) > 120:
        reason = reason[:117] + "..."
    return UserError("%s is damaged (cut short, or not a file that torch.save wrote: %s); %s" % (path, reason, advice))


def check_torch_file(path, advice):
    """Raise UserError (``advice`` says what to do) unless ``path`` looks like a whole ``torch.save`` file.

    Cheap: only the zip directory at the end of the file is read, which is missing from a file cut short and
    from anything that is not such a file. :func:`load_torch_file` notices the rest when it reads the file.
    """
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            archive.namelist()
    except (zipfile.BadZipFile, EOFError, OSError) as err:
        raise _damaged(path, err, advice)


def load_torch_file(path, advice):
    """``torch.load(path, weights_only=True)``; a file that cannot be read is a UserError saying ``advice``.

    FileNotFoundError passes through (the callers say what is missing in their own words).
    """
    try:
        return torch.load(path, weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as err:  # noqa: BLE001 - truncated zip, garbage, foreign pickle: all mean "damaged"
        raise _damaged(path, err, advice)


def _write_lines(path, lines):
    _atomic_write(path, lambda f: f.writelines(lines))


# ----------------------------------------------------------------------------------------------------------
# RNG state: saved in checkpoints so that a resumed run continues the same random streams.
# ----------------------------------------------------------------------------------------------------------

def _env_list(env):
    """``env`` as a list: None gives ``[]``, a list or tuple of environments stays as it is."""
    if env is None:
        return []
    return list(env) if isinstance(env, (list, tuple)) else [env]


def _rng_state(env=None):
    """Python, numpy and torch RNG states (and the env's, if given), in a form torch.save can load safely.

    ``env`` may be a list of environments (a vectorised rollout): the first one's states are saved under
    the keys a single environment uses, the others' under ``more_envs``.
    """
    version, mt_state, gauss = random.getstate()
    name, keys, pos, has_gauss, cached = np.random.get_state()
    state = dict(python=(version, list(mt_state), gauss),
                 numpy=(name, torch.as_tensor(keys.astype(np.int64)), pos, has_gauss, cached),
                 torch=torch.get_rng_state())
    envs = _env_list(env)
    if envs:
        state["env"] = envs[0].unwrapped.np_random.bit_generator.state
        state["action_space"] = envs[0].action_space.np_random.bit_generator.state
    if len(envs) > 1:
        state["more_envs"] = [dict(env=e.unwrapped.np_random.bit_generator.state,
                                   action_space=e.action_space.np_random.bit_generator.state) for e in envs[1:]]
    return state


def _set_rng_state(state, env=None):
    version, mt_state, gauss = state["python"]
    random.setstate((version, tuple(mt_state), gauss))
    name, keys, pos, has_gauss, cached = state["numpy"]
    np.random.set_state((name, keys.numpy().astype(np.uint32), pos, has_gauss, cached))
    torch.set_rng_state(state["torch"])
    envs = _env_list(env)
    if envs and "env" in state:
        saved = [dict(env=state["env"], action_space=state["action_space"])] + list(state.get("more_envs", []))
        for one_env, one_state in zip(envs, saved):   # environments beyond the saved ones keep their seeds
            one_env.unwrapped.np_random.bit_generator.state = one_state["env"]
            one_env.action_space.np_random.bit_generator.state = one_state["action_space"]


def _to_torch(obj):
    """Numpy arrays -> tensors, recursively, so that checkpoints load with ``weights_only=True``."""
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(obj)
    if isinstance(obj, dict):
        return {k: _to_torch(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(_to_torch(v) for v in obj)
    return obj


class Logger:
    """A general-purpose logger: diagnostics, configuration, model saving and checkpoints for one run."""

    def __init__(self, output_dir=None, output_fname="progress.txt", exp_name=None, resume=False):
        """
        Args:
            output_dir (str): folder for everything this run writes. None gives
                ``/tmp/experiments/<timestamp>``.
            output_fname (str): name of the tab-separated diagnostics file in ``output_dir``.
            exp_name (str): experiment name; runs sharing it (e.g. different seeds) are grouped by the plotter.
            resume (bool): continue an earlier run in ``output_dir``: rows are appended to the existing
                diagnostics file and :meth:`load_checkpoint` returns the saved state.

        Raises:
            UserError: another process is writing into ``output_dir`` (it holds ``run.lock``, see
                :mod:`spinup_lite.utils.run_lock`), or ``resume`` is asked for without a checkpoint.
        """
        self.output_dir = output_dir or "/tmp/experiments/%i" % int(time.time())
        self.exp_name = exp_name
        self.resume = resume
        self.output_file = None
        self.first_row = True
        self.log_headers = []
        self.log_current_row = {}
        self._saver = None
        self._run_lock = None
        self._rows = 0                   # whole rows in the diagnostics file (for the message of a failed write)
        self._checkpoint_epoch = None    # the epoch of the checkpoint on disk, None before the first
        if parallel.proc_id() != 0:
            return
        with self._writing(self.output_dir):
            os.makedirs(self.output_dir, exist_ok=True)
        # Held as long as this logger lives (None when the launcher holds it for this process).
        self._run_lock = run_lock.lock_run_dir(self.output_dir)
        path = osp.join(self.output_dir, output_fname)
        with self._writing(path):
            self._open_progress(path, resume)

    def _open_progress(self, path, resume):
        if resume:
            if not osp.exists(osp.join(self.output_dir, "pyt_save", "checkpoint.pt")):
                raise UserError("cannot resume: %s has no pyt_save/checkpoint.pt; start a new run instead"
                                % self.output_dir)
            header = ""
            if osp.exists(path):
                with open(path) as f:
                    header = f.readline()
            if header.endswith("\n"):
                self.log_headers = header.rstrip("\n").split("\t")
                self.first_row = False
            elif header:
                _write_lines(path, [])  # a header cut short has no row after it: start the file again
        elif osp.exists(path) and osp.getsize(path) > 0:
            print(colorize("Warning: %s already exists; it will be overwritten. Use a new exp_name or "
                           "data_dir to keep it, or resume=True to continue it." % path, "yellow", bold=True))
        # Binary and unbuffered: each row goes to the file in the call that logs it (see _append_all).
        self.output_file = open(path, "ab" if resume else "wb", buffering=0)
        atexit.register(self.output_file.close)
        print(colorize("Logging data to %s" % self.output_file.name, "green", bold=True))

    # --- writes that fail ---------------------------------------------------------------------------------

    @contextlib.contextmanager
    def _writing(self, path):
        """Meanwhile a failed write of ``path`` (OSError) becomes the one-line UserError of :meth:`_cannot_write`.

        A run folder deleted under the run counts as a failed write too, although writing would still work
        (into the open progress file, which no longer has a name, and into a pyt_save/ made again): the run
        would carry on and lose everything.
        """
        try:
            if self._folder_deleted():
                raise OSError(errno.ENOENT, "the run folder was deleted", path)
            yield
        except OSError as err:
            raise self._cannot_write(path, err) from None

    def _folder_deleted(self):
        """True once the run folder, or the progress file this logger appends to, is gone from the disk."""
        if self.output_file is None or self.output_file.closed:
            return False
        return not osp.isdir(self.output_dir) or os.fstat(self.output_file.fileno()).st_nlink == 0

    def _cannot_write(self, path, err):
        """What the user needs after a failed write: the file, the cause, what is kept, how to continue."""
        folder = self.output_dir
        if self._folder_deleted():
            return write_errors.cannot_write(path, err, "nothing of this run is kept: its folder %s is gone" % folder,
                                             "start it again")
        checkpoint = self._checkpoint_epoch is not None
        kept = "kept in %s: %d whole row(s) of progress.txt and %s" % (
            folder, self._rows, "the checkpoint of epoch %d" % self._checkpoint_epoch if checkpoint
            else "no checkpoint yet")
        if os.environ.get(run_lock.HELD_BY_LAUNCHER_ENV) == osp.realpath(folder):
            advice = "{when}, continue it with: python -m spinup_lite.run --resume %s%s" % (
                folder, "" if checkpoint else " (it starts again from the beginning)")
        elif checkpoint:
            advice = ("{when}, continue it by calling the training function again with "
                      "logger_kwargs=dict(output_dir=%r, resume=True)" % folder)
        else:
            advice = "start it again {when}"
        return write_errors.cannot_write(path, err, kept, advice)

    # --- printing and diagnostics ------------------------------------------------------------------------

    def log(self, msg, color="green"):
        """Print a coloured message to stdout (rank 0 only)."""
        if parallel.proc_id() == 0:
            print(colorize(msg, color, bold=True), flush=True)

    def log_tabular(self, key, val):
        """Record the value of diagnostic ``key`` for this epoch; call once per key per epoch, then
        :meth:`dump_tabular`."""
        if self.first_row:
            self.log_headers.append(key)
        elif key not in self.log_headers:
            raise KeyError("new diagnostic %r after the first epoch; log the same keys every epoch" % key)
        if key in self.log_current_row:
            raise KeyError("diagnostic %r logged twice this epoch" % key)
        self.log_current_row[key] = val

    def dump_tabular(self):
        """Print this epoch's diagnostics as an aligned table and append them as one row to the file."""
        if parallel.proc_id() == 0:
            key_width = max([15] + [len(k) for k in self.log_headers])
            line = "-" * (key_width + 22)
            rows = [line]
            values = []
            for key in self.log_headers:
                val = self.log_current_row.get(key, "")
                shown = "%8.3g" % val if hasattr(val, "__float__") else val
                rows.append("| %*s | %15s |" % (key_width, key, shown))
                values.append(val)
            rows.append(line)
            print("\n".join(rows), flush=True)
            if self.output_file is not None:
                text = "\t".join(map(str, values)) + "\n"
                if self.first_row:
                    text = "\t".join(self.log_headers) + "\n" + text
                with self._writing(self.output_file.name):
                    _append_all(self.output_file, text.encode())
                self._rows += 1
        self.log_current_row.clear()
        self.first_row = False

    def save_config(self, config):
        """Write ``config.json``: every argument of the training call, as JSON as far as possible.

        Typical use, first thing in a training function: ``logger.save_config(locals())``. A logger found
        among the values (``locals()`` holds the training function's own) is left out: it is not a setting.
        """
        config = convert_json({k: v for k, v in config.items() if not isinstance(v, Logger)})
        if self.exp_name is not None:
            config["exp_name"] = self.exp_name
        if parallel.proc_id() == 0:
            path = osp.join(self.output_dir, "config.json")
            with self._writing(path):
                _atomic_json(path, config)
            print(colorize("Saving config:\n", "cyan", bold=True), json.dumps(config, indent=4, sort_keys=True))

    # --- the trained model -------------------------------------------------------------------------------

    def setup_pytorch_saver(self, module, observation_space, action_space, ac_kwargs=None):
        """Choose the network that :meth:`save_state` saves, and record how to rebuild it.

        Args:
            module (torch.nn.Module): the actor-critic; its class must be importable and take
                ``(observation_space, action_space, **ac_kwargs)``.
            observation_space, action_space: the Gymnasium spaces it was built for.
            ac_kwargs (dict): the keyword arguments it was built with (callables are stored by dotted path).
        """
        self._saver = module
        info = dict(actor_critic=dotted_path(type(module)),
                    ac_kwargs=convert_json(dict(ac_kwargs or {})),
                    observation_space=space_to_json(observation_space),
                    action_space=space_to_json(action_space))
        if parallel.proc_id() == 0:
            path = osp.join(self.output_dir, "pyt_save", "model_info.json")
            with self._writing(path):
                os.makedirs(osp.dirname(path), exist_ok=True)
                _atomic_json(path, info)

    def save_state(self, state_dict, itr=None):
        """Save the model (``pyt_save/model{itr}.pt``) and the environment description (``env.json``).

        Args:
            state_dict (dict): usually ``{'env': env}``. The env is stored as its Gymnasium id and kwargs;
                anything else must be plain data and goes to ``pyt_save/vars{itr}.pt``.
            itr (int or None): None overwrites the single latest snapshot; an int keeps one per value.
        """
        if parallel.proc_id() != 0:
            return
        suffix = "" if itr is None else str(itr)
        state_dict = dict(state_dict)
        if "env" in state_dict:
            env = state_dict.pop("env")
            desc = env_to_json(env)
            if desc is None:
                self.log("Warning: the environment has no Gymnasium spec that JSON can hold, so test_policy "
                         "cannot rebuild it; pass one to run_policy yourself.", color="yellow")
            else:
                path = osp.join(self.output_dir, "env.json")
                with self._writing(path):
                    _atomic_json(path, desc)
        save_dir = osp.join(self.output_dir, "pyt_save")
        with self._writing(save_dir):
            os.makedirs(save_dir, exist_ok=True)
        if state_dict:
            path = osp.join(save_dir, "vars%s.pt" % suffix)
            with self._writing(path):
                _atomic_torch(path, _to_torch(state_dict))
        if self._saver is not None:
            path = osp.join(save_dir, "model%s.pt" % suffix)
            with self._writing(path):
                _atomic_torch(path, self._saver.state_dict())

    # --- resume points -----------------------------------------------------------------------------------

    def save_checkpoint(self, state, env=None):
        """Write the resume point ``pyt_save/checkpoint.pt`` (atomically: a crash keeps the previous one).

        Call at the end of every epoch, *after* :meth:`dump_tabular`, so the diagnostics file never lags
        behind the checkpoint.

        Args:
            state (dict): ``epoch`` (int, the epoch just finished) plus whatever the algorithm needs to
                continue: state_dicts of networks and optimizers, buffers (numpy arrays are stored as
                tensors and come back as tensors).
            env: if given, its RNG states (``env.unwrapped.np_random`` and ``env.action_space``) are saved;
                a list of environments saves each one's.
                Python, numpy and torch RNG states of every process are always saved.
        """
        rng = _rng_state(env)
        if parallel.num_procs() > 1:
            import torch.distributed as dist
            all_rng = [None] * parallel.num_procs()
            dist.all_gather_object(all_rng, rng)
        else:
            all_rng = [rng]
        if parallel.proc_id() != 0:
            return
        path = osp.join(self.output_dir, "pyt_save", "checkpoint.pt")
        payload = dict(_to_torch(dict(state)), rng_per_process=all_rng)
        with self._writing(path):
            os.makedirs(osp.dirname(path), exist_ok=True)
            _atomic_torch(path, payload)
        self._checkpoint_epoch = int(state["epoch"])

    def load_checkpoint(self, env=None):
        """Return the state saved by :meth:`save_checkpoint` (RNG states already restored), or None.

        Returns None unless the logger was made with ``resume=True``. The diagnostics file is then cut back
        to the rows of the epochs the checkpoint covers (see :meth:`_rewind_progress`), so that the epochs
        after it are simply run again and logged once.

        Raises:
            UserError: the checkpoint is missing or damaged.
        """
        if not self.resume:
            return None
        path = osp.join(self.output_dir, "pyt_save", "checkpoint.pt")
        try:
            state = load_torch_file(path, DAMAGED_CHECKPOINT_ADVICE)
        except FileNotFoundError:
            raise UserError("cannot resume: %s does not exist (and each process needs to read it)" % path)
        all_rng = state.pop("rng_per_process")
        if len(all_rng) == parallel.num_procs():
            _set_rng_state(all_rng[parallel.proc_id()], env)
        else:
            self.log("Warning: the run was saved with %d processes and resumes with %d; random streams "
                     "restart from the saved ones of process 0." % (len(all_rng), parallel.num_procs()),
                     color="yellow")
            _set_rng_state(all_rng[0], env)
        self._checkpoint_epoch = int(state["epoch"])
        if parallel.proc_id() == 0 and self.output_file is not None:
            with self._writing(self.output_file.name):
                self._rewind_progress(int(state["epoch"]))
        self.log("Resuming from the end of epoch %d" % state["epoch"], color="cyan")
        return state

    def _rewind_progress(self, epoch):
        """Keep in the diagnostics file exactly the rows of epochs ``<= epoch`` (the checkpoint's).

        A row is kept only if it is whole: it ends with a newline and has one cell per header column. That
        drops a last row cut short by a crash while it was written (whose Epoch cell may read ``1`` for
        ``12``), and, when there is an ``Epoch`` column, every row of an epoch after the checkpoint's. The
        file is rewritten atomically (a crash now leaves the old one), then reopened for appending.
        """
        path = self.output_file.name
        self.output_file.close()
        with open(path) as f:
            lines = f.readlines()
        column = self.log_headers.index("Epoch") if "Epoch" in self.log_headers else None
        kept = lines[:1]
        for line in lines[1:]:
            cells = line.rstrip("\n").split("\t")
            if not line.endswith("\n") or len(cells) != len(self.log_headers):
                continue
            if column is not None:
                try:
                    if float(cells[column]) > epoch:
                        continue
                except ValueError:
                    continue
            kept.append(line)
        if kept != lines:
            _write_lines(path, kept)
        self._rows = len(kept) - 1
        self.output_file = open(path, "ab", buffering=0)


class EpochLogger(Logger):
    """A :class:`Logger` that also collects values during an epoch and logs their statistics at its end.

    During the epoch: ``logger.store(EpRet=ep_ret, EpLen=ep_len)``, as often as the quantity is produced.
    At its end: ``logger.log_tabular('EpRet', with_min_and_max=True)`` logs ``AverageEpRet``,
    ``StdEpRet``, ``MaxEpRet`` and ``MinEpRet`` computed over every value stored by every process.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.epoch_dict = {}

    def store(self, **kwargs):
        """Add values (numbers or arrays of numbers) to this epoch's collection for each key."""
        for key, val in kwargs.items():
            self.epoch_dict.setdefault(key, []).append(val)

    def log_tabular(self, key, val=None, with_min_and_max=False, average_only=False):
        """Log a value directly, or the statistics of the values stored under ``key`` this epoch.

        Args:
            key (str): diagnostic name; with ``val=None`` it must match a key given to :meth:`store`.
            val: a value to log as is (then nothing stored under ``key`` is used).
            with_min_and_max (bool): also log ``Max<key>`` and ``Min<key>``.
            average_only (bool): log only ``<key>`` itself, the mean (no ``Average``/``Std`` prefix columns).
        """
        if val is not None:
            super().log_tabular(key, val)
            return
        stats = self.get_stats(key, with_min_and_max)
        super().log_tabular(key if average_only else "Average" + key, stats[0])
        if not average_only:
            super().log_tabular("Std" + key, stats[1])
        if with_min_and_max:
            super().log_tabular("Max" + key, stats[3])
            super().log_tabular("Min" + key, stats[2])
        self.epoch_dict[key] = []

    def get_stats(self, key, with_min_and_max=True):
        """``(mean, std, min, max)`` over all processes of the values stored under ``key`` this epoch."""
        values = self.epoch_dict.get(key, [])
        flat = np.concatenate([np.ravel(v) for v in values]) if values else np.zeros(0)
        return parallel.statistics_scalar(flat, with_min_and_max=with_min_and_max)


# ----------------------------------------------------------------------------------------------------------
# Loading what a run saved.
# ----------------------------------------------------------------------------------------------------------

def load_actor_critic(run_dir, itr="last"):
    """Rebuild the actor-critic saved in ``run_dir/pyt_save`` and load its weights (no pickle involved).

    Args:
        run_dir (str): a run folder (the one holding ``progress.txt`` and ``pyt_save/``).
        itr ('last' or int): which snapshot: ``'last'`` is ``model.pt`` (or the highest ``model{N}.pt``
            when only numbered ones exist); an int N loads ``model{N}.pt``.

    Returns:
        torch.nn.Module in eval mode.
    """
    save_dir = osp.join(run_dir, "pyt_save")
    info_path = osp.join(save_dir, "model_info.json")
    if not osp.exists(info_path):
        raise UserError("%s has no pyt_save/model_info.json: is it the folder of a finished or running "
                        "training run (the one holding progress.txt)?" % run_dir)
    if itr == "last":
        numbered = sorted(int(f[5:-3]) for f in os.listdir(save_dir)
                          if f.startswith("model") and f.endswith(".pt") and f[5:-3].isdigit())
        name = "model.pt" if osp.exists(osp.join(save_dir, "model.pt")) or not numbered else "model%d.pt" % numbered[-1]
    else:
        name = "model%d.pt" % int(itr)
    weights = osp.join(save_dir, name)
    snapshots = sorted((f for f in os.listdir(save_dir) if f.startswith("model") and f.endswith(".pt")),
                       key=lambda f: (len(f), f))
    if not osp.exists(weights):
        raise UserError("%s does not exist; saved snapshots are: %s" % (weights, ", ".join(snapshots) or "none"))
    try:
        with open(info_path) as f:
            info = json.load(f)
        ac_kwargs = dict(info["ac_kwargs"])
        class_path, spaces_json = info["actor_critic"], (info["observation_space"], info["action_space"])
    except (ValueError, KeyError, TypeError) as err:
        raise UserError("%s is damaged (%s), so the network cannot be rebuilt; train the run again"
                        % (info_path, " ".join(str(err).split())))
    others = [f for f in snapshots if f != name]
    advice = ("load another snapshot instead (test_policy --itr N, or load_policy(..., itr=N); saved: %s), or "
              "train the run again" % ", ".join(others)) if others else "train the run again"
    state_dict = load_torch_file(weights, advice)
    if isinstance(ac_kwargs.get("activation"), str):
        ac_kwargs["activation"] = import_dotted(ac_kwargs["activation"])
    ac_class = import_dotted(class_path)
    ac = ac_class(space_from_json(spaces_json[0]), space_from_json(spaces_json[1]), **ac_kwargs)
    try:
        ac.load_state_dict(state_dict)
    except (RuntimeError, TypeError, AttributeError) as err:
        raise UserError("%s does not fit the network described in %s (%s); %s"
                        % (weights, info_path, " ".join(str(err).split())[:200], advice))
    return ac.eval()
