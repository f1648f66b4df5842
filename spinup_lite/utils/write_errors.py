"""One line for a file that could not be written: which file, why in plain words (the disk is full, the file
system is read-only, the folder has vanished), what was kept, and what to do.

Every writer of spinup_lite turns the ``OSError`` of a failed write into :func:`cannot_write`'s
:class:`~spinup_lite.utils.errors.UserError`, which the command line prints as one line: a full disk is not a
bug, and a traceback of 35 lines hides the one thing the user needs to know.
"""
import contextlib
import errno
import os

from spinup_lite.utils.errors import UserError

# errno -> (what happened, what makes it work again)
_CAUSES = {
    errno.ENOSPC: ("the disk is full", "once there is space again"),
    errno.EDQUOT: ("the disk quota is used up", "once there is space again"),
    errno.EROFS: ("the file system is read-only", "once it is writable again"),
    errno.EACCES: ("permission denied", "once the folder is writable again"),
    errno.EPERM: ("permission denied", "once the folder is writable again"),
    errno.ENOENT: ("its folder no longer exists (deleted, or unmounted?)", "once the folder is back"),
}


def cause_of(err):
    """``(what happened, when it works again)`` in plain words for the OSError ``err``."""
    if err.errno in _CAUSES:
        return _CAUSES[err.errno]
    return (err.strerror or str(err) or type(err).__name__).lower(), "once that is fixed"


def cannot_write(path, err, kept, advice):
    """The UserError for a write of ``path`` that failed with ``err``.

    Args:
        path (str): the file that could not be written.
        err (OSError): why.
        kept (str): what was kept, e.g. ``"nothing was changed"``.
        advice (str): what to do; ``{when}`` in it becomes "once there is space again" or its like.
    """
    what, when = cause_of(err)
    return UserError("cannot write %s: %s; %s; %s" % (path, what, kept, advice.format(when=when)))


@contextlib.contextmanager
def writing(path, kept, advice):
    """Meanwhile an OSError becomes the UserError of :func:`cannot_write` for ``path``."""
    try:
        yield
    except OSError as err:
        raise cannot_write(path, err, kept, advice) from None


@contextlib.contextmanager
def writing_in_place(path, kept, advice):
    """As :func:`writing`, for a file written in place (a figure, a video): if writing it fails, what of it
    was written is removed too, so that no half-written file passes for a whole one."""
    try:
        yield
    except OSError as err:
        with contextlib.suppress(OSError):
            os.remove(path)
        raise cannot_write(path, err, kept, advice) from None


class _RecordingFile:
    """A binary file whose failed writes are remembered: torch.save turns them into a RuntimeError without
    the errno, so the original OSError is raised again from :func:`torch_save`."""

    def __init__(self, file):
        self.file, self.error = file, None

    def write(self, data):
        try:
            return self.file.write(data)
        except OSError as err:
            self.error = err
            raise

    def flush(self):
        self.file.flush()


def torch_save(obj, file):
    """``torch.save(obj, file)`` for an open binary file; a write that fails raises its own OSError."""
    import torch

    recording = _RecordingFile(file)
    try:
        torch.save(obj, recording)
    except RuntimeError:
        if recording.error is not None:
            raise recording.error from None
        raise
