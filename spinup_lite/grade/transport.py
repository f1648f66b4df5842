"""How the grader and the sandboxed submission exchange data: numpy ``.npz`` files plus JSON, never pickle.

The parent process (the grader) must not unpickle anything the submission produced, because unpickling can
run arbitrary code. So every message is a pair of files:

* ``NAME.npz``: named numpy arrays, read back with ``allow_pickle=False``;
* ``NAME.json``: plain JSON for everything else (types, shapes, error messages).

Both files are written to a temporary name first and then renamed, so the reader never sees half a file.
"""
import json
import os

import numpy as np


def _atomic_write(path, write):
    tmp_path = path + ".tmp"
    with open(tmp_path, "wb") as f:
        write(f)
    os.replace(tmp_path, path)


def write_message(folder, name, meta, arrays=None):
    """Write ``meta`` (JSON-able dict) and ``arrays`` (dict of str -> array-like) as ``folder/name.*``.

    The arrays file is written first, so once ``name.json`` exists the whole message is there.
    """
    arrays = {key: np.asarray(value) for key, value in (arrays or {}).items()}
    _atomic_write(os.path.join(folder, name + ".npz"), lambda f: np.savez(f, **arrays))
    _atomic_write(os.path.join(folder, name + ".json"), lambda f: f.write(json.dumps(meta).encode()))


def has_message(folder, name):
    """True once :func:`write_message` has finished writing ``name``."""
    return os.path.exists(os.path.join(folder, name + ".json"))


def read_message(folder, name):
    """Return ``(meta, arrays)`` written by :func:`write_message`; arrays are loaded without pickle."""
    with open(os.path.join(folder, name + ".json")) as f:
        meta = json.load(f)
    with np.load(os.path.join(folder, name + ".npz"), allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    return meta, arrays


def split_case(case):
    """Split a check's inputs into numpy arrays (for the ``.npz``) and JSON-able options.

    Args:
        case (dict): str -> numpy array or plain value (number, string, list, dict).

    Returns:
        ``(options, arrays)``
    """
    arrays = {key: value for key, value in case.items() if isinstance(value, np.ndarray)}
    options = {key: value for key, value in case.items() if key not in arrays}
    return options, arrays
