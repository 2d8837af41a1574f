"""Budgets and Ctrl-C: the first SIGINT asks to stop, the second raises."""

import os
import signal
import time

import pytest

from earlybird.model.plan import Status
from earlybird.stopping import Budget, graceful_interrupt, interrupted


def test_a_budget_without_a_limit_never_expires():
    budget = Budget()
    assert not budget.expired() and budget.left() is None


def test_a_budget_expires_and_its_share_expires_first():
    budget = Budget(0.2)
    part = budget.share(0.25)
    assert 0 < part.left() <= 0.06
    time.sleep(0.06)
    assert part.expired() and not budget.expired()
    time.sleep(0.2)
    assert budget.expired() and budget.stop_status() is Status.TIME_LIMIT


def test_first_sigint_sets_the_flag_second_raises():
    # (the handler it found, restored on leaving: the default one, or
    # SIG_IGN when the tests run in a background job without job control)
    before = signal.getsignal(signal.SIGINT)
    with graceful_interrupt():
        assert not interrupted()
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        assert interrupted() and Budget().exhausted()
        assert Budget().stop_status() is Status.INTERRUPTED
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
    assert not interrupted()  # cleared on leaving
    assert signal.getsignal(signal.SIGINT) is before
