"""What Ctrl-C does in each of spinup_lite's processes, so that an interrupted run always ends the same way.

Ctrl-C in a terminal sends SIGINT to every process of the foreground group at once: the launcher
(``python -m spinup_lite.run``), its training subprocess, that one's ``--cpu N`` processes, and the workers of a
local pool. Left to Python's default, each of them raises ``KeyboardInterrupt`` wherever it happens to be, and
what the user sees depends on that moment: a traceback from the training, or none; exit 130, or even 0. Here
every process has one fixed answer instead:

* a **training process** (:func:`exit_quietly_on_sigint`) ends at once with :data:`INTERRUPTED_EXIT`, printing
  nothing. That is safe at any moment because everything a run writes is written atomically (checkpoints,
  JSON files) or as whole rows (progress.txt), exactly as after ``kill -9``, which resuming already handles;
* a **pool worker** (:func:`ignore_sigint`) lets it pass: its training process stops by itself, and the
  process that made the pool decides what happens next;
* the **launcher** (:func:`raise_once_on_sigint`) gets one ``KeyboardInterrupt``, stops its training process,
  and prints one line saying how to continue (``spinup_lite.run.main``); a second Ctrl-C while it does so is
  ignored, so that it cannot cut that short with a traceback.

A process started by a launcher is started with SIGINT blocked (:func:`sigint_blocked`): a Ctrl-C during its
start-up then waits, pending, until the process has chosen its answer, instead of meeting Python's default.
"""
import atexit
import contextlib
import os
import signal
import sys

# The exit status of a process ended by Ctrl-C: 128 + SIGINT, as shells report it.
INTERRUPTED_EXIT = 128 + signal.SIGINT


@contextlib.contextmanager
def sigint_blocked():
    """Hold back SIGINT meanwhile; the processes started meanwhile inherit the block across ``exec``.

    A SIGINT that arrives meanwhile is not lost: it is delivered (in this process, as ``KeyboardInterrupt``
    or whatever the handler does) when the block ends.
    """
    if not hasattr(signal, "pthread_sigmask"):  # Windows: no signal masks, and no process groups to worry about
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _unblock_sigint():
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def release_held_sigint():
    """Stop holding SIGINT back (see :func:`sigint_blocked`); one that came meanwhile is delivered now.

    Call it where its ``KeyboardInterrupt`` is caught: ``spinup_lite.run.main`` calls it first thing inside
    its ``try``, so that a Ctrl-C during the launcher's start-up gets the same one line as any other.
    """
    _unblock_sigint()


def _exit_at_once(signum, frame):
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()   # what the epoch tables printed so far; may fail if the signal came mid-print
        except Exception:  # noqa: BLE001 - nothing here may stop the exit
            pass
    os._exit(INTERRUPTED_EXIT)


def exit_quietly_on_sigint():
    """From now on SIGINT ends this (training) process at once with :data:`INTERRUPTED_EXIT`, silently.

    Unless SIGINT was ignored when this process started (its launcher was started with ``nohup``, say): then
    it stays ignored, as the launcher's own.
    """
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, _exit_at_once)
    _unblock_sigint()


def exit_after_answer(code):
    """End a launcher that has answered a Ctrl-C with its one line: exit handlers run, streams are flushed,
    and the exit status is ``code``, whatever the interpreter noted about the interrupt.

    Why not ``sys.exit(code)``: when the ``KeyboardInterrupt`` was raised inside code that an extension ran
    through ``PyRun_String`` (it happens while torch and gymnasium are imported), CPython remembers it as
    unhandled even though the launcher caught it, and at exit kills its own process with SIGINT: status -2
    instead of 130 after the right line (seen in the start-up moment of tests/test_run_faults.py).
    """
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - nothing here may stop the exit
            pass
    os._exit(code)


def _do_nothing(signum, frame):
    pass


def ignore_sigint():
    """From now on SIGINT does nothing to this process (a pending one, held back at its start, included).

    A handler that does nothing rather than ``SIG_IGN``: an ignored signal stays ignored in the processes
    started from this one, whereas a handled one is back to its default there, so their Ctrl-C still works.
    """
    signal.signal(signal.SIGINT, _do_nothing)
    _unblock_sigint()


def _raise_once(signum, frame):
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # a second Ctrl-C while stopping changes nothing
    raise KeyboardInterrupt


@contextlib.contextmanager
def raise_once_on_sigint():
    """Meanwhile the first SIGINT raises ``KeyboardInterrupt`` and later ones are ignored; the handler that
    was there before comes back at the end. A SIGINT held back by the caller stays held until it calls
    :func:`release_held_sigint`. A launcher that ends inside the block (:func:`exit_after_answer`) keeps
    ignoring a second Ctrl-C until it has exited.

    Nothing changes where SIGINT is ignored already (a launcher started with ``nohup``, or in the background
    of a script): such a process was asked not to stop on Ctrl-C.
    """
    previous = signal.getsignal(signal.SIGINT)
    installed = False
    if previous is not signal.SIG_IGN and previous is not None:
        try:
            signal.signal(signal.SIGINT, _raise_once)
            installed = True
        except ValueError:   # not the main thread of the main interpreter: signals are not ours to handle
            pass
    # `python -m spinup_lite.run` held SIGINT back while it loaded. It is not released here: a Ctrl-C that
    # came meanwhile would raise inside this generator, before the caller's `try` (a traceback); the caller
    # releases it with release_held_sigint() inside its `try`.
    try:
        yield
    finally:
        if installed:
            signal.signal(signal.SIGINT, previous)
