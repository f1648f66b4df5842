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


def _ctrl_c_inside():
    """Send SIGINT twice to this thread inside raise_once_on_sigint; returns whether KeyboardInterrupt was
    raised and the SIGINT handler in force right after it, inside the block."""
    raised, handler_after = False, None
    with interrupts.raise_once_on_sigint():
        try:
            signal.pthread_kill(threading.get_ident(), signal.SIGINT)
            signal.pthread_kill(threading.get_ident(), signal.SIGINT)   # the second one: ignored
            for _ in range(1000):    # the Python-level handler runs between bytecodes
                os.getpid()
        except KeyboardInterrupt:
            raised = True
        handler_after = signal.getsignal(signal.SIGINT)
    return raised, handler_after


def test_the_handler_before_comes_back_after_the_block(default_sigint):
    assert _ctrl_c_inside()[0] is True
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_once_a_ctrl_c_is_answered_the_next_ones_are_ignored_until_the_block_ends(default_sigint):
    # The launcher prints its line and exits inside the block (exit_after_answer): a second Ctrl-C meanwhile
    # must not kill it.
    raised, handler_after = _ctrl_c_inside()
    assert raised is True and handler_after is signal.SIG_IGN


def test_without_a_ctrl_c_the_handler_is_kept(default_sigint):
    with interrupts.raise_once_on_sigint():
        assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
