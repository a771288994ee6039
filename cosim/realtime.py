"""Real-time pacing of a fixed-step co-simulation: step k starts no earlier than ``anchor + k * h / factor`` on the
monotonic clock (the master's real-time mode: :class:`RealTimeObserver` on :class:`cosim.master.Master`).

The schedule is absolute: each deadline is computed from the anchor and the step index, never from the previous
step's end, so sleep overshoot and slow steps do not accumulate into drift. A step that ends after the next
step's start time is an **overrun**. The pacer does not sleep then, and the following steps run at once until
the loop is back on schedule.

A wait is sliced (:data:`SLICE`) and ends early when a stop is requested (``stopped``, e.g. a
:class:`StopOnSignal`): a signal handler runs between slices, and Python resumes an interrupted ``time.sleep``
for its whole remainder, so one long sleep would hold a Ctrl-C for as long as the step lasts.

:class:`RealTimePacer` paces, measures and counts; :class:`RealTimeObserver` is a pacer as an observer of the
master's step API; :class:`StopOnSignal` turns SIGINT / SIGTERM into a request that the loop checks between steps,
so a run stopped by Ctrl-C ends its step, terminates its blocks (the rig adapter leaves the rig in its safe state)
and writes its trace.
"""
from __future__ import annotations

import ctypes
import math
import signal
import sys
import time
from typing import Any, Callable, Mapping

import numpy as np

from .checking import Checker, describe
from .observers import Observer, Plan

__all__ = ["RealTimePacer", "RealTimeObserver", "StopOnSignal", "reduce_timer_slack", "realtime_setting",
           "REALTIME_RANGE", "SLICE"]

SLICE = 0.05
"""s: the longest single sleep of a wait; a stop request is seen within it (Ctrl-C answered in < 0.1 s)."""

REALTIME_RANGE = (1e-3, 1e3)
"""The real-time factors a scenario may ask for (simulated s per wall-clock s). Above 1e3 the scenarios' 1 ms step
is paced to under 1 us, and the controllers' largest, 10 ms, to under 10 us: below the 10-100 us a sleep wakes late
on Linux (``make bench``: wake-up lateness p50 31 us here), so the pacer would only count overruns, and
``realtime = false`` says that honestly. Below 1e-3 a 1 ms step lasts over 1 s of wall time and a 1 s scenario over
17 min, slower than watching a run needs (on a rig the server's watchdog, 10 periods of the step by default, trips
between two commands at any factor below 0.1 anyway)."""


def reduce_timer_slack() -> bool:
    """Ask Linux to wake this thread's sleeps on time (1 ns timer slack instead of the default 50 µs, a twentieth
    of a 1 ms step). Returns False where that is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(29, 1, 0, 0, 0) == 0  # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        return False


class RealTimePacer:
    """Paces steps of ``step_size`` s at ``real_time_factor`` (1: real time; 0.5: half speed).

    Call :meth:`start` when step 0 begins and :meth:`end_step` when step k has ended; ``end_step`` sleeps until
    step k + 1 may begin.

    Args:
        step_size: the communication step h, s of simulation time.
        real_time_factor: simulated seconds per wall-clock second, > 0.
        clock: monotonic clock in ns (default ``time.monotonic_ns``).
        sleep: sleeps for a number of s (default ``time.sleep``); called with at most :data:`SLICE` s.
        stopped: returns True when a stop was requested (:class:`StopOnSignal`); a wait ends then.

    Attributes after a run: ``slack`` (s per step: the next step's start time minus this step's end; < 0 is an
    overrun), ``wake_late`` (s per sleep: how late it woke), ``overruns``, ``max_lag`` (s: the most the loop was
    behind its schedule).
    """

    def __init__(self, step_size: float, real_time_factor: float = 1.0,
                 clock: Callable[[], int] = time.monotonic_ns, sleep: Callable[[float], None] = time.sleep,
                 stopped: Callable[[], bool] = lambda: False):
        if not (math.isfinite(step_size) and step_size > 0):
            raise ValueError(f"real time: step_size must be > 0 s, got {step_size!r}")
        if not (math.isfinite(real_time_factor) and real_time_factor > 0):
            raise ValueError(f"real time: real_time_factor must be > 0, got {real_time_factor!r}")
        self.step_size, self.real_time_factor = float(step_size), float(real_time_factor)
        self.period_ns = step_size / real_time_factor * 1e9
        self._clock, self._sleep, self._stopped = clock, sleep, stopped
        self.anchor_ns: int | None = None
        self._slack: list[float] = []
        self._wake_late: list[float] = []
        self.overruns = 0
        self.max_lag = 0.0

    def deadline_ns(self, k: int) -> int:
        """Wall-clock time (ns) at which step k may begin."""
        return self.anchor_ns + round(k * self.period_ns)

    def start(self) -> None:
        """Step 0 begins now."""
        reduce_timer_slack()
        self.anchor_ns = self._clock()
        self._slack.clear()
        self._wake_late.clear()
        self.overruns, self.max_lag = 0, 0.0

    def end_step(self, k: int) -> float:
        """Step k has ended: count an overrun or sleep until step k + 1 may begin. Returns the slack (s)."""
        if self.anchor_ns is None:
            raise RuntimeError("real time: end_step() before start()")
        due = self.deadline_ns(k + 1)
        now = self._clock()
        slack = (due - now) * 1e-9
        self._slack.append(slack)
        if slack < 0:
            self.overruns += 1
            self.max_lag = max(self.max_lag, -slack)
            return slack
        while not self._stopped():
            left = (due - self._clock()) * 1e-9
            if left <= 0:
                self._wake_late.append(-left)
                break
            self._sleep(min(left, SLICE))
        return slack

    @property
    def slack(self) -> np.ndarray:
        return np.asarray(self._slack)

    @property
    def wake_late(self) -> np.ndarray:
        return np.asarray(self._wake_late)

    def report(self) -> dict[str, float | int]:
        """Steps, overruns, slack percentiles (p50, p01: 99 % of the steps had at least this), wake-up
        lateness (p50, p99, max), the largest lag, all in s."""
        s, w = self.slack, self.wake_late
        out: dict[str, float | int] = {"steps": len(s), "overruns": self.overruns, "max_lag": self.max_lag,
                                       "real_time_factor": self.real_time_factor}
        if len(s):
            out.update(slack_p50=float(np.percentile(s, 50)), slack_p01=float(np.percentile(s, 1)),
                       slack_min=float(s.min()))
        if len(w):
            out.update(wake_late_p50=float(np.percentile(w, 50)), wake_late_p99=float(np.percentile(w, 99)),
                       wake_late_max=float(w.max()))
        return out


class RealTimeObserver(Observer):
    """The master's real-time mode: after communication point k, sleep until point k + 1 is due.

    Step 0 runs as soon as the master is initialized and sets the anchor when it completes; point k + 1 is due
    ``(k + 1) h / real_time_factor`` after that. :meth:`report` gives the pacer's statistics
    (:meth:`RealTimePacer.report`) once the run has started.
    """

    def __init__(self, real_time_factor: float = 1.0, clock: Callable[[], int] = time.monotonic_ns,
                 sleep: Callable[[float], None] = time.sleep, stopped: Callable[[], bool] = lambda: False):
        if not (math.isfinite(real_time_factor) and real_time_factor > 0):
            raise ValueError(f"real time: real_time_factor must be > 0, got {real_time_factor!r}")
        self.real_time_factor = float(real_time_factor)
        self._clock, self._sleep, self._stopped = clock, sleep, stopped
        self.pacer: RealTimePacer | None = None

    def started(self, plan: Plan) -> None:
        self.pacer = RealTimePacer(plan.step_size, self.real_time_factor, self._clock, self._sleep, self._stopped)

    def step_complete(self, k, t, outputs, variables) -> None:
        if k == 0:
            self.pacer.start()
        self.pacer.end_step(k)

    def report(self) -> dict[str, float | int]:
        return self.pacer.report() if self.pacer is not None else {}


def realtime_setting(c: Checker, data: Mapping[str, Any], default: bool) -> float | None:
    """A scenario's top-level ``realtime`` key: ``true`` (real time), ``false``, or a real-time factor in
    :data:`REALTIME_RANGE` (simulated s per wall-clock s). Returns the factor, or None for no pacing; absent:
    ``default``."""
    value = data.get("realtime", default)
    if isinstance(value, bool):
        return 1.0 if value else None
    lo, hi = REALTIME_RANGE
    if isinstance(value, (int, float)) and lo <= value <= hi:
        return float(value)
    raise c.error("realtime", f"expected true, false or a real-time factor in [{lo:g}, {hi:g}], got {describe(value)}")


class StopOnSignal:
    """Within the ``with`` block, SIGINT and SIGTERM set :attr:`requested` instead of interrupting; a second
    SIGINT interrupts (KeyboardInterrupt), for a loop that does not stop. The previous handlers come back after."""

    def __init__(self, signals: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)):
        self.signals = signals
        self.requested: int | None = None
        self._previous: dict[int, object] = {}

    def __call__(self) -> bool:
        """True once a stop was requested (a pacer's ``stopped``)."""
        return self.requested is not None

    def _handle(self, signum, frame) -> None:
        if self.requested is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.requested = signum

    def __enter__(self) -> "StopOnSignal":
        for s in self.signals:
            self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)
