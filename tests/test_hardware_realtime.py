"""The real-time pacer (cosim/realtime.py) on a simulated clock: deadlines from the anchor (no drift whatever
the sleeps overshoot), overruns counted and caught up, and the signal-to-request conversion. No wall-clock
timing is asserted here; the bench measures that."""
from __future__ import annotations

import os
import signal

import pytest

from cosim.blocks import Block, Constant, Port
from cosim.master import Master
from cosim.checking import Checker, ScenarioError
from cosim.realtime import SLICE, RealTimeObserver, RealTimePacer, StopOnSignal, realtime_setting


class FakeClock:
    """A monotonic clock (ns) that advances only by work() and by sleeps, which overshoot by ``overshoot`` ns."""

    def __init__(self, overshoot: int = 0):
        self.now, self.overshoot, self.sleeps = 1_000_000_000, overshoot, []

    def __call__(self) -> int:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += round(seconds * 1e9) + self.overshoot

    def work(self, seconds: float) -> None:
        self.now += round(seconds * 1e9)


def test_deadlines_do_not_drift_when_sleeps_overshoot():
    clock = FakeClock(overshoot=70_000)  # every sleep wakes 70 us late
    p = RealTimePacer(1e-3, clock=clock, sleep=clock.sleep)
    p.start()
    start = clock.now
    for k in range(1000):
        clock.work(200e-6)
        p.end_step(k)
    # step 1000 begins 1000 periods after the anchor plus one overshoot, not plus 1000 of them
    assert clock.now - start == 1000 * 1_000_000 + 70_000
    assert p.overruns == 0
    # step 0 starts on the anchor; every later one 70 us late, which its slack absorbs
    assert list(p.slack) == pytest.approx([0.8e-3] + [0.73e-3] * 999, abs=1e-12)
    assert p.report()["wake_late_max"] == pytest.approx(70e-6)


def test_an_overrun_is_counted_and_the_following_steps_catch_up():
    clock = FakeClock()
    p = RealTimePacer(1e-3, clock=clock, sleep=clock.sleep)
    p.start()
    work = [0.2e-3] * 5 + [3.5e-3] + [0.2e-3] * 10  # step 5 takes 3.5 periods
    for k, w in enumerate(work):
        clock.work(w)
        p.end_step(k)
    # step 5 ends at 8.5 ms, 2.5 ms after step 6 was due; steps 6, 7, 8 run at once and gain 0.8 ms each
    assert list(p.slack[4:10]) == pytest.approx([0.8e-3, -2.5e-3, -1.7e-3, -0.9e-3, -0.1e-3, 0.7e-3], abs=1e-12)
    assert p.overruns == 4
    assert p.max_lag == pytest.approx(2.5e-3)
    assert clock.now == p.deadline_ns(len(work))  # back on the schedule, exactly


def test_the_real_time_factor_stretches_the_period():
    clock = FakeClock()
    p = RealTimePacer(1e-3, real_time_factor=0.25, clock=clock, sleep=clock.sleep)
    p.start()
    for k in range(10):
        p.end_step(k)
    assert clock.now - p.anchor_ns == 10 * 4_000_000


@pytest.mark.parametrize("step, factor", [(0.0, 1.0), (-1e-3, 1.0), (1e-3, 0.0), (float("nan"), 1.0)])
def test_bad_settings_are_refused_with_the_name(step, factor):
    with pytest.raises(ValueError, match="step_size|real_time_factor"):
        RealTimePacer(step, factor)


def test_sigint_becomes_a_stop_request_and_the_handler_is_restored():
    before = signal.getsignal(signal.SIGINT)
    with StopOnSignal() as stop:
        assert stop.requested is None
        os.kill(os.getpid(), signal.SIGINT)
        assert stop.requested == signal.SIGINT  # no KeyboardInterrupt: the loop decides when to stop
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)  # the second one interrupts
    assert signal.getsignal(signal.SIGINT) is before


class Busy(Block):
    """Takes work(k) s of the fake clock at point k."""

    def __init__(self, clock: FakeClock, work):
        self.clock, self.work = clock, work
        self.inputs = (Port("u"),)
        self.outputs = (Port("y"),)

    def step(self, t, inputs):
        self.clock.work(self.work(round(t / 1e-3)))
        return {"y": inputs["u"]}


def test_the_observer_paces_a_master_run_point_by_point():
    clock = FakeClock()
    m = Master()
    m.add(Constant(1.0), "c")
    m.add(Busy(clock, lambda k: 1.5e-3 if k == 3 else 0.1e-3), "b")
    m.connect("c.y", "b.u")
    pacer = m.observe(RealTimeObserver(clock=clock, sleep=clock.sleep))
    m.setup(1e-3, 10e-3)
    m.initialize()
    while not m.done:
        m.step()
    m.finish()
    report = pacer.report()
    assert report["steps"] == 11 and report["overruns"] == 1  # point 3 ends 0.5 ms after point 4 was due
    assert clock.now == pacer.pacer.deadline_ns(11)  # and the run ends on the schedule, without drift
    assert report["max_lag"] == pytest.approx(0.5e-3)


def test_a_long_wait_ends_within_one_slice_of_a_stop_request():
    """A step of 1000 s of wall time (factor 1e-3): the pacer sleeps in slices of at most SLICE and returns at
    the first slice after the stop request, instead of sleeping the whole 1000 s (a signal handler cannot cut a
    time.sleep short: Python resumes it for its remainder)."""
    clock = FakeClock()
    requested = []
    p = RealTimePacer(1.0, real_time_factor=1e-3, clock=clock, sleep=clock.sleep, stopped=lambda: bool(requested))

    def sleep(seconds):
        clock.sleep(seconds)
        if len(clock.sleeps) == 3:
            requested.append(signal.SIGINT)  # the handler ran during the third slice

    p._sleep = sleep
    p.start()
    start = clock.now
    p.end_step(0)
    assert len(clock.sleeps) == 3 and max(clock.sleeps) <= SLICE
    assert clock.now - start <= 3 * SLICE * 1e9


def test_the_slices_add_up_to_the_deadline_exactly():
    clock = FakeClock()
    p = RealTimePacer(1e-3, real_time_factor=1e-2, clock=clock, sleep=clock.sleep)  # 0.1 s periods: 2 slices each
    p.start()
    for k in range(5):
        p.end_step(k)
        assert clock.now == p.deadline_ns(k + 1)
    assert all(s <= SLICE for s in clock.sleeps) and len(clock.sleeps) == 10


def test_the_stop_signal_object_is_the_pacers_stop_request():
    with StopOnSignal() as stop:
        assert not stop()
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop()


@pytest.mark.parametrize("value", [1e-9, 0.0, -1, 1e4, float("inf"), float("nan"), "fast"])
def test_a_real_time_factor_outside_its_range_is_refused_with_key_value_and_range(value):
    with pytest.raises(ScenarioError, match=r"realtime.*real-time factor in \[0.001, 1000\], got"):
        realtime_setting(Checker(None, set()), {"realtime": value}, default=False)


@pytest.mark.parametrize("value, factor", [(True, 1.0), (False, None), (1e-3, 1e-3), (1000, 1000.0), (0.5, 0.5)])
def test_a_real_time_factor_in_its_range_is_taken(value, factor):
    assert realtime_setting(Checker(None, set()), {"realtime": value}, default=False) == factor
