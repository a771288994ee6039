"""The control-quality targets of issue 8 as requirements, on actuator.fmu with the scenarios' plant
(scenarios/turkseven_*.toml: 1000 N/m spring-mass environment, lines charged to the operating point, the default
line model) and the gains the study uses: the tuning rule's choice per controller and line length
(scenarios/tuned/turkseven.toml, cosim.tune).  For the MSS at 5, 7.25 and 10 m:

* 5 -> 20 N step: overshoot <= 20 %, 2 % settling <= 0.6 s (cosim.metrics.settling_time), no sustained
  oscillation (the force stays within 2 % of the step, 0.3 N RMS, around its final value over the last 1.5 s);
* 2 Hz sine 5 + 15 sin(2 pi 2 t) N: amplitude ratio 0.9-1.1, phase lag <= 30 degrees (projection on the
  reference's sinusoid over whole periods), and at 10 m MSE_F <= 4 N^2;
* no inner-loop chatter on 2 m: the MSS's MSE_V on 2 m is no larger than on 10 m (2 Hz and 0.5 Hz sines);
* the MSS does not depend on the plant's grid (it broke down from line_segments = 56 on: MSE_F ~2.5 -> ~150 N^2
  at 10 m, 1 Hz): at 64 segments its MSE_F is within 50 % of the one at 20.

The SMC's numbers are reported by the study (python -m cosim study turkseven), not asserted.  A requirement the
controllers do not meet yet is marked xfail(strict=True) with the measured value: it fails loudly once met, so
the mark is removed then.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from cosim.metrics import settling_time
from cosim.run import run_scenario
from cosim.scenario import REPO, load_scenario
from cosim.tune import load_tuned, tuned_gains

GAINS = tuned_gains(load_tuned(REPO / "scenarios" / "tuned" / "turkseven.toml"))

SCENARIOS = {"smc": REPO / "scenarios" / "turkseven_smc.toml", "mss": REPO / "scenarios" / "turkseven_mss.toml"}
STEP = ("reference.type=step", "reference.initial=5.0", "reference.final=20.0", "reference.time=1.0",
        "duration=4.0", "window=[1.0, 4.0]")


@functools.lru_cache(maxsize=None)
def _run(kind: str, overrides: tuple) -> tuple:
    sc = load_scenario(SCENARIOS[kind], list(overrides))
    result = run_scenario(sc, None, progress=False, plots=False)
    assert result.ok, result.error
    return sc, result.trace


def run(kind: str, overrides) -> tuple:
    """The scenario with the tuned gains of its controller and line length."""
    overrides = list(overrides)
    length = next(float(o.split("=")[1]) for o in overrides if o.startswith("line_length="))
    gains = GAINS[(kind, length)]
    return _run(kind, tuple(overrides + [f"controller.gains.{k}={v!r}" for k, v in gains.items()]))


def sine(kind: str, line_length: float, frequency_hz: float, *extra) -> dict:
    """Gain, phase lag (deg), MSE_F and MSE_V over the window [2, 6] s (whole periods of 0.5 and 2 Hz)."""
    sc, df = run(kind, [f"line_length={line_length}", f"reference.frequency_hz={frequency_hz}", "duration=6.0",
                        "window=[2.0, 6.0]", *extra])
    t = df.index.to_numpy()
    m = t >= 2.0 - 1e-9
    ref, force = df["ref.F_ref"].to_numpy()[m], df["plant.F_load"].to_numpy()[m]
    basis = np.exp(-2j * np.pi * frequency_hz * t[m])
    ratio = np.mean(force * basis) / np.mean(ref * basis)
    out = {"gain": abs(ratio), "lag_deg": -math.degrees(np.angle(ratio)), "mse_f": float(np.mean((ref - force) ** 2))}
    if "ctrl.F_Vd" in df:
        out["mse_v"] = float(np.mean((df["ctrl.F_Vd"].to_numpy()[m] - df["ctrl.F_V"].to_numpy()[m]) ** 2))
    return out


@pytest.mark.parametrize("line_length", [5.0, 7.25, 10.0])
def test_mss_tracks_the_2hz_sine(line_length):
    r = sine("mss", line_length, 2.0)
    assert 0.9 <= r["gain"] <= 1.1, r
    assert r["lag_deg"] <= 30.0, r
    if line_length == 10.0:
        assert r["mse_f"] <= 4.0, r


def step(kind: str, line_length: float):
    sc, df = run(kind, [f"line_length={line_length}", *STEP])
    return df.index.to_numpy(), df["plant.F_load"].to_numpy()


@pytest.mark.parametrize("line_length", [5.0, 7.25, 10.0])
def test_mss_step_overshoot_and_no_sustained_oscillation(line_length):
    t, force = step("mss", line_length)
    overshoot = 100.0 * max(0.0, float(np.max(force[t >= 1.0])) - 20.0) / 15.0
    assert overshoot <= 20.0, overshoot
    late = force[t >= 2.5]
    assert math.sqrt(float(np.mean((late - 20.0) ** 2))) <= 0.02 * 15.0


NOT_MET = pytest.mark.xfail(strict=True, reason="not met yet: the tuned MSS settles in 0.80 s at 5 m and 0.71 s at "
                             "7.25 m (0.55 s at 10 m); the reference-shaping options that would shorten it cost the "
                             "2 Hz sine its amplitude or ring the environment (the study's evidence table)")


@pytest.mark.parametrize("line_length", [pytest.param(5.0, marks=NOT_MET), pytest.param(7.25, marks=NOT_MET), 10.0])
def test_mss_step_settles_within_0_6_s(line_length):
    t, force = step("mss", line_length)
    ts = settling_time(t, force, 1.0, 5.0, 20.0, band=0.02, t_end=4.0)
    assert ts <= 0.6, ts


@pytest.mark.parametrize("frequency_hz", [0.5, 2.0])
def test_no_inner_loop_chatter_on_2m(frequency_hz):
    short, long = sine("mss", 2.0, frequency_hz), sine("mss", 10.0, frequency_hz)
    assert short["mse_v"] <= long["mse_v"], (short, long)


def test_mss_does_not_depend_on_the_plant_grid():
    coarse = sine("mss", 10.0, 1.0, "line_segments=20")
    fine = sine("mss", 10.0, 1.0, "line_segments=64")
    assert fine["mse_f"] <= 1.5 * coarse["mse_f"] + 0.1, (coarse, fine)
    assert fine["mse_f"] < 1.0  # N^2; before the inner-loop bound it was ~150
