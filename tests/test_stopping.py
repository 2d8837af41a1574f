"""Budgets and Ctrl-C: the first SIGINT asks to stop, the second raises."""

import signal

import pytest

from earlybird.model.plan import Status
from earlybird.stopping import Budget, graceful_interrupt, interrupted


def test_a_budget_without_a_limit_never_expires():
    budget = Budget()
    assert not budget.expired() and budget.left() is None


def test_a_budget_expires_and_its_share_expires_first(monkeypatch):
    from earlybird import stopping

    now = [100.0]  # a clock the test moves: no sleeping, no machine speed
    monkeypatch.setattr(stopping.time, "perf_counter", lambda: now[0])
    budget = Budget(0.2)
    part = budget.share(0.25)
    assert part.left() == pytest.approx(0.05) and budget.left() == pytest.approx(0.2)
    now[0] += 0.06
    assert part.expired() and not budget.expired()
    assert budget.left() == pytest.approx(0.14) and budget.elapsed() == pytest.approx(0.06)
    now[0] += 0.2
    assert budget.expired() and budget.left() == 0.0
    assert budget.stop_status() is Status.TIME_LIMIT


def test_first_sigint_sets_the_flag_second_raises():
    # (the handler it found, restored on leaving: the default one, or
    # SIG_IGN when the tests run in a background job without job control)
    before = signal.getsignal(signal.SIGINT)
    with graceful_interrupt():
        assert not interrupted()
        signal.raise_signal(signal.SIGINT)  # its handler runs before this returns
        assert interrupted() and Budget().exhausted()
        assert Budget().stop_status() is Status.INTERRUPTED
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
    assert not interrupted()  # cleared on leaving
    assert signal.getsignal(signal.SIGINT) is before


def test_a_preparation_stops_on_its_time_limit_and_on_ctrl_c_saying_how_far():
    from earlybird import stopping
    from earlybird.operations.planning import prepare
    from tests.conftest import zoned_scenario

    with pytest.raises(stopping.Stopped) as info:
        prepare(zoned_scenario(0), time_limit=0.0)
    assert "no-fly zones" in info.value.what and not info.value.by_user
    stopping._INTERRUPTED.set()
    try:
        with pytest.raises(stopping.Stopped) as info:
            prepare(zoned_scenario(0), time_limit=None)
        assert info.value.by_user
        stopping.check_stop("outside a preparation")  # never stops a solver with a plan
    finally:
        stopping._INTERRUPTED.clear()


def test_a_plan_whose_preparation_runs_out_of_time_writes_nothing(tmp_path, capsys):
    from earlybird.cli import main
    from earlybird.io.formats import write_scenario
    from earlybird.model.generate import generate_scenario

    # (40 zones around 600 targets: their legs take far more than the 0.01 s left)
    write_scenario(generate_scenario("paper", seed=1, targets=600, no_fly=40),
                   tmp_path / "s.json")
    code = main(["plan", str(tmp_path / "s.json"), "--time-limit", "1e-6", "-o",
                 str(tmp_path / "p.json")])
    err = capsys.readouterr().err
    assert code == 2 and "the time ran out while building the leg lengths" in err
    assert "nothing written" in err and not (tmp_path / "p.json").exists()
