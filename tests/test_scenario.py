"""Tests of cosim.scenario, cosim.run, cosim.metrics, cosim.refs and the run / refs / demo command line.

(The result-directory guarantees and the CLI's refusals are in tests/test_run_files.py.)"""

from __future__ import annotations

import json
import math
import os
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cosim.blocks import Block, Port
from cosim.contracts import load_contract
from cosim.master import read_csv
from cosim.result_dir import RESULT_MARKER
from cosim.signals import trace_signals
from cosim import metrics as M

ROOT = Path(__file__).resolve().parents[1]
ACTUATOR = ROOT / "fmus" / "build" / "actuator.fmu"


@pytest.fixture
def actuator_fmu():
    if not ACTUATOR.exists():  # as tests/conftest.py: a missing FMU is a failure, not a skip (make test builds it)
        pytest.fail(f"{ACTUATOR} is missing: run `make fmus` (make test does)")
    return ACTUATOR


needs_fmu = pytest.mark.usefixtures("actuator_fmu")

MINIMAL = """
duration = 0.3
[plant]
fmu = "fmus/build/actuator.fmu"
[controller]
kind = "smc"
[reference]
type = "sine"
amplitude = 10.0
frequency_hz = 2.0
"""


def write(tmp_path, text: str, name: str = "sc.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def load(tmp_path, text=MINIMAL, overrides=()):
    from cosim.scenario import load_scenario

    return load_scenario(write(tmp_path, text), list(overrides))


class StandIn(Block):
    """Trivial stand-in for the real controllers: the interface of StandardSMC, a P law on the load cell.

    u = k (F_ref - F_load), clipped; the 'chamber estimates' are just the valve pressures it reads."""

    inputs = tuple(Port(n, u) for n, u in (("F_ref", "N"), ("p_valve_a", "Pa"), ("p_valve_b", "Pa"),
                                            ("x_piston", "m"), ("F_load", "N")))
    outputs = (Port("u", "1"), Port("p_chamber_a_est", "Pa"), Port("p_chamber_b_est", "Pa"))

    def __init__(self, plant, gains, sample_time=1e-3, fail_at=None):
        self.plant, self.sample_time, self.fail_at = dict(plant), sample_time, fail_at
        self.gains = {"k": 0.02, **(gains or {})}

    def step(self, t, inputs):
        if self.fail_at is not None and t >= self.fail_at - 1e-12:
            raise RuntimeError(f"stand-in controller gave up at t = {t:g}")
        u = max(-1.0, min(1.0, self.gains["k"] * (inputs["F_ref"] - inputs["F_load"])))
        return {"u": u, "p_chamber_a_est": inputs["p_valve_a"], "p_chamber_b_est": inputs["p_valve_b"]}


def standin(kind, plant, gains, sample_time):
    return StandIn(plant, gains, sample_time)


def registered_standin(plant_name, kind, plant, gains, sample_time):
    """In place of cosim.run.make_controller (which also takes the plant's contract name)."""
    return StandIn(plant, gains, sample_time)


ACTUATOR_CONTRACT = load_contract("actuator")


# ---------------------------------------------------------------------------
# TOML parsing, defaults, overrides
# ---------------------------------------------------------------------------

@needs_fmu
def test_turkseven_scenarios_parse():
    from cosim.scenario import load_scenario

    for kind in ("smc", "mss"):
        sc = load_scenario(ROOT / "scenarios" / f"turkseven_{kind}.toml")
        assert sc.controller_kind == kind and sc.name == f"turkseven_{kind}"
        assert sc.plant_parameters["line_length"] == 10.0
        assert sc.reference == {"type": "sine", "frequency_hz": 1.0, "amplitude": 15.0, "offset": 5.0,
                                "phase_deg": 0.0}
        assert sc.step == 1e-3 and sc.window == (3.0, 8.0) and sc.duration == 8.0
        assert sc.warnings == []  # -10..20 N on 1000 N/m: -1..+2 cm, inside the stroke
        p = sc.plant_dict()
        lo, hi = sc.reference["offset"] - sc.reference["amplitude"], sc.reference["offset"] + sc.reference["amplitude"]
        assert max(abs(lo), abs(hi)) / p["env_stiffness"] <= 0.03  # the environment stays within +-3 cm
    a = load_scenario(ROOT / "scenarios" / "turkseven_smc.toml").to_dict()
    b = load_scenario(ROOT / "scenarios" / "turkseven_mss.toml").to_dict()
    for d in (a, b):
        d.pop("name"), d.pop("description"), d.pop("controller")
    assert a == b  # same plant, reference, sensors: only the controller differs


@needs_fmu
def test_minimal_scenario_defaults(tmp_path):
    sc = load(tmp_path)
    assert sc.name == "sc" and sc.step == 1e-3 and sc.window == (0.0, 0.3)
    assert sc.plant_fmu == ACTUATOR and sc.plant_parameters == {}
    assert sc.reference == {"type": "sine", "amplitude": 10.0, "frequency_hz": 2.0, "offset": 0.0, "phase_deg": 0.0}
    assert sc.gains is None and sc.sensors == {} and sc.sensor_seed == 0
    assert sc.record_plant == list(ACTUATOR_CONTRACT.outputs)  # every output of the contract
    assert sc.record_plant[:2] == ["p_valve_a", "p_valve_b"] and len(sc.record_plant) == 14
    assert sc.plant_dict()["line_length"] == 10.0  # FMU default


@needs_fmu
def test_set_overrides(tmp_path):
    sc = load(tmp_path, overrides=[
        "line_length=5",                      # un-dotted plant parameter -> plant.parameters
        "reference.frequency_hz=2.5",         # dotted: a table key
        "plant.line_segments=10",             # plant.NAME shortcut, Integer parameter
        "controller.gains.k=3",               # creates the table
        "controller.kind=mss",                # bare word -> string
        'description="quoted string"',
        "window=[0.1, 0.2]",                  # TOML array
        "sensors.F_load.noise_std=0.1",
        "sensors.seed=42",
        "duration=0.4",
    ])
    assert sc.plant_parameters == {"line_length": 5.0, "line_segments": 10}
    assert isinstance(sc.plant_parameters["line_segments"], int)
    assert sc.reference["frequency_hz"] == 2.5 and sc.reference["amplitude"] == 10.0
    assert sc.gains == {"k": 3.0} and sc.controller_kind == "mss"
    assert sc.description == "quoted string" and sc.window == (0.1, 0.2) and sc.duration == 0.4
    assert sc.sensors == {"F_load": {"noise_std": 0.1, "quantization": 0.0}} and sc.sensor_seed == 42
    assert sc.controller_plant_dict() == {"line_length": 5.0, "line_segments": 10}


@needs_fmu
def test_set_reference_type_starts_a_new_table(tmp_path):
    sc = load(tmp_path, overrides=["reference.type=step", "reference.final=20", "reference.time=0.1"])
    assert sc.reference == {"type": "step", "final": 20.0, "initial": 0.0, "time": 0.1}
    sc = load(tmp_path, overrides=['reference={type = "step", final = 7}'])  # inline table
    assert sc.reference["final"] == 7.0


def test_parse_override_literals():
    from cosim.scenario import ScenarioError, parse_override

    assert parse_override("a=5") == ("a", 5)
    assert parse_override("a = 2.5e-3") == ("a", 2.5e-3)
    assert parse_override("a=true") == ("a", True)
    assert parse_override('a="x y"') == ("a", "x y")
    assert parse_override("a=step") == ("a", "step")
    assert parse_override("a=some/path.csv") == ("a", "some/path.csv")
    assert parse_override("a=[1, 2]") == ("a", [1, 2])
    for bad in ("a", "=3", "a.=3", "a=", "a=1.2.3", "a=3x"):
        with pytest.raises(ScenarioError):
            parse_override(bad)


@needs_fmu
@pytest.mark.parametrize("override, key, words", [
    ("duraton=3", "duraton", ["did you mean", "'duration'"]),
    ("line_lenght=5", "line_lenght", ["unknown key", "'line_length'"]),
    ("line_length=abc", "plant.parameters.line_length", ["expected a number", "string 'abc'"]),
    ("line_length=500", "plant.parameters.line_length", ["out of range", "[0.01, 100]", "m"]),
    ("line_segments=2.5", "plant.parameters.line_segments", ["expected an integer"]),
    ("line_segments=65", "plant.parameters.line_segments", ["out of range", "[1, 64]"]),
    ("plant.parameters.T_ari=300", "plant.parameters.T_ari", ["no parameter", "'T_air'"]),
    ("plant.parameters.F_load=1", "plant.parameters.F_load", ["not a settable parameter"]),
    ("reference.frequency_hz=-1", "reference.frequency_hz", ["must be > 0"]),
    ("reference.frequency_hz=800", "reference.frequency_hz", ["Nyquist"]),
    ("reference.amplitud=3", "reference.amplitud", ["unknown key of a sine reference", "'amplitude'"]),
    ("reference.type=stpe", "reference.type", ["not one of", "'step'"]),
    ("reference.type=step", "reference.final", ["required for a step reference"]),
    ("controller.kind=pid", "controller.kind", ["not one of", "'smc'"]),
    ("controller.gain.k=1", "controller.gain", ["unknown key", "'gains'"]),
    ("duration=0.3005", "duration", ["not an integer multiple of step"]),
    ("duration=-1", "duration", ["must be > 0"]),
    ("window=[0.2, 0.5]", "window", ["0 <= t0 < t1 <= duration"]),
    ("window=3", "window", ["expected [t0, t1]"]),
    ("sensors.F_lod.noise_std=1", "sensors.F_lod", ["not a Real output", "'F_load'"]),
    ("sensors.F_load.noise_std=-1", "sensors.F_load.noise_std", ["must be >= 0"]),
    ("sensors.F_load.noise=1", "sensors.F_load.noise", ["unknown key", "'noise_std'"]),
    ("sensors.seed=1.5", "sensors.seed", ["expected an integer"]),
    ("record.plant=[\"p_valve_c\"]", "record.plant", ["no variable 'p_valve_c'", "'p_valve_a'"]),
    ("record.every=0", "record.every", ["must be >= 1"]),
    ("duration.x=1", "duration", ["not a table"]),
    ("plant.fmu=nothere.fmu", "plant.fmu", ["file not found"]),
])
def test_errors_name_the_key(tmp_path, override, key, words):
    from cosim.scenario import ScenarioError

    with pytest.raises(ScenarioError) as ei:
        load(tmp_path, overrides=[override])
    e = ei.value
    assert e.key == key, str(e)
    for w in words:
        assert w in str(e), str(e)
    assert key in str(e)
    assert e.source == "--set", str(e)  # the problem came from the override, and the message says so


@needs_fmu
def test_file_errors_name_file_and_key(tmp_path):
    from cosim.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=r"sc\.toml: invalid TOML"):
        load(tmp_path, MINIMAL + "\nbroken = \n")
    with pytest.raises(ScenarioError, match=r"sc\.toml: reference\.amplitude: required for a sine reference"):
        load(tmp_path, MINIMAL.replace("amplitude = 10.0", ""))
    with pytest.raises(ScenarioError, match=r"sc\.toml: plant\.parameters\.line_length: expected a number"):
        load(tmp_path, MINIMAL + '[plant.parameters]\nline_length = "10"\n')
    with pytest.raises(ScenarioError, match=r"^--set: reference\.time: step at 0\.5 s is not before the end"):
        load(tmp_path, MINIMAL, ["reference.type=step", "reference.final=1", "reference.time=0.5"])
    with pytest.raises(ScenarioError, match=r"sc\.toml: reference\.time: step at 0\.5 s is not before the end"):
        load(tmp_path, MINIMAL.replace('type = "sine"', 'type = "step"\nfinal = 1.0\ntime = 0.5')
             .replace("amplitude = 10.0\nfrequency_hz = 2.0", ""))
    with pytest.raises(ScenarioError, match="cannot read the scenario"):
        from cosim.scenario import load_scenario
        load_scenario(tmp_path / "missing.toml")


@needs_fmu
def test_feasibility_warning(tmp_path):
    sc = load(tmp_path, overrides=["env_stiffness=100"])  # 10 N on 100 N/m: 10 cm, beyond the 8 cm half-stroke
    assert any("beyond the stroke" in w for w in sc.warnings)


@needs_fmu
def test_resolved_scenario_roundtrips(tmp_path):
    from cosim.scenario import dumps_toml, scenario_from_dict

    sc = load(tmp_path, overrides=["line_length=5", "controller.gains.k=3", "sensors.F_load.quantization=0.5",
                                   "valve_opening[2]=0.06"])
    text = sc.to_toml()
    again = scenario_from_dict(tomllib.loads(text), "resolved")
    assert again.to_dict() == sc.to_dict()
    assert tomllib.loads(dumps_toml({"a": {"b.c": 1, "d": [1.5, "x"]}, "e": True})) == \
        {"a": {"b.c": 1, "d": [1.5, "x"]}, "e": True}


# ---------------------------------------------------------------------------
# Reference construction
# ---------------------------------------------------------------------------

def test_reference_construction(tmp_path):
    from cosim.reference import build_reference

    s = build_reference({"type": "step", "time": 0.5, "initial": 5.0, "final": 20.0}, "F_ref", "N")
    assert s.output_names == ("F_ref",) and s.outputs[0].unit == "N"
    assert [s.step(t, {})["F_ref"] for t in (0.0, 0.499, 0.5, 1.0)] == [5.0, 5.0, 20.0, 20.0]
    sine = build_reference({"type": "sine", "amplitude": 15.0, "frequency_hz": 1.0, "offset": 5.0, "phase_deg": 0.0},
                           "F_ref", "N")
    for t in (0.0, 0.125, 0.25, 0.75):
        assert sine.value(t) == pytest.approx(5.0 + 15.0 * math.sin(2 * math.pi * t), abs=1e-12)
    ch = build_reference({"type": "chirp", "amplitude": 2.0, "f0_hz": 1.0, "f1_hz": 3.0, "offset": 1.0,
                          "duration": 2.0}, "F_ref", "N")
    t = 0.7
    assert ch.value(t) == pytest.approx(1.0 + 2.0 * math.sin(2 * math.pi * (t + (3 - 1) * t * t / 4)))
    p = tmp_path / "ref.csv"
    p.write_text("t,force\n0,0\n1,10\n2,10\n")
    tab = build_reference({"type": "csv", "path": p, "time_column": "t", "value_column": "force"}, "F_ref", "N")
    assert [tab.value(x) for x in (-1, 0.25, 1.5, 3)] == [0.0, 2.5, 10.0, 10.0]


@needs_fmu
def test_csv_reference_in_scenario(tmp_path):
    p = tmp_path / "ref.csv"
    p.write_text("time,value\n0,0\n0.3,3\n")
    sc = load(tmp_path, overrides=["reference.type=csv", f"reference.path={str(p)!r}".replace("'", '"')])
    assert sc.reference["path"] == p
    from cosim.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=r"reference\.path: .*missing column"):
        load(tmp_path, overrides=["reference.type=csv", f'reference.path="{p}"', "reference.value_column=F"])
    with pytest.raises(ScenarioError, match=r"reference\.path: file not found"):
        load(tmp_path, overrides=["reference.type=csv", "reference.path=nothere.csv"])


# ---------------------------------------------------------------------------
# Metrics against hand-computed values
# ---------------------------------------------------------------------------

def test_mse_of_known_sine_errors():
    t = np.arange(0, 4.0 + 1e-12, 1e-3)
    A, w = 15.0, 2 * np.pi * 1.0
    ref = 5 + A * np.sin(w * t)
    # amplitude error B sin(wt) over whole periods: MSE = B^2 / 2
    assert M.mse_force(t, ref, ref - 2.0 * np.sin(w * t), window=(1.0, 3.0)) == pytest.approx(2.0, rel=1e-3)
    # phase lag phi: e = 2 A sin(phi/2) cos(wt - phi/2), MSE = A^2 (1 - cos phi)
    phi = 0.3
    lag = 5 + A * np.sin(w * t - phi)
    assert M.mse_force(t, ref, lag, (1.0, 3.0)) == pytest.approx(A * A * (1 - math.cos(phi)), rel=1e-3)
    # constant offset: exactly c^2, on any window
    assert M.mse_force(t, ref, ref + 0.5, (0.1234, 0.2)) == pytest.approx(0.25, rel=1e-12)
    # the window selects samples: error 1 only inside [1, 2] -> MSE 1 there, 0 on [2.5, 3]
    e = np.where((t >= 1) & (t <= 2), 1.0, 0.0)
    assert M.mse(t, e, 0 * e, (1.0, 2.0)) == 1.0 and M.mse(t, e, 0 * e, (2.5, 3.0)) == 0.0
    assert M.mse_virtual(t, ref, ref + 3.0) == pytest.approx(9.0)
    assert math.isnan(M.mse(t, ref, ref, (10.0, 11.0)))  # no sample in the window
    with pytest.raises(ValueError):
        M.mse(t, ref, ref[:-1])


def test_pressure_estimate_mse_averages_both_sides():
    t = np.linspace(0, 1, 101)
    pa, pb = 2e5 + 0 * t, 3e5 + 1e4 * np.sin(t)
    avg, a, b = M.mse_chamber_pressure_estimate(t, pa + 1000.0, pb - 2000.0, pa, pb, per_side=True)
    assert a == pytest.approx(1e6) and b == pytest.approx(4e6) and avg == pytest.approx(2.5e6)
    assert M.mse_chamber_pressure_estimate(t, pa + 1000.0, pb - 2000.0, pa, pb) == pytest.approx(2.5e6)


def test_settling_time_first_order_and_overshoot_second_order():
    h, tau, t_step = 1e-3, 0.1, 0.5
    t = np.arange(0, 3.0 + 1e-12, h)
    y = np.where(t < t_step, 5.0, 5.0 + 15.0 * (1 - np.exp(-(t - t_step) / tau)))
    # |y - final| = 15 exp(-t'/tau) = 2 % of 15  ->  t' = tau ln 50
    assert M.settling_time(t, y, t_step, 5.0, 20.0) == pytest.approx(tau * math.log(50), abs=h / 10)
    assert M.settling_time(t, y, t_step, 5.0, 20.0, band=0.05) == pytest.approx(tau * math.log(20), abs=h / 10)
    assert M.overshoot(t, y, t_step, 5.0, 20.0) == 0.0
    # downward step, same shape
    yd = 25.0 - y
    assert M.settling_time(t, yd, t_step, 20.0, 5.0) == pytest.approx(tau * math.log(50), abs=h / 10)
    # not settled within the window (or a steady-state error > 2 %) -> NaN
    assert math.isnan(M.settling_time(t, y, t_step, 5.0, 20.0, t_end=0.8))
    assert math.isnan(M.settling_time(t, y - 0.5, t_step, 5.0, 20.0))
    assert M.settling_time(t, np.full_like(t, 20.0), t_step, 5.0, 20.0) == 0.0
    # a limit cycle of +-1 N around 20 N (band +-0.3 N) that happens to be inside at the last sample: not settled
    cyc = 20.0 + np.sin(2 * np.pi * 20 * (t - t_step))
    assert abs(cyc[-1] - 20.0) < 0.3 and math.isnan(M.settling_time(t, cyc, t_step, 5.0, 20.0))
    # ... but a response that settled before the last 10 % counts, and min_hold can be set
    assert M.settling_time(t, y, t_step, 5.0, 20.0, min_hold=2.0) == pytest.approx(tau * math.log(50), abs=h / 10)
    assert math.isnan(M.settling_time(t, y, t_step, 5.0, 20.0, min_hold=2.2))
    # underdamped second order, zeta = 0.5: overshoot = 100 exp(-pi zeta / sqrt(1 - zeta^2)) = 16.30 %
    z, wn = 0.5, 20.0
    wd, s = wn * math.sqrt(1 - z * z), np.clip(t - t_step, 0, None)
    y2 = 1 - np.exp(-z * wn * s) * (np.cos(wd * s) + z / math.sqrt(1 - z * z) * np.sin(wd * s))
    assert M.overshoot(t, y2, t_step, 0.0, 1.0) == pytest.approx(100 * math.exp(-math.pi * z / math.sqrt(1 - z * z)),
                                                                 abs=0.01)
    assert M.overshoot(t, -y2, t_step, 0.0, -1.0) == pytest.approx(16.30, abs=0.01)
    with pytest.raises(ValueError):
        M.settling_time(t, y, t_step, 1.0, 1.0)


def test_trace_metrics_on_a_dataframe():
    t = np.arange(0, 2.0 + 1e-12, 1e-3)
    df = pd.DataFrame({"ref.F_ref": 10 + 0 * t, "plant.F_load": 9 + 0 * t, "plant.p_chamber_a": 2e5 + 0 * t,
                       "plant.p_chamber_b": 2e5 + 0 * t, "ctrl.p_chamber_a_est": 2e5 + 100 + 0 * t,
                       "ctrl.p_chamber_b_est": 2e5 - 100 + 0 * t, "plant.x_piston": 0.09 + 0 * t},
                      index=pd.Index(t, name="time"))
    df.attrs["units"] = {"plant.p_chamber_a": "Pa", "plant.p_chamber_b": "Pa"}
    signals = trace_signals(ACTUATOR_CONTRACT)
    m, units = M.evaluate(df, (0.5, 2.0), {"type": "sine"}, signals, x_rest=0.08)
    assert m == M.trace_metrics(df, (0.5, 2.0), {"type": "sine"}, signals, x_rest=0.08)
    assert m["mse_force"] == pytest.approx(1.0) and m["rms_force_error"] == pytest.approx(1.0)
    assert m["mse_virtual"] is None  # no F_Vd / F_V (SMC)
    assert m["mse_pressure_estimate"] == pytest.approx(1e4)  # (100^2 + 100^2) / 2
    assert m["mse_estimate_p_chamber_a"] == m["mse_estimate_p_chamber_b"] == pytest.approx(1e4)
    assert m["rms_pressure_estimate"] == pytest.approx(100.0)
    assert units["mse_pressure_estimate"] == "Pa2" and units["mse_estimate_p_chamber_a"] == "Pa2"
    assert m["settling_time"] is None and m["overshoot_percent"] is None
    assert m["max_excursion"] == pytest.approx(0.01)
    m = M.trace_metrics(df, (0.5, 2.0), {"type": "step", "time": 0.5, "initial": 0.0, "final": 10.0}, signals)
    assert m["settling_time"] is None  # 10 % below the target: never within 2 %
    assert m["overshoot_percent"] == 0.0


# ---------------------------------------------------------------------------
# Sensors: quantization and seeded noise
# ---------------------------------------------------------------------------

def test_sensor_quantization_exact():
    from cosim.sensors import Sensors

    s = Sensors(["F_load", "p_valve_a"], {"F_load": {"quantization": 0.5}}, seed=0)
    outs = [s.step(0.0, {"F_load": x, "p_valve_a": 123456.789})["F_load"] for x in (1.24, 1.26, -0.26, 0.0, 3.0)]
    assert outs == [1.0, 1.5, -0.5, 0.0, 3.0]
    assert s.step(0.0, {"F_load": 0.0, "p_valve_a": 123456.789})["p_valve_a"] == 123456.789  # untouched channel


def test_sensor_noise_is_seeded_and_per_channel():
    from cosim.sensors import Sensors

    cfg = {"F_load": {"noise_std": 0.1}, "x_piston": {"noise_std": 1e-5, "quantization": 1e-5}}

    def run(sensors, n=2000):
        return np.array([[v for v in sensors.step(k * 1e-3, {c: 1.0 for c in sensors.channels}).values()]
                         for k in range(n)])

    a = Sensors(["F_load", "x_piston"], cfg, seed=3)
    ya = run(a)
    a.reset()
    np.testing.assert_array_equal(run(a), ya)  # reset restarts the streams
    np.testing.assert_array_equal(run(Sensors(["F_load", "x_piston"], cfg, seed=3)), ya)  # same seed, same noise
    assert not np.array_equal(run(Sensors(["F_load", "x_piston"], cfg, seed=4))[:, 0], ya[:, 0])
    # a channel's noise depends on the seed and its name only, not on the other channels
    alone = Sensors(["F_load"], {"F_load": cfg["F_load"]}, seed=3)
    np.testing.assert_array_equal(run(alone)[:, 0], ya[:, 0])
    assert np.std(ya[:, 0]) == pytest.approx(0.1, rel=0.1) and np.mean(ya[:, 0]) == pytest.approx(1.0, abs=0.01)
    # noise, then quantization: on the grid
    q = ya[:, 1] / 1e-5
    np.testing.assert_allclose(q, np.round(q), atol=1e-6)


# ---------------------------------------------------------------------------
# Runs with the stand-in controller
# ---------------------------------------------------------------------------

@needs_fmu
def test_run_writes_trace_metrics_and_plots(tmp_path):
    from cosim.run import run_scenario

    sc = load(tmp_path, overrides=["sensors.F_load.quantization=0.01", "window=[0.1, 0.3]"])
    out = tmp_path / "run"
    r = run_scenario(sc, out, controller_factory=standin, progress=False)
    assert r.ok and r.error is None and r.out_dir == out
    files = ["trace.csv", "scenario.toml", "force.png", "command.png", "pressures.png", "metrics.json"]
    assert r.files == files and sorted(os.listdir(out)) == sorted([*files, RESULT_MARKER])
    assert (out / RESULT_MARKER).read_text().splitlines() == sorted(files)  # how the next run knows them
    assert [p for p in os.listdir(tmp_path) if p.startswith(".")] == []  # no temporary left over
    df = read_csv(out / "trace.csv")
    assert len(df) == 301 and df.index[-1] == pytest.approx(0.3)
    for c in ("ref.F_ref", "sensor.F_load", "ctrl.u", "ctrl.p_chamber_a_est", "plant.F_load", "plant.p_chamber_a",
              "plant.mdot_chamber_b"):
        assert c in df.columns
    assert df.attrs["units"]["plant.F_load"] == "N" and df.attrs["units"]["ref.F_ref"] == "N"
    # the controller saw the quantized load cell, the metrics use the plant's force
    q = df["sensor.F_load"].to_numpy() / 0.01
    np.testing.assert_allclose(q, np.round(q), atol=1e-6)
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "ok" and m["error"] is None and m["gains"] == {"k": 0.02}
    assert m["metrics"]["mse_force"] == pytest.approx(
        M.mse_force(df.index, df["ref.F_ref"], df["plant.F_load"], (0.1, 0.3)))
    assert m["metrics"]["mse_virtual"] is None and m["metrics"]["mse_pressure_estimate"] > 0
    assert m["metric_units"]["mse_force"] == "N2" and m["metric_units"]["mse_pressure_estimate"] == "Pa2"
    for png in ("force.png", "command.png", "pressures.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the resolved scenario reruns to the same trace
    from cosim.scenario import load_scenario

    again = run_scenario(load_scenario(out / "scenario.toml"), None, controller_factory=standin, progress=False)
    pd.testing.assert_frame_equal(again.trace, r.trace)


@needs_fmu
def test_loop_reuses_a_plant_block_for_another_case(tmp_path):
    """A sweep worker keeps one FMU instance: the second case, on the reused plant with other parameters, gives
    the trace of a fresh run."""
    from cosim.loop import build_loop
    from cosim.run import run_scenario

    cases = [load(tmp_path, overrides=[f"line_length={L}", "duration=0.05"]) for L in (5, 8)]
    fresh = [run_scenario(sc, None, controller_factory=standin, progress=False).trace for sc in cases]
    first = build_loop(cases[0], standin)
    plant = first.plant
    try:
        pd.testing.assert_frame_equal(first.master.run(0.05, 1e-3, progress=False), fresh[0])
        second = build_loop(cases[1], standin, plant=plant)
        pd.testing.assert_frame_equal(second.master.run(0.05, 1e-3, progress=False), fresh[1])
        second.terminate()
        assert plant.unzip_directory is not None  # still the caller's
        with pytest.raises(ValueError, match="cannot be reused"):
            build_loop(load(tmp_path, overrides=["step=5e-4", "duration=0.05"]), standin, plant=plant)
    finally:
        plant.terminate()


@needs_fmu
def test_scenario_on_the_fmi3_actuator_gives_the_fmi2_trace(tmp_path):
    """The same scenario on fmus/build/fmi3/actuator.fmu: the contract check takes FMI 3.0 types, the FMI 3.0
    backend sets the structural line_*_segments in Configuration Mode, and the trace is the FMI 2.0 one."""
    from cosim.run import run_scenario

    fmu3 = ROOT / "fmus" / "build" / "fmi3" / "actuator.fmu"
    if not list((ROOT / "fmus" / "fmi").glob("fmi3*")):
        pytest.skip("no FMI 3.0 layer in fmus/fmi")
    assert fmu3.exists(), f"{fmu3} is missing: run `make fmus`"
    overrides = ["duration=0.05", "line_length=5", "line_segments=12"]
    runs = [run_scenario(load(tmp_path, overrides=[*overrides, f'plant.fmu="{f}"']), None,
                         controller_factory=standin, progress=False) for f in (ACTUATOR, fmu3)]
    assert all(r.ok for r in runs)
    pd.testing.assert_frame_equal(runs[1].trace, runs[0].trace, check_exact=True)


@needs_fmu
def test_record_every_decimates_the_file_not_the_metrics(tmp_path):
    from cosim.run import run_scenario

    sc = load(tmp_path, overrides=["record.every=7", "record.plant=[\"x_piston\", \"line_a_segments\"]"])
    r = run_scenario(sc, tmp_path / "run", controller_factory=standin, progress=False, plots=False)
    df = read_csv(tmp_path / "run" / "trace.csv")
    assert len(r.trace) == 301 and len(df) == 44 and df.index[-1] == pytest.approx(0.3)  # 0, 7 ms, ..., 294 ms, 300 ms
    assert (df["plant.line_a_segments"] == 24).all()  # an Integer parameter (default 24), recorded


@needs_fmu
def test_fmu_init_failure_clear_message_and_exit_1(tmp_path, capsys, monkeypatch):
    """x_initial = 0.5 m is within the variable's range [0, 2] but beyond the 0.16 m stroke: the FMU rejects it."""
    import cosim.run
    from cosim.__main__ import main

    monkeypatch.setattr(cosim.run, "make_controller", registered_standin)
    out = tmp_path / "run"
    out.mkdir()
    (out / "force.png").write_bytes(b"stale")  # from an earlier run, which listed it
    (out / RESULT_MARKER).write_text("force.png\n")
    rc = main(["run", str(write(tmp_path, MINIMAL)), "--out", str(out), "--set", "x_initial=0.5"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "simulation failed at t = 0 s" in err and "x_initial = 0.5 m must be in [0, cylinder_stroke = 0.16 m]" in err
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "failed" and "x_initial" in m["error"]["message"] and m["error"]["time"] == 0.0
    assert len(read_csv(out / "trace.csv")) == 0
    assert not (out / "force.png").exists()  # no stale plot of another run next to this run's files


@needs_fmu
def test_fmu_error_mid_run_keeps_partial_trace(tmp_path):
    """No end stop, no spring, valve wide open: the piston runs through the end cap and the FMU fails."""
    from cosim.run import run_scenario

    class Open(StandIn):
        def step(self, t, inputs):
            return {"u": 1.0, "p_chamber_a_est": 0.0, "p_chamber_b_est": 0.0}

    sc = load(tmp_path, overrides=["cylinder_stop_stiffness=0", "cylinder_stop_damping=0", "env_stiffness=0",
                                   "duration=1.0"])
    out = tmp_path / "run"
    r = run_scenario(sc, out, controller_factory=lambda *a: Open({}, None), progress=False)
    assert r.status == "failed" and 0.05 < r.error_time < 1.0
    assert "FMU 'plant'" in r.error and "fmi2DoStep" in r.error
    df = read_csv(out / "trace.csv")
    assert len(df) == round(r.error_time / 1e-3) and df.index[-1] < r.error_time
    assert np.isfinite(df.to_numpy()).all()
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "failed" and m["error"]["block"] == "plant" and m["metrics"] == {}
    assert (out / "force.png").exists()  # plots of what was simulated


@needs_fmu
def test_block_raising_mid_run_keeps_partial_trace_and_cli_exit_1(tmp_path, capsys, monkeypatch):
    import cosim.run
    from cosim.__main__ import main

    monkeypatch.setattr(cosim.run, "make_controller",
                        lambda plant_name, kind, plant, gains, h: StandIn(plant, gains, h, fail_at=0.1))
    out = tmp_path / "run"
    assert main(["run", str(write(tmp_path, MINIMAL)), "--out", str(out), "--no-plots"]) == 1
    err = capsys.readouterr().err
    assert "simulation failed at t = 0.1 s" in err and "stand-in controller gave up" in err
    df = read_csv(out / "trace.csv")
    assert len(df) == 100 and df.index[-1] == pytest.approx(0.099)
    assert json.loads((out / "metrics.json").read_text())["error"]["block"] == "ctrl"


@needs_fmu
def test_nothing_half_written_when_writing_fails(tmp_path, monkeypatch):
    from cosim import plots
    from cosim.run import run_scenario

    sc = load(tmp_path)
    out = tmp_path / "run"
    run_scenario(sc, out, controller_factory=standin, progress=False)
    before = {p: (out / p).read_bytes() for p in os.listdir(out)}

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(plots, "plot_run", boom)
    with pytest.raises(OSError, match="disk full"):
        run_scenario(load(tmp_path, overrides=["reference.amplitude=5"]), out, controller_factory=standin,
                     progress=False)
    assert {p: (out / p).read_bytes() for p in os.listdir(out)} == before  # the previous result, intact
    assert [p for p in os.listdir(tmp_path) if p.startswith(".")] == []


@needs_fmu
def test_cli_scenario_error_exit_2(tmp_path, capsys):
    from cosim.__main__ import main

    rc = main(["run", str(write(tmp_path, MINIMAL)), "--out", str(tmp_path / "o"), "--set", "line_lenght=5"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "error: --set: line_lenght: unknown key" in err and "'line_length'" in err
    assert not (tmp_path / "o").exists()


@needs_fmu
def test_cli_run_ok(tmp_path, capsys, monkeypatch):
    import cosim.run
    from cosim.__main__ import main

    monkeypatch.setattr(cosim.run, "make_controller", registered_standin)
    rc = main(["run", str(write(tmp_path, MINIMAL)), "--out", str(tmp_path / "o"), "--set", "line_length=5",
               "--set", "reference.frequency_hz=3", "--no-plots"])
    assert rc == 0
    assert "MSE_F =" in capsys.readouterr().out
    sc = tomllib.loads((tmp_path / "o" / "scenario.toml").read_text())
    assert sc["plant"]["parameters"]["line_length"] == 5.0 and sc["reference"]["frequency_hz"] == 3.0


@needs_fmu
def test_unknown_gain_of_a_real_controller_names_the_key(tmp_path):
    from cosim.controller_factory import make_controller
    from cosim.scenario import ScenarioError

    with pytest.raises(ScenarioError) as ei:
        make_controller("actuator", "smc", {}, {"lamda": 3.0}, 1e-3)
    assert ei.value.key == "controller.gains.lamda" and "'lambda'" in str(ei.value)


# ---------------------------------------------------------------------------
# Golden traces
# ---------------------------------------------------------------------------

def _trace(n=151, h=0.01):
    t = np.arange(n) * h
    df = pd.DataFrame({"plant.F_load": 10 * np.sin(2 * np.pi * t), "ctrl.u": 0.3 * np.cos(2 * np.pi * t),
                       "plant.p_chamber_a": 2e5 + 5e4 * np.sin(t)}, index=pd.Index(t, name="time"))
    df.attrs["units"] = {"plant.F_load": "N", "ctrl.u": "1", "plant.p_chamber_a": "Pa"}
    return df


def test_golden_comparison_logic(tmp_path):
    from cosim.refs import ATOL, RTOL, compare, downsample, read_golden, tolerances, write_golden

    ref = _trace()
    write_golden(ref, tmp_path / "g.csv")
    golden = read_golden(tmp_path / "g.csv")
    assert compare(ref, golden).ok
    tol = {c: t.sizes(golden.index.to_numpy(float), golden[c].to_numpy(float))[1] for c, t in tolerances(golden).items()}
    assert tol["plant.F_load"] == pytest.approx(max(RTOL * 20, ATOL["N"]), rel=1e-6)  # span 20 N
    # inside the band: ok; a perturbation at one sample beyond it: fails, naming signal, time and size
    near = ref.copy()
    near["plant.F_load"] += 0.5 * tol["plant.F_load"]
    assert compare(near, golden).ok
    bad = ref.copy()
    bad.iloc[77, bad.columns.get_loc("plant.p_chamber_a")] += 2 * tol["plant.p_chamber_a"]
    c = compare(bad, golden)
    assert not c.ok and len(c.problems) == 1 and c.problems[0].startswith("plant.p_chamber_a: outside its tube by")
    assert "at t = 0.77 s" in c.problems[0]
    assert c.signals["plant.p_chamber_a"].ratio == pytest.approx(2.0, rel=1e-3)
    # a missing signal fails
    c = compare(ref.drop(columns=["ctrl.u"]), golden)
    assert not c.ok and c.problems[0].startswith("ctrl.u: missing from the run")
    # a shorter time range fails
    c = compare(ref.iloc[:100], golden)
    assert not c.ok and "different length" in c.problems[0]
    # a time shift by one golden sample (10 ms) fails: no time tolerance (cosim.refs.TIME_TOL)
    late = ref.copy()
    late.index = late.index + 0.01
    assert not compare(late, golden).ok
    # a NaN where the golden trace has a number fails
    nan = ref.copy()
    nan.iloc[5, 0] = np.nan
    assert not compare(nan, golden).ok
    # a full-rate trace is compared at the golden points
    t = np.arange(1501) * 1e-3
    full = pd.DataFrame({"plant.F_load": 10 * np.sin(2 * np.pi * t), "ctrl.u": 0.3 * np.cos(2 * np.pi * t),
                         "plant.p_chamber_a": 2e5 + 5e4 * np.sin(t), "extra": t}, index=pd.Index(t, name="time"))
    assert compare(full, golden).ok
    assert list(downsample(full, 10, ["plant.F_load", "nope"]).columns) == ["plant.F_load"]
    assert len(downsample(full, 10)) == 151


def test_golden_files_are_small():
    from cosim.refs import REFS_DIR

    total = sum(p.stat().st_size for p in REFS_DIR.glob("*.csv"))
    assert total < 200_000


def _golden_names():
    from cosim.refs import golden_names

    names = golden_names()
    assert len(names) >= 4, "tests/refs/ has lost its golden scenarios"
    return names


@needs_fmu
@pytest.mark.parametrize("name", _golden_names())
def test_golden_trace(name):
    """Rerun a golden scenario and compare with tests/refs/NAME.csv (tube: cosim.refs.RTOL, ATOL, TIME_TOL)."""
    from cosim.refs import REFS_DIR, compare, downsample, read_golden, run_golden
    csv = REFS_DIR / f"{name}.csv"
    assert csv.exists(), f"{csv} missing: generate it with `python -m cosim refs`"
    res = run_golden(name)
    assert res.ok, res.error
    c = compare(downsample(res.trace), read_golden(csv))
    assert c.ok, f"{name} differs from its golden trace (python -m cosim refs shows and regenerates):\n" + c.report()


@needs_fmu
def test_refs_command_regenerates_and_reports(tmp_path, capsys, monkeypatch):
    import cosim.run
    from cosim import refs

    monkeypatch.setattr(cosim.run, "make_controller", registered_standin)
    write(tmp_path, MINIMAL, "g1.toml")
    assert refs.main(refs_dir=tmp_path) == 0
    assert "g1: new golden trace (31 points" in capsys.readouterr().out
    golden = read_csv(tmp_path / "g1.csv")
    assert len(golden) == 31 and "plant.F_load" in golden.columns and "ctrl.F_Vd" not in golden.columns
    assert refs.main(refs_dir=tmp_path, check=True) == 0
    out = capsys.readouterr().out
    assert "g1: unchanged" in out and "plant.F_load" in out
    # tamper with the committed trace: --check reports it and fails; regenerating restores it
    text = (tmp_path / "g1.csv").read_text().splitlines()
    cols = text[0].split(",")
    row = text[12].split(",")
    row[cols.index("plant.F_load")] = str(float(row[cols.index("plant.F_load")]) + 1.0)
    text[12] = ",".join(row)
    (tmp_path / "g1.csv").write_text("\n".join(text) + "\n")
    assert refs.main(refs_dir=tmp_path, check=True) == 1
    out = capsys.readouterr().out
    assert "g1: CHANGED" in out and "FAIL plant.F_load: outside its tube by" in out
    assert refs.main(refs_dir=tmp_path) == 0
    assert refs.main(refs_dir=tmp_path, check=True) == 0
    assert refs.main(["nope"], refs_dir=tmp_path) == 2


@needs_fmu
def test_demo_with_stand_in_controllers(tmp_path, capsys, monkeypatch):
    import cosim.run
    from cosim import demo

    monkeypatch.setattr(cosim.run, "make_controller", registered_standin)
    out = tmp_path / "out"
    rc = demo.main(out, jobs=1, overrides=["duration=2.0", "window=[1.5, 2.0]"])
    assert rc == 0
    text = capsys.readouterr().out
    for name in ("smc_sine", "mss_sine", "smc_step", "mss_step"):
        assert name in text
        assert json.loads((out / name / "metrics.json").read_text())["status"] == "ok"
    assert "MSE_F (N²)" in text and "settling (s)" in text
    assert (out / "comparison.png").read_bytes()[:4] == b"\x89PNG"
    rows = pd.read_csv(out / "summary.csv")
    assert list(rows["run"]) == ["smc_sine", "mss_sine", "smc_step", "mss_step"]
    assert rows["mse_force"].notna().all()
