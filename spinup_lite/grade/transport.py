"""How the grader and the sandboxed submission exchange data: numpy ``.npz`` files plus JSON, never pickle.

The parent process (the grader) must not unpickle anything the submission produced, because unpickling can
run arbitrary code. So every message is a pair of files:

* ``NAME.npz``: named numpy arrays, read back with ``allow_pickle=False``;
* ``NAME.json``: plain JSON for everything else (types, shapes, error messages).

Both files are written to a temporary name first and then renamed, so the reader never sees half a file.
The job folder is writable by the submission, which could plant a link there (to ``/dev/zero``, or to one of
the user's files), so neither side ever follows one: the reader opens only plain files of reasonable size,
and the writer creates its temporary file under a fresh random name that must not exist yet (``O_EXCL``,
``O_NOFOLLOW``) and renames it over the final name (a rename replaces a planted link, it never writes through
it). The grader writes into a folder through a descriptor it opened before the submission started
(``dir_fd``), so that replacing the folder itself by a link leads nowhere either.
"""
import io
import json
import os
import secrets
import stat

import numpy as np

MAX_MESSAGE_BYTES = 512 * 2 ** 20     # far above any check's data (the largest are a few MB of weights)


class BadMessage(Exception):
    """A message file that is not a plain file, is too large, or does not parse."""


def atomic_write(folder, filename, data, dir_fd=None):
    """Write the bytes ``data`` as ``folder/filename`` without ever following a link; readers see all or nothing.

    Args:
        dir_fd (int or None): a descriptor of the folder; when given, ``folder`` is only used in messages and
            every path is resolved from the descriptor.
    """
    def where(name):
        return name if dir_fd is not None else os.path.join(folder, name)

    tmp_name = "%s.%s.tmp" % (filename, secrets.token_hex(8))
    fd = os.open(where(tmp_name), os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644, dir_fd=dir_fd)
    with os.fdopen(fd, "wb") as f:
        os.fchmod(f.fileno(), 0o644)      # whatever the umask: the sandbox may read as another user (nobody)
        f.write(data)
    os.replace(where(tmp_name), where(filename), src_dir_fd=dir_fd, dst_dir_fd=dir_fd)


def write_message(folder, name, meta, arrays=None, dir_fd=None):
    """Write ``meta`` (JSON-able dict) and ``arrays`` (dict of str -> array-like) as ``folder/name.*``.

    The arrays file is written first, so once ``name.json`` exists the whole message is there. ``dir_fd``: see
    :func:`atomic_write`.
    """
    arrays = {key: np.asarray(value) for key, value in (arrays or {}).items()}
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    atomic_write(folder, name + ".npz", buffer.getvalue(), dir_fd)
    atomic_write(folder, name + ".json", json.dumps(meta).encode(), dir_fd)


def has_message(folder, name):
    """True once :func:`write_message` has finished writing ``name``."""
    return os.path.exists(os.path.join(folder, name + ".json"))


def _read_plain_file(path):
    """The bytes of ``path`` if it is a regular file (not a link, fifo or device) of at most MAX_MESSAGE_BYTES."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError as exc:
        raise BadMessage("cannot open %s: %s" % (os.path.basename(path), exc.strerror)) from None
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise BadMessage("%s is not a plain file" % os.path.basename(path))
        if info.st_size > MAX_MESSAGE_BYTES:
            raise BadMessage("%s is larger than %d MB" % (os.path.basename(path), MAX_MESSAGE_BYTES >> 20))
        return f.read(MAX_MESSAGE_BYTES + 1)


def read_message(folder, name):
    """Return ``(meta, arrays)`` written by :func:`write_message`; arrays are loaded without pickle.

    Raises:
        BadMessage: the files are not plain files, are too large, or are not what :func:`write_message` writes.
    """
    try:
        meta = json.loads(_read_plain_file(os.path.join(folder, name + ".json")))
        with np.load(io.BytesIO(_read_plain_file(os.path.join(folder, name + ".npz"))), allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except BadMessage:
        raise
    except Exception as exc:  # noqa: BLE001 -- whatever the content, it is the sender's fault
        raise BadMessage("%s could not be read (%s: %s)" % (name, type(exc).__name__, exc)) from None
    if not isinstance(meta, dict):
        raise BadMessage("%s.json does not hold a JSON object" % name)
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
