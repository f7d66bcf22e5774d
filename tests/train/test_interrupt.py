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


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the point
def test_a_ctrl_c_swallowed_by_a_finalizer_is_raised_at_the_next_check():
    with interrupt.latched():
        interrupt.check()  # nothing pending
        obj = _SignalsOnDeletion()
        del obj  # KeyboardInterrupt inside __del__: Python prints "Exception ignored"
        gc.collect()
        with pytest.raises(KeyboardInterrupt):
            interrupt.check()
    interrupt.check()  # outside the block nothing is pending
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
