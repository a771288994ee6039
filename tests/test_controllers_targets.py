"""The control-quality targets of issue 8 that the tuning rule meets, on actuator.fmu with the scenarios'
plant (scenarios/turkseven_*.toml: 1000 N/m spring-mass environment, lines charged to the operating point) and
each controller's default gains (controllers/tuning.py):

* 2 Hz sine 5 + 15 sin(2 pi 2 t) N on 10 m, MSS: amplitude ratio 0.9-1.1, phase lag <= 30 degrees,
  MSE_F <= 4 N^2 (gain and phase from the projection on the reference's sinusoid over whole periods);
* 5 -> 20 N step on 5, 7.25 and 10 m, both controllers: overshoot <= 20 %, no sustained oscillation (the force
  stays within 2 % of the step, 0.3 N RMS, around its final value over the last 1.5 s);
* no inner-loop chatter on 2 m: the MSS's MSE_V on 2 m is no larger than on 10 m (2 Hz and 0.5 Hz sines);
* the MSS no longer depends on the plant's grid: with line_segments = 64 (it broke down from 56 on: MSE_F
  ~2.5 -> ~150 N^2 at 10 m, 1 Hz) its MSE_F is within 50 % of the one at 20 segments.

Not asserted because not met (controllers.tuning, items 2 and 8): the 2 % settling time of 0.6 s (0.74-1.5 s on
the steady-friction line, 0.58-1.1 s on the frequency-dependent one).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.run import run_scenario
from cosim.scenario import REPO, load_scenario

SCENARIOS = {"smc": REPO / "scenarios" / "turkseven_smc.toml", "mss": REPO / "scenarios" / "turkseven_mss.toml"}
STEP = ("reference.type=step", "reference.initial=5.0", "reference.final=20.0", "reference.time=1.0",
        "duration=4.0", "window=[1.0, 4.0]")


def run(kind: str, overrides) -> tuple:
    sc = load_scenario(SCENARIOS[kind], list(overrides))
    result = run_scenario(sc, None, progress=False, plots=False)
    assert result.ok, result.error
    return sc, result.trace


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


def test_mss_tracks_the_2hz_sine_on_10m():
    r = sine("mss", 10.0, 2.0)
    assert 0.9 <= r["gain"] <= 1.1, r
    assert r["lag_deg"] <= 30.0, r
    assert r["mse_f"] <= 4.0, r


@pytest.mark.parametrize("kind", ["mss", "smc"])
@pytest.mark.parametrize("line_length", [5.0, 7.25, 10.0])
def test_step_overshoot_and_no_sustained_oscillation(kind, line_length):
    sc, df = run(kind, [f"line_length={line_length}", *STEP])
    t, force = df.index.to_numpy(), df["plant.F_load"].to_numpy()
    overshoot = 100.0 * max(0.0, float(np.max(force[t >= 1.0])) - 20.0) / 15.0
    assert overshoot <= 20.0, overshoot
    late = force[t >= 2.5]
    assert math.sqrt(float(np.mean((late - 20.0) ** 2))) <= 0.02 * 15.0


@pytest.mark.parametrize("frequency_hz", [0.5, 2.0])
def test_no_inner_loop_chatter_on_2m(frequency_hz):
    short, long = sine("mss", 2.0, frequency_hz), sine("mss", 10.0, frequency_hz)
    assert short["mse_v"] <= long["mse_v"], (short, long)


def test_mss_does_not_depend_on_the_plant_grid():
    coarse = sine("mss", 10.0, 1.0, "line_segments=20")
    fine = sine("mss", 10.0, 1.0, "line_segments=64")
    assert fine["mse_f"] <= 1.5 * coarse["mse_f"] + 0.1, (coarse, fine)
    assert fine["mse_f"] < 1.0  # N^2; before the inner-loop bound it was ~150
