"""Performance measures of a closed-loop run (Turkseven & Ueda 2017, section VII), as plain functions.

The columns come from the plant's contract (:func:`cosim.signals.trace_signals`); metric names from the tracked
output's quantity (N: ``mse_force``) and from the estimated outputs (``mse_estimate_p_chamber_a``).

Every function takes the time vector ``t`` (s) and signal arrays (NumPy arrays or pandas Series of the same
length) and an optional evaluation window ``(t0, t1)`` in s; samples with ``t0 <= t <= t1`` count (both ends
included, 1e-9 s slack against ``k*h`` rounding).  The mean is the plain mean over those samples: the master's
samples are equally spaced, so this is the time average.

* ``mse_<quantity>`` (:func:`mse_force`) -- MSE_F (N^2): mean of ``(reference - tracked)^2``, the reference
  vs the plant's (noise-free) tracked output (actuator: ``F_ref - F_load``); ``rms_<quantity>_error``,
  ``max_abs_<quantity>_error``.
* :func:`mse_virtual` -- MSE_V (N^2): mean of ``(F_Vd - F_V)^2``, a cascaded controller's desired inner input vs
  that input (MSS: desired valve force vs ``F_V = p_valve_a A_a - p_valve_b A_b``, both as the controller
  outputs them, eq. 26/29).
* ``mse_estimate_<output>``: mean of ``(<output>_est - <output>)^2``, a controller's estimate of a plant output
  vs the plant's; ``mse_<quantity>_estimate`` (:func:`mse_chamber_pressure_estimate`): the mean of those of one
  unit, every output weighing equally (actuator: ``(MSE_a + MSE_b) / 2`` of the two chamber pressures, Pa^2,
  i.e. the mean over all 2N squared errors of both sides together), ``rms_<quantity>_estimate`` its root.
* :func:`settling_time` (s, from the step time): the time after which the response stays within
  ``band * |final - initial|`` (2 %) of the *reference's* final value until the end of the window; the crossing
  into the band is interpolated linearly between samples.  NaN when it does not settle: outside the band at the
  end of the window (e.g. a steady-state error or a limit cycle larger than the band), or inside for less than
  the last 10 % of the time from the step to the end of the window (an oscillation through the band).
* ``max_excursion`` (m, in :func:`trace_metrics`): max |x - x_rest| of the measured position over the window
  (actuator: ``x_piston`` from ``env_rest_position``), the environment's displacement (the paper's stayed below
  4 cm).
* :func:`overshoot` (%): ``100 * max(0, max over t >= t_step of sign(final - initial) * (y - final)) /
  |final - initial|`` within the window.
* :func:`undershoot` (%): ``100 * max(0, max over t >= t_step of sign(final - initial) * (y(t_step) - y)) /
  |final - initial|`` within the window: how far the response goes the wrong way, against the step, from where it
  was when the step came (not from the reference's initial value: a loop with a steady-state error before the step
  has not moved against it).

Metrics that catch a bad run (every run reports them; :func:`status_flags` turns them into the run's status):

* ``saturation_fraction`` (-, :func:`saturation_fraction`): the fraction of the window's samples at which a
  command sits at >= 99 % of its range (``|2 u - (max + min)| / (max - min) >= 0.99``, the range from the contract;
  actuator: ``|u| >= 0.99``); with several commands, the largest fraction.
* ``oscillation_*`` (:func:`oscillation`): the tracking error over the *last half* of the window (after settling:
  the window is where the run is meant to be steady, its first half absorbs what is left of the transient; it must
  hold 5 periods of the cut-off, 1 s at 5 Hz, else None) is detrended (a parabola), Hann-windowed and
  Fourier-transformed; above the cut-off ``max(5 Hz, 5 f_ref)`` (``oscillation_cutoff_hz``;
  a sine reference's tracking error has its fundamental and first harmonics below it, a limit cycle of the loop lies
  above) it reports the RMS of the error (``oscillation_rms``) and the frequency and amplitude of its dominant
  component (``oscillation_frequency_hz``, ``oscillation_amplitude``: from the power of the peak's Hann main lobe,
  +-2 bins, so the amplitude does not depend on where the frequency falls between bins).
* ``tracking_gain``, ``tracking_phase_deg`` (:func:`tracking_response`, sine references): the tracked output and the
  reference projected on ``exp(-i 2 pi f_ref t)`` over the largest whole number of reference periods that ends at the
  end of the window (``whole_periods``); gain ``|Y1| / |R1|``, phase ``arg(Y1 / R1)`` in degrees (negative: lag).
  ``mse_<quantity>_whole_periods``: the MSE over the same samples, so that a 0.5 Hz run is not weighed on 2.5
  periods.
* ``undershoot_percent`` (:func:`undershoot`, step references): a step answered by a move against it.  The
  actuator's path from valve command to force (valve, line, chamber, piston on its environment) has no
  right-half-plane zero: it delays and lags, but a step of the command never moves the force the wrong way first.
  A response that does was driven there by its controller (a reversed command), not by the plant.
* ``reference_span``: the reference's range over the window (``max - min``; a step: ``|final - initial|``, a sine:
  ``2 amplitude``), the scale the oscillation is judged against.

:func:`status_flags` with :class:`FlagThresholds` (the reasons for each limit are there) says which of
``saturation``, ``oscillation``, ``amplification``, ``undershoot`` a run shows; a run with any of them has status ``flagged``
instead of ``ok`` (:mod:`cosim.run`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from .signals import TraceSignals, quantity

__all__ = [
    "window_mask",
    "mse",
    "mse_force",
    "mse_virtual",
    "mse_chamber_pressure_estimate",
    "settling_time",
    "overshoot",
    "undershoot",
    "saturation_fraction",
    "oscillation",
    "tracking_response",
    "whole_period_mask",
    "FlagThresholds",
    "status_flags",
    "evaluate",
    "trace_metrics",
]


def _arr(x) -> np.ndarray:
    return np.asarray(x, dtype=float).ravel()


def window_mask(t, window: Sequence[float] | None = None) -> np.ndarray:
    """Boolean mask of the samples with ``t0 <= t <= t1`` (all samples for ``window=None``)."""
    t = _arr(t)
    if window is None:
        return np.ones(t.shape, dtype=bool)
    t0, t1 = float(window[0]), float(window[1])
    if not t1 > t0:
        raise ValueError(f"evaluation window [{t0}, {t1}] s is empty")
    return (t >= t0 - 1e-9) & (t <= t1 + 1e-9)


def mse(t, a, b, window: Sequence[float] | None = None) -> float:
    """Mean of ``(a - b)^2`` over the window; NaN when the window holds no sample."""
    a, b = _arr(a), _arr(b)
    m = window_mask(t, window)
    if a.shape != m.shape or b.shape != m.shape:
        raise ValueError(f"length mismatch: t has {m.size} samples, signals {a.size} and {b.size}")
    if not m.any():
        return math.nan
    d = a[m] - b[m]
    return float(np.mean(d * d))


def mse_force(t, F_ref, F_load, window: Sequence[float] | None = None) -> float:
    """MSE_F in N^2: mean of (F_ref - F_load)^2 over the window."""
    return mse(t, F_ref, F_load, window)


def mse_virtual(t, F_Vd, F_V, window: Sequence[float] | None = None) -> float:
    """MSE_V in N^2: mean of (F_Vd - F_V)^2 over the window (MSS controller's virtual input tracking)."""
    return mse(t, F_Vd, F_V, window)


def mse_chamber_pressure_estimate(t, p_a_est, p_b_est, p_a, p_b, window: Sequence[float] | None = None,
                                  per_side: bool = False) -> float | tuple[float, float, float]:
    """Chamber-pressure estimation MSE in Pa^2: (MSE_a + MSE_b) / 2, both chambers weighted equally.

    With ``per_side=True`` returns ``(average, MSE_a, MSE_b)``.
    """
    ea = mse(t, p_a_est, p_a, window)
    eb = mse(t, p_b_est, p_b, window)
    avg = 0.5 * (ea + eb)
    return (avg, ea, eb) if per_side else avg


def _step_range(t, y, t_step: float, t_end: float | None):
    t, y = _arr(t), _arr(y)
    if t.shape != y.shape:
        raise ValueError(f"length mismatch: t has {t.size} samples, y {y.size}")
    m = t >= t_step - 1e-9
    if t_end is not None:
        m &= t <= t_end + 1e-9
    return t[m], y[m]


def settling_time(t, y, t_step: float, initial: float, final: float, band: float = 0.02,
                  t_end: float | None = None, min_hold: float | None = None) -> float:
    """Time (s, from ``t_step``) after which ``y`` stays within ``band*|final - initial|`` of ``final``.

    Considers ``t_step <= t <= t_end``.  NaN if there is no sample, or ``y`` has not stayed in the band for
    at least ``min_hold`` s at the end (default: 10 % of the time from the step to the last sample) -- an
    oscillation through the band that happens to be inside at the last sample has not settled; 0 if it never
    leaves the band.
    """
    step = final - initial
    if step == 0:
        raise ValueError("settling_time: the step has zero height (initial == final)")
    tt, yy = _step_range(t, y, t_step, t_end)
    if tt.size == 0:
        return math.nan
    tol = band * abs(step)
    excess = np.abs(yy - final) - tol  # > 0: outside the band
    outside = np.flatnonzero(excess > 0)
    if outside.size == 0:
        return 0.0
    j = int(outside[-1])
    if j == tt.size - 1:
        return math.nan
    e0, e1 = excess[j], excess[j + 1]
    frac = e0 / (e0 - e1) if e0 != e1 else 1.0
    t_in = float(tt[j] + frac * (tt[j + 1] - tt[j]))
    hold = 0.1 * (tt[-1] - t_step) if min_hold is None else float(min_hold)
    if tt[-1] - t_in < hold - 1e-12:
        return math.nan
    return t_in - t_step


def _excursion(t, y, t_step: float, initial: float, final: float, t_end: float | None, what: str, against: bool
               ) -> float:
    """Percent of the step's height by which ``y`` (from ``t_step`` to ``t_end``) goes beyond ``final`` in the
    step's direction, or (``against``) beyond its value at ``t_step`` against it; 0 if never, NaN without samples."""
    step = final - initial
    if step == 0:
        raise ValueError(f"{what}: the step has zero height (initial == final)")
    yy = _step_range(t, y, t_step, t_end)[1]
    if yy.size == 0:
        return math.nan
    beyond = np.max(np.sign(step) * ((yy[0] - yy) if against else (yy - final)))
    return float(100.0 * max(0.0, beyond) / abs(step))


def overshoot(t, y, t_step: float, initial: float, final: float, t_end: float | None = None) -> float:
    """Percent overshoot of ``y`` beyond ``final`` in the direction of the step, 0 if none."""
    return _excursion(t, y, t_step, initial, final, t_end, "overshoot", against=False)


def undershoot(t, y, t_step: float, initial: float, final: float, t_end: float | None = None) -> float:
    """Percent excursion of ``y`` against the direction of the step from its value at ``t_step`` (the first sample
    at or after it), relative to the step's height ``|final - initial|``; 0 if none."""
    return _excursion(t, y, t_step, initial, final, t_end, "undershoot", against=True)


def saturation_fraction(u, low: float, high: float, level: float = 0.99) -> float:
    """Fraction of the samples of ``u`` with ``|2 u - (high + low)| / (high - low) >= level`` (a command at
    ``level`` of its range [low, high] or beyond); NaN without samples."""
    u = _arr(u)
    if not high > low:
        raise ValueError(f"saturation_fraction: empty command range [{low}, {high}]")
    if u.size == 0:
        return math.nan
    return float(np.mean(np.abs(2.0 * u - (high + low)) >= level * (high - low)))


def oscillation(t, e, cutoff_hz: float, min_cycles: float = 5.0) -> dict[str, float]:
    """The content of the signal ``e`` (sampled at equally spaced ``t``) above ``cutoff_hz``.

    ``e`` minus its least-squares parabola (what is left of a slow transient), times a Hann window w, is
    transformed (X_k, n samples).  With
    ``P_k = 2 |X_k|^2 / (n sum w^2)`` the one-sided power of bin k (Parseval: a sine of amplitude A gives
    ``sum over its main lobe of P_k = A^2 / 2``), returns

    * ``rms``: ``sqrt(sum of P_k over f_k > cutoff_hz)``;
    * ``frequency_hz``: the frequency of the largest bin above the cut-off (parabolic interpolation of the log
      magnitude between its neighbours);
    * ``amplitude``: ``sqrt(2 sum of P_k over that bin +- 2)`` (the Hann main lobe), the amplitude of a sine there.

    NaN when there are fewer than 16 samples, the samples span fewer than ``min_cycles`` periods of the cut-off
    (too short to tell a sustained oscillation from a transient) or no bin lies above the cut-off.
    """
    t, e = _arr(t), _arr(e)
    nan = {"rms": math.nan, "frequency_hz": math.nan, "amplitude": math.nan}
    n = e.size
    if n < 16 or t.size != n:
        return nan
    h = (t[-1] - t[0]) / (n - 1)
    if not h > 0 or (t[-1] - t[0]) * cutoff_hz < min_cycles:
        return nan
    trend = np.polyval(np.polyfit(t - t[0], e, 2), t - t[0])
    w = np.hanning(n)
    X = np.fft.rfft((e - trend) * w)
    f = np.fft.rfftfreq(n, h)
    P = 2.0 * np.abs(X) ** 2 / (n * np.sum(w * w))
    above = np.flatnonzero(f > cutoff_hz)
    if above.size == 0:
        return nan
    k = int(above[np.argmax(P[above])])
    lobe = P[max(k - 2, int(above[0])):k + 3]
    freq = f[k]
    if 0 < k < f.size - 1 and P[k - 1] > 0 and P[k + 1] > 0 and P[k] > 0:
        a, b, c = np.log(P[k - 1]), np.log(P[k]), np.log(P[k + 1])
        if a - 2 * b + c != 0:
            freq += 0.5 * (a - c) / (a - 2 * b + c) * (f[1] - f[0])
    return {"rms": float(math.sqrt(np.sum(P[above]))), "frequency_hz": float(freq),
            "amplitude": float(math.sqrt(2.0 * np.sum(lobe)))}


def whole_period_mask(t, window: Sequence[float], frequency_hz: float) -> tuple[np.ndarray, int]:
    """(mask, P): the samples of the largest whole number P >= 1 of periods ``1/frequency_hz`` that ends at the end
    of the window, ``t1 - P T <= t < t1`` (the sample at t1 is the first of the next period); P = 0 and an empty
    mask when not one period fits."""
    t = _arr(t)
    t0, t1 = float(window[0]), float(window[1])
    T = 1.0 / frequency_hz
    P = int(math.floor((t1 - t0) / T + 1e-9))
    if P < 1:
        return np.zeros(t.shape, dtype=bool), 0
    start = t1 - P * T
    return (t >= start - 1e-9) & (t < t1 - 1e-9), P


def tracking_response(t, reference, y, frequency_hz: float) -> tuple[float, float]:
    """(gain, phase in degrees) of ``y`` relative to ``reference`` at ``frequency_hz``, from their projections
    ``Y1 = mean(y exp(-i 2 pi f t))`` (likewise R1) over the given samples (a whole number of periods):
    gain ``|Y1| / |R1|``, phase ``arg(Y1 / R1)`` in (-180, 180] (negative: y lags)."""
    t, r, y = _arr(t), _arr(reference), _arr(y)
    if t.size == 0:
        return math.nan, math.nan
    z = np.exp(-2j * math.pi * frequency_hz * t)
    R1, Y1 = np.mean(r * z), np.mean(y * z)
    if abs(R1) == 0:
        return math.nan, math.nan
    ratio = Y1 / R1
    return float(abs(ratio)), float(np.degrees(np.angle(ratio)))


@dataclass(frozen=True)
class FlagThresholds:
    """When a run's metrics make its status ``flagged`` instead of ``ok`` (:func:`status_flags`).

    Attributes:
        saturation_fraction: more than this fraction of the window at >= 99 % of the command range (0.05: the
            fair-tuning rule of issue 8 allows a command saturated < 5 % of the time; a loop held at its limit
            for longer no longer controls, it is driven by the limit).
        oscillation_amplitude: a dominant component above the cut-off larger than this fraction of the
            reference span (0.02: the 2 % band of the settling time; an oscillation that does not fit in it keeps
            the run from ever settling, so the tracking metrics describe a limit cycle, not the controller's
            steady tracking).
        tracking_gain: a sine tracked with more than this amplitude ratio (1.1: the study's acceptance band of
            issue 8 is 0.9-1.1; beyond it the loop amplifies the reference, as the 1.4-2x runs of issue 8 did).
        undershoot_percent: a step answered by a move against it of more than this percentage of the step (2: the
            band of the settling time, within which the response counts as at a value; beyond it, on the far side
            of where it was when the step came, it has left that value in the wrong direction, which the plant
            alone never does).
    """

    saturation_fraction: float = 0.05
    oscillation_amplitude: float = 0.02
    tracking_gain: float = 1.1
    undershoot_percent: float = 2.0


def status_flags(metrics: Mapping[str, Any], thresholds: FlagThresholds = FlagThresholds()
                 ) -> list[tuple[str, str]]:
    """[(flag, reason)] of a run's metrics (``saturation``, ``oscillation``, ``amplification``, ``undershoot``);
    empty: ok.

    Reads ``saturation_fraction``, ``oscillation_amplitude`` / ``reference_span`` /
    ``oscillation_frequency_hz``, ``tracking_gain`` and ``undershoot_percent``; a metric that is None (not
    applicable) raises no flag."""
    def value(name):
        v = metrics.get(name)
        return v if isinstance(v, (int, float)) and math.isfinite(v) else None

    flags = []
    sat = value("saturation_fraction")
    if sat is not None and sat > thresholds.saturation_fraction:
        flags.append(("saturation", f"the command is at >= 99 % of its range for {100 * sat:.1f} % of the window "
                                    f"(limit {100 * thresholds.saturation_fraction:g} %)"))
    amp, span = value("oscillation_amplitude"), value("reference_span")
    if amp is not None and span is not None and span > 0 and amp > thresholds.oscillation_amplitude * span:
        flags.append(("oscillation", f"sustained oscillation of {amp:.3g} at {value('oscillation_frequency_hz'):.3g} "
                                     f"Hz in the tracking error over the last half of the window "
                                     f"({100 * amp / span:.1f} % of the reference span {span:.3g}; limit "
                                     f"{100 * thresholds.oscillation_amplitude:g} %)"))
    gain = value("tracking_gain")
    if gain is not None and gain > thresholds.tracking_gain:
        flags.append(("amplification", f"the output tracks the reference with amplitude ratio {gain:.3g} at the "
                                       f"reference frequency (limit {thresholds.tracking_gain:g})"))
    under = value("undershoot_percent")
    if under is not None and under > thresholds.undershoot_percent:
        flags.append(("undershoot", f"the output goes against the step, {under:.3g} % of the step beyond where it "
                                    f"was when the step came (limit {thresholds.undershoot_percent:g} %): the "
                                    f"controller reversed the command"))
    return flags


def _reference_span(reference: Mapping[str, Any] | None, r: np.ndarray) -> float:
    reference = reference or {}
    kind = reference.get("type")
    if kind == "step" and "final" in reference and "initial" in reference:
        return abs(float(reference["final"]) - float(reference["initial"]))
    if kind in ("sine", "chirp") and "amplitude" in reference:
        return 2.0 * abs(float(reference["amplitude"]))
    return float(np.max(r) - np.min(r)) if r.size else math.nan


OSCILLATION_MIN_HZ = 5.0
"""The oscillation detector's cut-off is ``max(OSCILLATION_MIN_HZ, OSCILLATION_REFERENCE_MULTIPLE * f_ref)``."""
OSCILLATION_REFERENCE_MULTIPLE = 5.0


def _bad_run_metrics(t, df, window, reference, signals, has) -> tuple[dict[str, Any], dict[str, str]]:
    """The metrics that catch a bad run (module docstring), NaN where their signals are missing."""
    nan = math.nan
    q, u = signals.tracked_quantity, signals.tracked_unit
    out: dict[str, Any] = {"saturation_fraction": nan, "reference_span": nan, "oscillation_cutoff_hz": nan,
                           "oscillation_rms": nan, "oscillation_frequency_hz": nan, "oscillation_amplitude": nan,
                           "tracking_gain": nan, "tracking_phase_deg": nan, "whole_periods": None,
                           f"mse_{q}_whole_periods": nan}
    unit = {"saturation_fraction": "1", "reference_span": u, "oscillation_cutoff_hz": "Hz", "oscillation_rms": u,
            "oscillation_frequency_hz": "Hz", "oscillation_amplitude": u, "tracking_gain": "1",
            "tracking_phase_deg": "deg", "whole_periods": "1", f"mse_{q}_whole_periods": f"{u}2"}
    m = window_mask(t, window)
    low, high = signals.command_range
    commands = [c for c in signals.commands if c in has]
    if commands and low is not None and high is not None and m.any():
        out["saturation_fraction"] = max(saturation_fraction(df[c].to_numpy(float)[m], low, high)
                                         for c in commands)
    if signals.reference not in has or signals.tracked not in has or not m.any():
        return out, unit
    r, y = df[signals.reference].to_numpy(float), df[signals.tracked].to_numpy(float)
    out["reference_span"] = _reference_span(reference, r[m])
    reference = reference or {}
    kind = reference.get("type")
    frequencies = [float(reference[k]) for k in ("frequency_hz", "f0_hz", "f1_hz") if k in reference]
    f_ref = max(frequencies, default=0.0)
    cutoff = max(OSCILLATION_MIN_HZ, OSCILLATION_REFERENCE_MULTIPLE * f_ref)
    t0, t1 = (float(window[0]), float(window[1])) if window is not None else (float(t[0]), float(t[-1]))
    late = window_mask(t, (0.5 * (t0 + t1), t1))
    osc = oscillation(t[late], (r - y)[late], cutoff)
    out["oscillation_cutoff_hz"] = cutoff
    out.update({f"oscillation_{k}": v for k, v in osc.items()})
    if kind == "sine" and f_ref > 0:
        periods, P = whole_period_mask(t, (t0, t1), f_ref)
        if P:
            out["whole_periods"] = P
            out["tracking_gain"], out["tracking_phase_deg"] = tracking_response(t[periods], r[periods], y[periods],
                                                                               f_ref)
            d = r[periods] - y[periods]
            out[f"mse_{q}_whole_periods"] = float(np.mean(d * d))
    return out, unit


def _nan_to_none(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


SETTLING_BAND = 0.05
"""The settling band of :func:`disturbance_metrics`, a fraction of the displacement: 5 %, wider than the 2 % of a
step response because the friction leaves the robot hunting by up to 0.2 mm (0.6 % of its smallest 16.6 mm
displacement of Table 4, both ways) and a 2 % band would time that hunting instead of the closed-loop poles."""


def disturbance_metrics(t, force: Mapping[str, float], displaced: Mapping[str, Any], load_time: float,
                        before: float = 0.5, after: float = 1.0) -> tuple[dict[str, float | None], dict[str, str]]:
    """The stiffness a plant shows under a load held from ``load_time`` to the end of the trace: (values, units).

    ``force``: {axis: force component (N)}; ``displaced``: {axis: the output it displaces, an array over t}. For
    each axis the unloaded value is the output's mean over the ``before`` s before the load, the loaded one its
    mean over the last ``after`` s (1 s: whole periods of any slow hunting the friction leaves); ``displacement_<axis>``
    is their difference, ``stiffness_<axis>`` = force / displacement (None where the component is zero: Table 4 of
    Herzig et al. reports only the loaded axes), ``steady_<axis>`` the change of the 0.5 s means over the last
    second (how steady the end was), ``unloaded_<axis>`` the unloaded value, ``settling_<axis>`` the time (s) from
    the load after which the output stays within ``SETTLING_BAND`` of the displacement around its loaded value
    (:func:`settling_time`; None where the component is zero or it has not settled)."""
    t = np.asarray(t, float)
    eps = 1e-9
    if t[0] > load_time - before + eps or t[-1] - load_time < after + 0.5:
        raise ValueError(f"the trace ({t[0]:g} .. {t[-1]:g} s) needs {before:g} s before the load at {load_time:g} s "
                         f"and {after + 0.5:g} s after it")
    window = lambda a, b: (t >= a - eps) & (t < b - eps)  # noqa: E731
    unloaded, loaded = window(load_time - before, load_time), t >= t[-1] - after - eps
    late, later = window(t[-1] - 1.0, t[-1] - 0.5), t >= t[-1] - 0.5 - eps
    scale = max(math.hypot(*force.values()), 1e-12)
    out: dict[str, float | None] = {}
    units: dict[str, str] = {}
    for axis, F in force.items():
        y = np.asarray(displaced[axis], float)
        d = float(y[loaded].mean() - y[unloaded].mean())
        out[f"displacement_{axis}"] = d
        out[f"stiffness_{axis}"] = float(F / d) if abs(F) > 1e-9 * scale and d != 0 else None
        out[f"steady_{axis}"] = float(y[later].mean() - y[late].mean())
        out[f"unloaded_{axis}"] = float(y[unloaded].mean())
        settling = None
        if out[f"stiffness_{axis}"] is not None:
            settling = settling_time(t, y, load_time, y[unloaded].mean(), y[loaded].mean(), SETTLING_BAND)
        out[f"settling_{axis}"] = None if settling is None or math.isnan(settling) else settling
        units.update({f"displacement_{axis}": "m", f"stiffness_{axis}": "N/m", f"steady_{axis}": "m",
                      f"unloaded_{axis}": "m", f"settling_{axis}": "s"})
    return out, units


def load_metrics(df, disturbance: Mapping[str, Any], signals: TraceSignals) -> tuple[dict[str, Any], dict[str, str]]:
    """:func:`disturbance_metrics` of a scenario's ``[disturbance]`` (cosim.disturbance) on its trace, the axis of
    each disturbance input named by the output it displaces up to its first "_" (the robot's x_c: "x")."""
    a = math.radians(disturbance["direction_deg"])
    components = (disturbance["magnitude"] * math.cos(a), disturbance["magnitude"] * math.sin(a))
    force, displaced = {}, {}
    for F, (_, column) in zip(components, signals.displaced):
        axis = column.split(".", 1)[1].split("_", 1)[0]
        force[axis], displaced[axis] = F, df[column].to_numpy(float)
    return disturbance_metrics(df.index.to_numpy(float), force, displaced, disturbance["time"])


def evaluate(df, window: Sequence[float] | None, reference: Mapping[str, Any] | None, signals: TraceSignals,
             x_rest: float | None = None, disturbance: Mapping[str, Any] | None = None
             ) -> tuple[dict[str, Any], dict[str, str]]:
    """All metrics of a run trace and their units: (values, units) (see :func:`trace_metrics`); with a
    ``disturbance`` of magnitude > 0, also the :func:`load_metrics`."""
    t = df.index.to_numpy(float)
    units = df.attrs.get("units", {})
    has = set(df.columns)
    m = window_mask(t, window)
    q, u = signals.tracked_quantity, signals.tracked_unit
    out: dict[str, Any] = {}
    unit: dict[str, str] = {}
    nan = math.nan
    if disturbance is not None and disturbance["magnitude"] > 0 and all(c in has for _, c in signals.displaced):
        out, unit = load_metrics(df, disturbance, signals)
    if signals.tracked is None:
        pass
    elif signals.reference in has and signals.tracked in has:
        e = df[signals.reference].to_numpy(float) - df[signals.tracked].to_numpy(float)
        v = mse(t, df[signals.reference], df[signals.tracked], window)
        out[f"mse_{q}"], out[f"rms_{q}_error"] = v, (math.sqrt(v) if math.isfinite(v) else nan)
        out[f"max_abs_{q}_error"] = float(np.max(np.abs(e[m]))) if m.any() else nan
    else:
        out[f"mse_{q}"] = out[f"rms_{q}_error"] = out[f"max_abs_{q}_error"] = nan
    if signals.tracked is not None:
        unit.update({f"mse_{q}": f"{u}2", f"rms_{q}_error": u, f"max_abs_{q}_error": u})

    virtual = signals.virtual(has)
    out["mse_virtual"] = mse_virtual(t, df[virtual[0]], df[virtual[1]], window) if virtual else nan
    unit["mse_virtual"] = f"{units.get(virtual[1], '')}2" if virtual else ""

    by_unit: dict[str, list[float]] = {}
    for name, est, truth in signals.estimates:
        if est in has and truth in has:
            v = mse(t, df[est], df[truth], window)
            out[f"mse_estimate_{name}"] = v
            unit[f"mse_estimate_{name}"] = f"{units.get(truth, '')}2"
            by_unit.setdefault(units.get(truth, ""), []).append(v)
    for eu, values in by_unit.items():
        eq = quantity(eu)
        avg = float(np.mean(values))
        out[f"mse_{eq}_estimate"], unit[f"mse_{eq}_estimate"] = avg, f"{eu}2"
        out[f"rms_{eq}_estimate"], unit[f"rms_{eq}_estimate"] = (math.sqrt(avg) if math.isfinite(avg) else nan), eu

    out["max_excursion"] = nan
    unit["max_excursion"] = units.get(signals.position, "m") if signals.position else ""
    if x_rest is not None and signals.position in has and m.any():
        out["max_excursion"] = float(np.max(np.abs(df[signals.position].to_numpy(float)[m] - x_rest)))
    out["settling_time"] = out["overshoot_percent"] = out["undershoot_percent"] = nan
    unit["settling_time"], unit["overshoot_percent"], unit["undershoot_percent"] = "s", "%", "%"
    if reference is not None and reference.get("type") == "step" and signals.tracked in has \
            and reference["final"] != reference["initial"]:
        t_end = window[1] if window is not None else None
        args = (t, df[signals.tracked], reference["time"], reference["initial"], reference["final"])
        out["settling_time"] = settling_time(*args, t_end=t_end)
        out["overshoot_percent"] = overshoot(*args, t_end=t_end)
        out["undershoot_percent"] = undershoot(*args, t_end=t_end)
    bad, bad_units = _bad_run_metrics(t, df, window, reference, signals, has)
    out.update(bad)
    unit.update(bad_units)
    return _nan_to_none(out), unit


def trace_metrics(df, window: Sequence[float] | None, reference: Mapping[str, Any] | None, signals: TraceSignals,
                  x_rest: float | None = None) -> dict[str, Any]:
    """All metrics of a run trace (DataFrame indexed by time, Master column names ``block.signal``).

    ``signals`` says which columns are the reference, the tracked output, the estimates, the position
    (:func:`cosim.signals.trace_signals` of the plant's contract).  Metrics whose signals are missing
    (``mse_virtual`` without a virtual input, estimates of a controller without them) and step metrics of a
    non-step reference are None.  ``reference`` is the scenario's reference table (``{"type": "step", "time": ..,
    "initial": .., "final": ..}``).  With ``x_rest`` (the position at which the load is relaxed, m),
    ``max_excursion`` is max |x - x_rest| over the window (m); the paper's rig stayed within 4 cm.
    """
    return evaluate(df, window, reference, signals, x_rest)[0]
