"""Where a run saves its results, and ``launch.json``: enough about a launch to start it again with --resume.

* :func:`setup_logger_kwargs` decides the output folder of a run; :func:`check_output_dir` checks, creating
  nothing, that it can be written.
* :func:`write_launch_file` / :func:`read_launch_file` write and read ``RUN_DIR/launch.json``, the call that
  started a run as plain JSON (:func:`launch_record`).

Part of :mod:`spinup_lite.utils.run_utils`, which gathers the launcher's public names.
"""
import json
import os
import os.path as osp
import time

from spinup_lite import user_config
from spinup_lite.utils.errors import UserError

LAUNCH_FILE = "launch.json"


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
    path = osp.join(output_dir, LAUNCH_FILE)
    # Written whole or not at all (tmp file + rename): an incremental grid in another process may read it now.
    with open(path + ".tmp", "w") as f:
        json.dump(launch, f, indent=2, sort_keys=False)
    os.replace(path + ".tmp", path)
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
