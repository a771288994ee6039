"""The metrics that catch a bad run (cosim.metrics): against analytic signals, then closed-loop runs that show each
flagged behaviour and runs that do not."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from cosim import metrics
from cosim.demo import format_metrics
from cosim.metrics import (FlagThresholds, oscillation, saturation_fraction, status_flags, tracking_response,
                           whole_period_mask)
from cosim.run import run_scenario
from cosim.scenario import REPO, load_scenario
from cosim.signals import TraceSignals

H = 1e-3


def test_saturation_fraction_of_a_sine_is_the_arcsine_share():
    # |sin(theta)| >= 0.99 on a share 1 - 2 asin(0.99) / pi of a period; 10 000 samples: within 2 samples
    t = np.arange(10_000) / 10_000
    u = np.sin(2 * np.pi * t)
    expected = 1 - 2 * math.asin(0.99) / math.pi
    assert abs(saturation_fraction(u, -1.0, 1.0) - expected) <= 2e-4
    # an asymmetric range [0, 10]: 0.99 of it is u <= 0.05 or u >= 9.95
    assert saturation_fraction([0.04, 0.06, 5.0, 9.96], 0.0, 10.0) == 0.5
    with pytest.raises(ValueError, match="empty command range"):
        saturation_fraction([0.0], 1.0, 1.0)


def test_oscillation_finds_a_limit_cycle_above_the_cutoff_and_nothing_below():
    t = np.arange(0, 2.5, H)
    slow = 3.0 * np.sin(2 * np.pi * 2.0 * t) + 0.4 * t ** 2  # reference harmonics and a drift: below 10 Hz
    for f, a in ((20.0, 0.5), (23.7, 0.05), (137.3, 1.0)):
        e = slow + a * np.sin(2 * np.pi * f * t + 0.3)
        r = oscillation(t, e, cutoff_hz=10.0)
        # the Hann main lobe holds all but ~1e-4 of the sine's power wherever f falls between bins (0.4 Hz apart),
        # the 2 Hz component leaks below 1e-4 of its amplitude into the lobe: 1 % covers both
        assert r["amplitude"] == pytest.approx(a, rel=0.01), (f, r)
        assert r["frequency_hz"] == pytest.approx(f, abs=0.1), (f, r)
        assert r["rms"] == pytest.approx(a / math.sqrt(2), rel=0.02)
    quiet = oscillation(t, slow, cutoff_hz=10.0)
    assert quiet["amplitude"] < 1e-3 * 3.0, quiet
    # too short to tell (fewer than 5 periods of the cut-off): not judged
    assert math.isnan(oscillation(t[:400], slow[:400], cutoff_hz=10.0)["amplitude"])


def test_tracking_response_recovers_gain_and_phase_exactly():
    t = np.arange(0, 4.0, H)  # 4 whole periods of 1 Hz
    r = 5 + 15 * np.sin(2 * np.pi * t)
    y = 5 + 1.3 * 15 * np.sin(2 * np.pi * t - math.radians(20)) + 0.5 * np.sin(2 * np.pi * 3 * t)
    gain, phase = tracking_response(t, r, y, 1.0)
    # discrete orthogonality over whole periods: exact up to rounding
    assert gain == pytest.approx(1.3, abs=1e-9) and phase == pytest.approx(-20.0, abs=1e-7)


def test_whole_periods_end_at_the_end_of_the_window():
    t = np.arange(0, 8.0 + H / 2, H)
    mask, periods = whole_period_mask(t, (3.0, 8.0), 0.5)  # 5 s hold 2 periods of 2 s: [4, 8)
    assert periods == 2 and t[mask][0] == pytest.approx(4.0) and t[mask][-1] == pytest.approx(8.0 - H)
    assert mask.sum() == 4000
    assert whole_period_mask(t, (3.0, 3.5), 1.0)[1] == 0


def test_status_flags_against_each_threshold():
    limits = FlagThresholds()
    ok = {"saturation_fraction": 0.05, "oscillation_amplitude": 0.6, "reference_span": 30.0,
          "oscillation_frequency_hz": 20.0, "tracking_gain": 1.1}
    assert status_flags(ok, limits) == []  # every value at its limit: not beyond it
    assert [f for f, _ in status_flags({**ok, "saturation_fraction": 0.051})] == ["saturation"]
    assert [f for f, _ in status_flags({**ok, "oscillation_amplitude": 0.61})] == ["oscillation"]
    assert [f for f, _ in status_flags({**ok, "tracking_gain": 1.11})] == ["amplification"]
    reason = status_flags({**ok, "oscillation_amplitude": 3.0})[0][1]
    assert "3" in reason and "20 Hz" in reason and "10.0 %" in reason
    assert status_flags({**ok, "undershoot_percent": 2.0}) == []
    assert [f for f, _ in status_flags({**ok, "undershoot_percent": 2.01})] == ["undershoot"]
    # metrics that do not apply (None) raise no flag
    assert status_flags({"saturation_fraction": None, "tracking_gain": None, "oscillation_amplitude": None,
                         "undershoot_percent": None}) == []


def test_undershoot_of_a_right_half_plane_zero_and_of_a_lag():
    """(1 - T s)/(1 + tau s) answers a unit step with 1 - (1 + T/tau) e^(-t/tau): it jumps to -T/tau and recovers;
    sampled at h after the step its lowest sample is the first, an undershoot of 100 ((1 + T/tau) e^(-h/tau) - 1) %
    (27.4 % for T/tau = 0.3, h/tau = 0.02).  The lag 1/(1 + tau s) alone never goes against the step (0 %)."""
    tau, T, t_step = 0.05, 0.015, 0.5
    t = np.arange(0, 1.5 + H / 2, H)
    s = np.clip(t - t_step, 0, None)
    nmp = np.where(t <= t_step + 1e-12, 0.0, 1 - (1 + T / tau) * np.exp(-s / tau))  # the sample at t_step: before
    lag = np.where(t <= t_step + 1e-12, 0.0, 1 - np.exp(-s / tau))
    expected = 100 * ((1 + T / tau) * math.exp(-H / tau) - 1)
    assert metrics.undershoot(t, 5 + 15 * nmp, t_step, 5.0, 20.0) == pytest.approx(expected, rel=1e-9)
    assert metrics.undershoot(t, 20 - 15 * nmp, t_step, 20.0, 5.0) == pytest.approx(expected, rel=1e-9)
    assert metrics.undershoot(t, 5 + 15 * lag, t_step, 5.0, 20.0) == 0.0
    # before the step does not count, nor a steady-state error at the step: the excursion is from y(t_step)
    assert metrics.undershoot(t, np.where(t < 0.2, 0.0, 5 + 15 * lag), t_step, 5.0, 20.0) == 0.0
    assert metrics.undershoot(t, 3 + 15 * lag, t_step, 5.0, 20.0) == 0.0
    assert metrics.undershoot(t, 3 + 15 * nmp, t_step, 5.0, 20.0) == pytest.approx(expected, rel=1e-9)
    # an empty range is NaN; a zero step is refused
    assert math.isnan(metrics.undershoot(t, lag, 2.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="zero height"):
        metrics.undershoot(t, lag, t_step, 1.0, 1.0)


def test_the_metrics_come_from_the_contract_roles_not_from_names():
    """A plant whose command is 'valve', tracked output 'x' with reference 'x_ref': the same metrics."""
    signals = TraceSignals(reference="ref.x_ref", tracked="plant.x", tracked_unit="m", tracked_quantity="position",
                           commands=("ctrl.valve",), command_range=(0.0, 10.0), position=None, estimates=(),
                           measured=("plant.x",), truth=(), pressure_groups=())
    t = np.arange(0, 6.0 + H / 2, H)
    ref = 0.1 * np.sin(2 * np.pi * t)
    x = 1.2 * ref + 0.01 * np.sin(2 * np.pi * 30 * t)
    valve = np.where(t > 5.0, 10.0, 5.0)  # at the top of its range for the last sixth
    df = pd.DataFrame({"ref.x_ref": ref, "plant.x": x, "ctrl.valve": valve}, index=pd.Index(t, name="time"))
    values, units = metrics.evaluate(df, (0.0, 6.0), {"type": "sine", "amplitude": 0.1, "frequency_hz": 1.0},
                                     signals)
    assert values["saturation_fraction"] == pytest.approx(1 / 6, abs=2e-3)
    assert values["tracking_gain"] == pytest.approx(1.2, abs=1e-9)
    assert values["oscillation_frequency_hz"] == pytest.approx(30.0, abs=0.1)
    assert values["oscillation_amplitude"] == pytest.approx(0.01, rel=0.01)
    assert "mse_position_whole_periods" in values and units["oscillation_amplitude"] == "m"
    assert sorted(f for f, _ in status_flags(values)) == ["amplification", "oscillation", "saturation"]


SHORT = ["duration=4.0", "window=[2.0, 4.0]"]
STEP = ['reference={type = "step", initial = 5.0, final = 20.0, time = 2.0}']


def _run(kind: str, overrides):
    sc = load_scenario(REPO / f"scenarios/turkseven_{kind}.toml", [*SHORT, *overrides])
    return run_scenario(sc, None, plots=False, trace=False)


@pytest.mark.parametrize("kind, overrides, flags", [
    # the valve cannot follow +-80 N at 2 Hz through 10 m of line: it sits at its limit most of the time
    ("smc", ["reference.amplitude=80.0", "reference.offset=0.0", "reference.frequency_hz=2.0"], ["saturation"]),
    # an outer gain 2.3x the tuning rule's: a ~8 Hz limit cycle of several N, the valve never at its limit
    ("mss", ["controller.gains.kp1=25.0"], ["oscillation"]),
    # the MSS on a 2 m line at 2 Hz amplifies the reference (ratio ~1.3, issue 8)
    ("mss", ["line_length=2.0", "reference.frequency_hz=2.0"], ["amplification"]),
    # the demo's 5 -> 20 N step on 10 m: the SMC's feed-forward extrapolated 26 ms ahead (prediction_s, the tuning
    # rule's) swings negative after the step's pulse; the valve saturates on the pulse, not on the swing, so the
    # command reverses and the force dips to about -6 N before it rises
    ("smc", STEP, ["undershoot"]),
    # the same loop without the extrapolation goes straight up (it overshoots instead, not a flag)
    ("smc", [*STEP, "controller.gains.prediction_s=0.0"], []),
    # the Turkseven runs as shipped (10 m, 1 Hz), both controllers: none of it
    ("smc", [], []),
    ("mss", [], []),
])
def test_closed_loop_runs_are_flagged_for_what_they_show(kind, overrides, flags):
    r = _run(kind, overrides)
    assert [f for f, _ in status_flags(r.metrics)] == flags, r.metrics
    assert r.status == ("flagged" if flags else "ok") and r.summary["flags"] == flags
    assert len(r.summary["flag_reasons"]) == len(flags)
    printed = format_metrics(r.summary)  # what `python -m cosim run` prints
    assert all(f"flagged: {reason}" in printed for reason in r.summary["flag_reasons"])
