"""One writer per run folder: a lock file that the operating system releases when its holder dies.

Whoever writes a run folder holds ``RUN_DIR/run.lock``: the launcher (:func:`~spinup_lite.utils.experiment.
call_experiment`) for the whole life of its training subprocess, or the :class:`~spinup_lite.utils.logx.Logger`
of a training function called directly from Python. A second writer (another training, or ``--resume``) gets a
:class:`~spinup_lite.utils.errors.UserError` naming the process that holds it.

How it works: the file is locked with ``fcntl.flock``, and the kernel drops such a lock the moment its process
ends, however it ends (``kill -9`` included). The file holds the holder's pid and command line, only for the
error message. A holder that ends normally deletes the file; one that was killed leaves it behind, unlocked,
and the next writer simply takes it over. Deleting a lock file that others may be opening is safe because an
acquirer checks, once it holds the lock, that the path still names the file it locked (else it starts again).

Within one process the lock is re-entrant: a second ``Logger`` for the same folder in the same process (a run
resumed from the same notebook or test) shares the lock of the first. On systems without ``fcntl`` (Windows)
there is no lock; a note says so once.
"""
import os
import os.path as osp
import sys
import weakref

from spinup_lite.utils import write_errors
from spinup_lite.utils.errors import UserError

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None

LOCK_FILE = "run.lock"
# Set by call_experiment for its subprocess: the run folder that the launcher holds the lock of, so that the
# training inside does not try to take the lock its own parent holds.
HELD_BY_LAUNCHER_ENV = "SPINUP_LITE_LOCKED_RUN_DIR"

# realpath of a run folder -> weak reference to the RunLock this process holds on it.
_held = {}
_warned_no_fcntl = []


def _same_file(path, fd):
    """True when ``path`` still names the open file ``fd`` (it was not deleted or replaced meanwhile)."""
    try:
        by_path, by_fd = os.stat(path), os.fstat(fd)
    except OSError:
        return False
    return (by_path.st_dev, by_path.st_ino) == (by_fd.st_dev, by_fd.st_ino)


def read_holder(run_dir):
    """What the lock file of ``run_dir`` says about its holder: ``(pid or None, command line or '')``."""
    try:
        with open(osp.join(run_dir, LOCK_FILE)) as f:
            first, _, command = f.read().partition("\n")
        return int(first), command.strip()
    except (OSError, ValueError):
        return None, ""


def _command_line():
    """This process's command, as typed: ``python -m spinup_lite.run ppo ...`` or ``script.py ...``."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    program = "python -m " + spec.name if spec is not None else osp.basename(sys.argv[0] if sys.argv else "")
    return " ".join([program or "python"] + sys.argv[1:])


def _in_use_error(run_dir):
    pid, command = read_holder(run_dir)
    if pid is None:
        who = "another process"
        stop = "wait for it to finish"
    else:
        who = "process %d%s" % (pid, " (%s)" % command if command else "")
        stop = "wait for it to finish or stop it (kill %d)" % pid
    return UserError("%s is in use: %s is writing into it (it holds %s); %s, or choose another --exp_name or "
                     "--data_dir" % (run_dir, who, LOCK_FILE, stop))


class RunLock:
    """The lock of one run folder, taken when made; :meth:`release` (or the process's end) gives it back.

    Get one with :func:`lock_run_dir`, which shares the lock this process may hold already; each user then
    calls :meth:`release` once (or drops its reference), and the lock goes when the last user is done.

    Args:
        run_dir (str): the run folder; created if missing.

    Raises:
        UserError: another process holds the lock (the message names it).
    """

    def __init__(self, run_dir):
        self.run_dir = run_dir
        self.path = osp.join(run_dir, LOCK_FILE)
        self._fd = None
        self._users = 1
        if fcntl is None:
            if not _warned_no_fcntl:
                print("Note: this system has no fcntl, so run folders are not locked against a second writer",
                      file=sys.stderr)
                _warned_no_fcntl.append(True)
            return
        try:
            os.makedirs(run_dir, exist_ok=True)
        except OSError as err:
            raise UserError("cannot create the run folder %s (%s); choose another --data_dir or --exp_name"
                            % (run_dir, err.strerror or err))
        self._fd = self._acquire()
        # Released when the holder is garbage-collected or the interpreter exits, if release() was not called.
        self._finalizer = weakref.finalize(self, _release, self.path, self._fd)

    def _acquire(self):
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as err:
                raise UserError("cannot create the lock file %s (%s); choose a --data_dir you can write to"
                                % (self.path, err.strerror or err))
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                raise _in_use_error(self.run_dir)
            if _same_file(self.path, fd):
                break
            os.close(fd)  # its last holder deleted it between our open and our flock: try again
        left_by, _ = read_holder(self.run_dir)
        if left_by is not None and left_by != os.getpid():
            print("Note: %s was left by process %d, which is no longer running; taking it over"
                  % (self.path, left_by), file=sys.stderr, flush=True)
        try:
            os.ftruncate(fd, 0)
            os.write(fd, ("%d\n%s\n" % (os.getpid(), _command_line()[:200])).encode())
        except OSError as err:   # a full disk: say so in one line
            os.close(fd)
            raise write_errors.cannot_write(self.path, err, "nothing was started", "run it again {when}")
        return fd

    def holds(self):
        """True while this object holds the lock and the lock file is still the one it locked."""
        return self._fd is not None and self._finalizer.alive and _same_file(self.path, self._fd)

    def release(self):
        """One user is done; the last one deletes the lock file and gives the lock back."""
        self._users -= 1
        if self._users <= 0 and self._fd is not None:
            self._finalizer()


def _release(path, fd):
    # Delete the file only while it is still ours: after a rmtree of the folder another process may have
    # made a new lock file at the same path.
    if _same_file(path, fd):
        try:
            os.unlink(path)
        except OSError:
            pass
    os.close(fd)


def lock_run_dir(run_dir):
    """The lock of ``run_dir`` for this process: the one it already holds, or a new :class:`RunLock`.

    Returns None when the launcher that started this process holds the lock of ``run_dir`` for it.

    Raises:
        UserError: another process holds it.
    """
    key = osp.realpath(run_dir)
    if os.environ.get(HELD_BY_LAUNCHER_ENV) == key:
        return None
    existing = _held.get(key)
    lock = existing() if existing is not None else None
    if lock is not None and (lock._fd is None or lock.holds()):
        lock._users += 1
        return lock
    lock = RunLock(run_dir)
    _held[key] = weakref.ref(lock)
    return lock


def check_not_locked(run_dir):
    """Raise the "in use" UserError if another process holds the lock of ``run_dir`` (nothing is kept)."""
    if fcntl is None or not osp.isfile(osp.join(run_dir, LOCK_FILE)):
        return
    existing = _held.get(osp.realpath(run_dir))
    mine = existing() if existing is not None else None
    if mine is not None and mine.holds():
        return  # this process holds it
    try:
        fd = os.open(osp.join(run_dir, LOCK_FILE), os.O_RDONLY)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        raise _in_use_error(run_dir)
    finally:
        os.close(fd)
