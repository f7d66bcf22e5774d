"""A Ctrl-C that lands in a finalizer (where Python ignores exceptions) is raised again."""

from __future__ import annotations

import gc
import os
import signal

import pytest

from recospec.train import interrupt


class _SignalsOnDeletion:
    def __del__(self):
        os.kill(os.getpid(), signal.SIGINT)  # the handler runs here, inside the finalizer


@pytest.fixture
def default_sigint():
    """Python's own SIGINT handling, as in a terminal: a test run in the background of a
    non-interactive shell (as CI may be) starts with SIGINT ignored."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the point
def test_a_ctrl_c_swallowed_by_a_finalizer_is_raised_at_the_next_check(default_sigint):
    with interrupt.latched():
        interrupt.check()  # nothing pending
        obj = _SignalsOnDeletion()
        del obj  # KeyboardInterrupt inside __del__: Python prints "Exception ignored"
        gc.collect()
        with pytest.raises(KeyboardInterrupt):
            interrupt.check()
    interrupt.check()  # outside the block nothing is pending
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_ignored_sigint_stays_ignored():
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)  # a background job of a shell
    try:
        with interrupt.latched():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            os.kill(os.getpid(), signal.SIGINT)  # nothing happens
            interrupt.check()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)
