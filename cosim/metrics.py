"""Performance measures of a closed-loop run (Turkseven & Ueda 2017, section VII), as plain functions.

Every function takes the time vector ``t`` (s) and signal arrays (NumPy arrays or pandas Series of the same
length) and an optional evaluation window ``(t0, t1)`` in s; samples with ``t0 <= t <= t1`` count (both ends
included, 1e-9 s slack against ``k*h`` rounding).  The mean is the plain mean over those samples: the master's
samples are equally spaced, so this is the time average.

* :func:`mse_force` -- MSE_F (N^2): mean of ``(F_ref - F_load)^2``, reference vs the plant's (noise-free)
  load-cell force.
* :func:`mse_virtual` -- MSE_V (N^2): mean of ``(F_Vd - F_V)^2``, the MSS controller's desired valve force vs
  its valve force ``F_V = p_valve_a A_a - p_valve_b A_b`` (both as the controller outputs them, eq. 26/29).
* :func:`mse_chamber_pressure_estimate` (Pa^2): ``(MSE_a + MSE_b) / 2`` with ``MSE_a`` the mean of
  ``(p_chamber_a_est - p_chamber_a)^2``: the two chambers weigh equally, i.e. the mean over all 2N squared
  errors of both sides together.
* :func:`settling_time` (s, from the step time): the time after which the response stays within
  ``band * |final - initial|`` (2 %) of the *reference's* final value until the end of the window; the crossing
  into the band is interpolated linearly between samples.  NaN when it does not settle: outside the band at the
  end of the window (e.g. a steady-state error or a limit cycle larger than the band), or inside for less than
  the last 10 % of the time from the step to the end of the window (an oscillation through the band).
* ``max_excursion`` (m, in :func:`trace_metrics`): max |x_piston - env_rest_position| over the window, the
  environment's displacement (the paper's stayed below 4 cm).
* :func:`overshoot` (%): ``100 * max(0, max over t >= t_step of sign(final - initial) * (y - final)) /
  |final - initial|`` within the window.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = [
    "window_mask",
    "mse",
    "mse_force",
    "mse_virtual",
    "mse_chamber_pressure_estimate",
    "settling_time",
    "overshoot",
    "trace_metrics",
    "COLUMNS",
]

# trace columns (Master names "block.signal") the metrics read
COLUMNS = {
    "F_ref": "ref.F_ref",
    "F_load": "plant.F_load",
    "p_chamber_a": "plant.p_chamber_a",
    "p_chamber_b": "plant.p_chamber_b",
    "p_chamber_a_est": "ctrl.p_chamber_a_est",
    "p_chamber_b_est": "ctrl.p_chamber_b_est",
    "F_Vd": "ctrl.F_Vd",
    "F_V": "ctrl.F_V",
    "u": "ctrl.u",
    "x_piston": "plant.x_piston",
}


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


def overshoot(t, y, t_step: float, initial: float, final: float, t_end: float | None = None) -> float:
    """Percent overshoot of ``y`` beyond ``final`` in the direction of the step, 0 if none."""
    step = final - initial
    if step == 0:
        raise ValueError("overshoot: the step has zero height (initial == final)")
    tt, yy = _step_range(t, y, t_step, t_end)
    if tt.size == 0:
        return math.nan
    beyond = np.max(np.sign(step) * (yy - final))
    return float(100.0 * max(0.0, beyond) / abs(step))


def _nan_to_none(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def trace_metrics(df, window: Sequence[float] | None = None, reference: Mapping[str, Any] | None = None,
                  columns: Mapping[str, str] = COLUMNS, x_rest: float | None = None) -> dict[str, Any]:
    """All metrics of a run trace (DataFrame indexed by time, Master column names).

    Metrics whose signals are missing (``mse_virtual`` without F_Vd/F_V, pressure estimates of a controller
    without them) and step metrics of a non-step reference are None.  ``reference`` is the scenario's
    reference table (``{"type": "step", "time": .., "initial": .., "final": ..}``).  With ``x_rest`` (the
    environment's rest position, m), ``max_excursion`` is max |x_piston - x_rest| over the window (m); the
    paper's rig stayed within 4 cm.
    """
    t = df.index.to_numpy(float)
    col = {k: (df[c] if c in df.columns else None) for k, c in columns.items()}
    out: dict[str, Any] = {}
    if col["F_ref"] is not None and col["F_load"] is not None:
        e = col["F_ref"].to_numpy(float) - col["F_load"].to_numpy(float)
        m = window_mask(t, window)
        out["mse_force"] = mse_force(t, col["F_ref"], col["F_load"], window)
        out["rms_force_error"] = math.sqrt(out["mse_force"]) if math.isfinite(out["mse_force"]) else math.nan
        out["max_abs_force_error"] = float(np.max(np.abs(e[m]))) if m.any() else math.nan
    else:
        out["mse_force"] = out["rms_force_error"] = out["max_abs_force_error"] = math.nan
    if col["F_Vd"] is not None and col["F_V"] is not None:
        out["mse_virtual"] = mse_virtual(t, col["F_Vd"], col["F_V"], window)
    else:
        out["mse_virtual"] = math.nan
    if all(col[k] is not None for k in ("p_chamber_a_est", "p_chamber_b_est", "p_chamber_a", "p_chamber_b")):
        avg, ea, eb = mse_chamber_pressure_estimate(t, col["p_chamber_a_est"], col["p_chamber_b_est"],
                                                    col["p_chamber_a"], col["p_chamber_b"], window, per_side=True)
        out["mse_chamber_pressure_estimate"] = avg
        out["mse_chamber_pressure_estimate_a"] = ea
        out["mse_chamber_pressure_estimate_b"] = eb
        out["rms_chamber_pressure_estimate"] = math.sqrt(avg) if math.isfinite(avg) else math.nan
    else:
        for k in ("", "_a", "_b"):
            out[f"mse_chamber_pressure_estimate{k}"] = math.nan
        out["rms_chamber_pressure_estimate"] = math.nan
    out["max_excursion"] = math.nan
    if x_rest is not None and col["x_piston"] is not None:
        m = window_mask(t, window)
        if m.any():
            out["max_excursion"] = float(np.max(np.abs(col["x_piston"].to_numpy(float)[m] - x_rest)))
    out["settling_time"] = out["overshoot_percent"] = math.nan
    if reference is not None and reference.get("type") == "step" and col["F_load"] is not None \
            and reference["final"] != reference["initial"]:
        t_end = window[1] if window is not None else None
        args = (t, col["F_load"], reference["time"], reference["initial"], reference["final"])
        out["settling_time"] = settling_time(*args, t_end=t_end)
        out["overshoot_percent"] = overshoot(*args, t_end=t_end)
    return _nan_to_none(out)


UNITS = {
    "mse_force": "N2", "rms_force_error": "N", "max_abs_force_error": "N", "mse_virtual": "N2",
    "mse_chamber_pressure_estimate": "Pa2", "mse_chamber_pressure_estimate_a": "Pa2",
    "mse_chamber_pressure_estimate_b": "Pa2", "rms_chamber_pressure_estimate": "Pa",
    "settling_time": "s", "overshoot_percent": "%", "max_excursion": "m",
}
"""Units of the entries of :func:`trace_metrics`."""
