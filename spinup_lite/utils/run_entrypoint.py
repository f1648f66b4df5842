"""What :func:`spinup_lite.utils.experiment.call_experiment` runs in a fresh Python process.

    python -m spinup_lite.utils.run_entrypoint [--num_cpu N] ENCODED_THUNK

``ENCODED_THUNK`` is a function without arguments, serialized with cloudpickle, compressed with zlib and
written in URL-safe base64. With ``--num_cpu N > 1`` this command first re-launches itself as N processes
linked by torch.distributed (:func:`spinup_lite.utils.parallel.fork`); every one of them then runs the thunk.

Exit codes: 0 when the thunk returns, 2 after a :class:`~spinup_lite.utils.errors.UserError` (printed as one
line), 130 at once and silently on Ctrl-C (:mod:`spinup_lite.utils.interrupts`), 1 with the full traceback for
any other exception - that is a bug worth seeing in full.

This process never outlives the one that started it (:func:`die_with_parent`): when the launcher is killed,
even with ``kill -9``, the training stops too, instead of running on unseen and holding the CPUs. The
processes of ``--num_cpu N`` are started by this one, run this file too, and so die with it in turn.
"""
import argparse
import base64
import os
import os.path as osp
import signal
import sys
import threading
import time
import zlib

# `parallel.fork` re-launches this file as a script, which would put spinup_lite/utils/ first on sys.path,
# where its modules (plot.py, errors.py, ...) could hide top-level modules of the same name.
if sys.path and osp.abspath(sys.path[0] or ".") == osp.dirname(osp.abspath(__file__)):
    sys.path.pop(0)


# The pid of the process that this one must not outlive. call_experiment sets it to its own pid; this process
# sets it to its own before it starts its --num_cpu copies.
PARENT_PID_ENV = "SPINUP_LITE_PARENT_PID"
PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def _watch_parent(parent_pid, interval=0.5):
    """Poll until the parent is gone, then end this process (the fallback where prctl does not exist).

    On POSIX systems a process whose parent dies is adopted by another one, so ``os.getppid()`` changes.
    (Windows keeps reporting the dead parent's pid, so there this watch never fires.)
    """
    while os.getppid() == parent_pid:
        time.sleep(interval)
    os._exit(1)  # at once, like the SIGKILL of the Linux path: no clean-up that could hang


def die_with_parent():
    """Make sure this process ends when its parent does, however the parent ends.

    On Linux the kernel does it: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` asks for SIGKILL the moment the parent
    exits. Elsewhere (macOS, the BSDs) a daemon thread watches the parent's pid twice a second. Either way, a
    parent that died before this was set up is caught by comparing ``os.getppid()`` with the expected pid.
    """
    expected = int(os.environ.get(PARENT_PID_ENV) or os.getppid())
    armed = False
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != expected:
        print("spinup_lite: error: the launcher of this run (process %d) has already exited; not starting"
              % expected, file=sys.stderr)
        sys.exit(1)
    if not armed:
        threading.Thread(target=_watch_parent, args=(expected,), name="spinup_lite-parent-watch",
                         daemon=True).start()
    # The --num_cpu copies started below must not outlive *this* process.
    os.environ[PARENT_PID_ENV] = str(os.getpid())


def decode_thunk(encoded):
    """Inverse of ``experiment._encode_thunk``: the function that was serialized."""
    import cloudpickle

    return cloudpickle.loads(zlib.decompress(base64.urlsafe_b64decode(encoded.encode("ascii"))))


def main(argv=None):
    """Run the encoded thunk; returns the exit code (see the module docstring)."""
    from spinup_lite.utils import interrupts

    interrupts.exit_quietly_on_sigint()   # first of all: Ctrl-C at any moment from here on ends this quietly
    parser = argparse.ArgumentParser(prog="python -m spinup_lite.utils.run_entrypoint",
                                     description="Run one experiment serialized by call_experiment.")
    parser.add_argument("--num_cpu", type=int, default=1, help="number of processes (torch.distributed)")
    parser.add_argument("encoded_thunk", help="cloudpickled, zlib-compressed, base64-encoded function")
    args = parser.parse_args(argv)
    die_with_parent()  # before the slow imports below: a launcher killed during them takes this along

    from spinup_lite.utils.errors import UserError

    if args.num_cpu > 1:
        # parallel.fork, from the module that imports no torch: this process only waits for its copies.
        from spinup_lite.utils.relaunch import fork

        fork(args.num_cpu, hold_sigint=True)  # the launching process waits here for its copies, then exits

    try:
        thunk = decode_thunk(args.encoded_thunk)
    except ModuleNotFoundError as err:
        print("spinup_lite: error: the experiment needs the module %r, which this subprocess cannot import; "
              "define the function in an installed package or in a file next to your script" % err.name,
              file=sys.stderr)
        return 1
    try:
        thunk()
    except UserError as err:
        print("spinup_lite: error: %s" % " ".join(str(err).split()), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
