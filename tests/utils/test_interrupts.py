"""spinup_lite.utils.interrupts in this process: what the launcher's SIGINT handler leaves behind."""
import os
import signal
import threading

import pytest

from spinup_lite.utils import interrupts


@pytest.fixture
def default_sigint():
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _ctrl_c_inside(**options):
    """Send SIGINT to this thread inside raise_once_on_sigint; returns whether KeyboardInterrupt was raised."""
    raised = False
    with interrupts.raise_once_on_sigint(**options):
        try:
            signal.pthread_kill(threading.get_ident(), signal.SIGINT)
            signal.pthread_kill(threading.get_ident(), signal.SIGINT)   # the second one: ignored
            for _ in range(1000):    # the Python-level handler runs between bytecodes
                os.getpid()
        except KeyboardInterrupt:
            raised = True
    return raised


def test_the_handler_before_comes_back_after_the_block(default_sigint):
    assert _ctrl_c_inside() is True
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_the_launcher_keeps_ignoring_sigint_once_it_has_answered_one(default_sigint):
    # A second Ctrl-C between the block's end and the exit must not kill the launcher that printed its line.
    assert _ctrl_c_inside(ignore_after_answer=True) is True
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def test_without_a_ctrl_c_the_launcher_gets_its_handler_back(default_sigint):
    with interrupts.raise_once_on_sigint(ignore_after_answer=True):
        pass
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
