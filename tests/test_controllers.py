"""Tests of the force controllers (controllers/): valve table and psi, filters, validation, tuning, each
controller on its own design model, the line observer against the finite-volume plant, closed loops on
actuator.fmu for 2-10 m lines."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.aliases import expand
from cosim.blocks import Block, Port, Sine, Step
from cosim.master import Master
from controllers import native_lib
from controllers.clib import LIBRARY_PATH
from controllers.common import plant_from_dict
from controllers.estimators import LineObserver, StandardModelEstimator
from controllers.mss import MultipleSurfaceController
from controllers.native_lib import command_for_rate
from controllers.smc import StandardSMC
from controllers.tuning import default_gains, tuning_report
from controllers.valve_table import (DEFAULT_TABLE_PATH, command_for_conductance,
                                     default_table, library, psi)

ROOT = Path(__file__).resolve().parents[1]
FMU = ROOT / "fmus" / "build" / "actuator.fmu"
H = 1e-3
SENSORS = ["p_valve_a", "p_valve_b", "x_piston", "F_load"]
PLANT_OUT = SENSORS + ["p_chamber_a", "p_chamber_b"]


@pytest.fixture(autouse=True, scope="module")
def built():
    """A missing build is a failure, not a skip (make test builds it)."""
    for path in (FMU, LIBRARY_PATH, native_lib.LIBRARY_PATH):
        if not path.is_file():
            pytest.fail(f"{path} is missing: run `make fmus`")


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def fmu_loop(controller: Block, line_length: float, reference: Block, stop: float, fmu_params=None):
    """Closed loop controller <-> actuator.fmu through the co-simulation master; returns the trace."""
    from cosim.fmu_block import FMUBlock

    m = Master()
    m.add(reference, "ref")
    m.add(controller, "ctrl")
    m.add(FMUBlock("plant", FMU, parameters=expand("actuator", {"line_length": line_length, **(fmu_params or {})}),
                   inputs=["u"], outputs=PLANT_OUT, step_size=H), "plant")
    m.connect("ref.y", "ctrl.F_ref")
    for s in SENSORS:
        m.connect(f"plant.{s}", f"ctrl.{s}")
    m.connect("ctrl.u", "plant.u")
    try:
        return m.run(stop, H, progress=False)
    finally:
        m.terminate()


def loop(controller: Block, plant: Block, reference: Block, stop: float):
    m = Master()
    m.add(reference, "ref")
    m.add(controller, "ctrl")
    m.add(plant, "plant")
    m.connect("ref.y", "ctrl.F_ref")
    for s in SENSORS:
        m.connect(f"plant.{s}", f"ctrl.{s}")
    m.connect("ctrl.u", "plant.u")
    return m.run(stop, H, progress=False)


class StandardModelPlant(Block):
    """The SMC's design model in Python: eq. 1 with V_c = V_p + V_L (the line lumped into the chamber, valve-port
    pressure = chamber pressure), the valve of the same table, a rigid environment at mid-stroke (z' = 0, so G = 0
    and eq. 4 gives F_E = F_P - P_atm A_p).  Then eq. 7 holds exactly: dF_E/dt = psi_T C (+ the modelled leaks)."""

    direct_feedthrough = False
    inputs = (Port("u"),)
    outputs = tuple(Port(n) for n in PLANT_OUT)

    def __init__(self, plant, x=0.08, p0=3e5, substeps=20):
        self.p, self.x, self.p0, self.n = plant, x, p0, substeps
        self.sample_time = H
        self.reset()

    def reset(self):
        V1, V2 = self._volumes()
        self.m = [self.p0 * V1 / self.p.RT, self.p0 * V2 / self.p.RT]

    def _volumes(self):
        v1, v2 = self.p.chamber_volumes(self.x)
        return v1 + self.p.V_L[0], v2 + self.p.V_L[1]

    def initial_outputs(self):
        V1, V2 = self._volumes()
        P1, P2 = self.m[0] * self.p.RT / V1, self.m[1] * self.p.RT / V2
        F_E = P1 * self.p.A1 - P2 * self.p.A2 - self.p["p_atm"] * self.p.A_rod
        return {"p_valve_a": P1, "p_valve_b": P2, "p_chamber_a": P1, "p_chamber_b": P2, "x_piston": self.x,
                "F_load": F_E}

    def step(self, t, inputs):
        p, h = self.p, H / self.n
        V1, V2 = self._volumes()
        for _ in range(self.n):
            ma, mb = p.table.port_flows(inputs["u"], self.m[0] * p.RT / V1, self.m[1] * p.RT / V2, p["p_supply"],
                                        p["p_atm"], p["T_air"])
            self.m[0] += h * ma
            self.m[1] += h * mb
        return self.initial_outputs()


class TwoSegmentPlant(Block):
    """The MSS's design model in Python: eqs. 13-15 and 18 per side (valve node V_L/2 fed by the table's valve
    flows, air column with the eq. 16 friction, chamber node V_p + V_L/2), rigid environment at the position where
    V_c1 = V_c2 (so the averaging of eq. 24 is exact in V), F_E = F_P - P_atm A_p.  Eq. 27 is its reduction."""

    direct_feedthrough = False
    inputs = (Port("u"),)
    outputs = tuple(Port(n) for n in PLANT_OUT)

    def __init__(self, plant, p0=3e5, substeps=20):
        self.p, self.p0, self.n = plant, p0, substeps
        self.x = plant.A2 * plant["cylinder_stroke"] / (plant.A1 + plant.A2)  # V_p1 = V_p2 (equal dead volumes)
        self.sample_time = H
        self.reset()

    def reset(self):
        self.pv = [self.p0, self.p0]
        self.q = [0.0, 0.0]
        V = self._volumes()
        self.X = [self.p0 * V[0], self.p0 * V[1]]

    def _volumes(self):
        v1, v2 = self.p.chamber_volumes(self.x)
        return v1 + 0.5 * self.p.V_L[0], v2 + 0.5 * self.p.V_L[1]

    def initial_outputs(self):
        V = self._volumes()
        P1, P2 = self.X[0] / V[0], self.X[1] / V[1]
        return {"p_valve_a": self.pv[0], "p_valve_b": self.pv[1], "p_chamber_a": P1, "p_chamber_b": P2,
                "x_piston": self.x, "F_load": P1 * self.p.A1 - P2 * self.p.A2 - self.p["p_atm"] * self.p.A_rod}

    def step(self, t, inputs):
        p, h = self.p, H / self.n
        lib, V = library(), self._volumes()
        half = (0.5 * p.V_L[0], 0.5 * p.V_L[1])
        for _ in range(self.n):
            flows = p.table.port_flows(inputs["u"], self.pv[0], self.pv[1], p["p_supply"], p["p_atm"], p["T_air"])
            for i in (0, 1):
                Pc = self.X[i] / V[i]
                f = lib.line_friction_coefficient(1, self.q[i], 0.5 * (self.pv[i] + Pc) / p.RT, p.line_diameter[i],
                                                  p["air_viscosity"])
                self.q[i] = (self.q[i] + h * (self.pv[i] - Pc) * p.A_t[i] / p.line_length[i]) / (1 + h * f)
                self.pv[i] += h * (flows[i] - self.q[i]) * p.RT / half[i]
                self.X[i] += h * p.RT * self.q[i]
        return self.initial_outputs()


def mse(a, b) -> float:
    return float(np.mean((np.asarray(a) - np.asarray(b)) ** 2))


# ---------------------------------------------------------------------------
# valve table and psi
# ---------------------------------------------------------------------------


def test_table_reads_the_csv_the_fmu_is_built_from():
    import fmpy

    t = default_table()
    assert t.path == ROOT / "models" / "valves" / "enfield_lh05.csv" == DEFAULT_TABLE_PATH
    md = fmpy.read_model_description(str(FMU))
    start = {v.name: float(v.start) for v in md.modelVariables if v.name.startswith("valve_") and v.start is not None}
    n = int(start["valve_table_points"])
    assert n == len(t.opening)
    for name, arr in (("valve_opening", t.opening), ("valve_conductance", t.conductance),
                      ("valve_critical_ratio", t.critical_ratio)):
        fmu_values = [start[f"{name}[{i + 1}]"] for i in range(n)]
        np.testing.assert_allclose(arr, fmu_values, rtol=1e-15, atol=0)
    # units: dm3/(s bar) x 1e-8 -> m3/(s Pa): full opening 0.6 dm3/(s bar)
    assert t.max_conductance == pytest.approx(0.6e-8)


def test_table_inverse_is_the_inverse_of_the_forward_interpolation():
    t = default_table()
    leak = t.leakage
    # round trip opening -> C -> opening outside the dead band (C strictly increasing there)
    for s in np.linspace(0.05 + 1e-6, 1.0, 397):
        C = t.conductance_at(s)
        assert t.opening_for_conductance(float(C)) == pytest.approx(s, abs=1e-12)
    # round trip C -> opening -> C over the whole range above the leak
    for C in np.linspace(leak * (1 + 1e-9), t.max_conductance, 311):
        s = t.opening_for_conductance(C)
        assert float(t.conductance_at(s)) == pytest.approx(C, rel=1e-12)
        # the smallest such opening: a little less does not reach C
        assert float(t.conductance_at(s - 1e-9)) < C
    # at or below the leak: closed; the dead band is skipped, never entered
    assert t.opening_for_conductance(0.0) == t.opening_for_conductance(leak) == 0.0
    assert t.opening_for_conductance(0.5 * leak) == 0.0
    assert t.opening_for_conductance(leak * (1 + 1e-6)) == pytest.approx(0.05, abs=1e-6)
    assert t.opening_for_conductance(2 * t.max_conductance) == 1.0
    # signed command, sign from the flow direction
    assert command_for_conductance(-3e-9) == -command_for_conductance(3e-9) < 0


def test_psi_matches_hand_computed_iso6358():
    rho0, T0 = 1.185, 293.15
    # choked: p_d/p_u <= b
    assert psi(6e5, 1e5, T0, 0.3) == pytest.approx(rho0 * 6e5, rel=1e-12)
    assert psi(6e5, 1.8e5, 320.0, 0.3) == pytest.approx(rho0 * 6e5 * math.sqrt(T0 / 320.0), rel=1e-12)
    # subsonic: sqrt(1 - ((r - b)/(1 - b))^2), r = 4/6, b = 0.3 (ERRATA form; the paper's eq. 40 is garbled)
    r, b = 4e5 / 6e5, 0.3
    expected = rho0 * 6e5 * math.sqrt(1 - ((r - b) / (1 - b)) ** 2)
    assert psi(6e5, 4e5, T0, b) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(605_655, rel=1e-5)  # 711000 * sqrt(1 - 0.52381^2) = 711000 * 0.851836
    # linear branch above the laminar ratio 0.995
    a = (0.995 - b) / (1 - b)
    q_lin = rho0 * 2e5 * math.sqrt(1 - a * a)
    assert psi(2e5, 0.998 * 2e5, T0, b) == pytest.approx(q_lin * (1 - 0.998) / (1 - 0.995), rel=1e-9)
    # reverse flow is negative
    assert psi(1e5, 6e5, T0, b) == pytest.approx(-rho0 * 6e5, rel=1e-12)


def test_port_flows_equal_the_valve_fmu():
    """The controller's table (CSV -> C struct) against the plant's valve FMU (table compiled from the same CSV)."""
    from cosim.fmu_block import FMUBlock

    t = default_table()
    valve = FMUBlock("valve", ROOT / "fmus" / "build" / "valve.fmu", step_size=1e-3,
                     outputs=["port_a.m_flow", "port_b.m_flow"])
    rng = np.random.default_rng(1)
    try:
        for k in range(40):
            u = rng.uniform(-1.1, 1.1)
            pa, pb = rng.uniform(1.2e5, 5.8e5, 2)
            out = valve.step(k * 1e-3, {"u": u, "port_a.p": pa, "port_b.p": pb})
            a, b = t.port_flows(u, pa, pb, 6e5, 101325.0, 293.15)
            assert a == pytest.approx(out["port_a.m_flow"], rel=1e-12, abs=1e-18)
            assert b == pytest.approx(out["port_b.m_flow"], rel=1e-12, abs=1e-18)
    finally:
        valve.terminate()


def test_command_for_rate_inverts_the_valve_model_including_leaks():
    """The controllers' valve inversion (controllers/native/valve_inverse.c) against the plant's valve flows."""
    t = default_table()
    plant = plant_from_dict({"p_supply": 6e5, "p_atm": 101325.0, "T_air": 293.15})
    pa, pb, wa, wb = 3.2e5, 2.7e5, 800.0, 700.0
    rates = []
    for u in np.linspace(-1, 1, 81):
        ma, mb = t.port_flows(u, pa, pb, 6e5, 101325.0, 293.15)
        rates.append(wa * ma - wb * mb)
    assert np.all(np.diff(rates) >= 0)  # monotone in the signed opening
    for u in list(np.linspace(-1, -0.06, 20)) + list(np.linspace(0.06, 1, 20)):
        ma, mb = t.port_flows(u, pa, pb, 6e5, 101325.0, 293.15)
        u_back, _C, _psi = command_for_rate(plant, wa * ma - wb * mb, wa, wb, pa, pb, u_prev=u)
        assert u_back == pytest.approx(u, abs=1e-9)


@pytest.mark.parametrize("module", ["controllers.clib", "controllers.native_lib"])
def test_missing_library_message(monkeypatch, module):
    import importlib

    vt = importlib.import_module(module)
    monkeypatch.setattr(vt, "_LIB", None)
    monkeypatch.setattr(vt, "LIBRARY_PATH", ROOT / "fmus" / "build" / "no-such-lib.so")
    with pytest.raises(FileNotFoundError, match="make fmus"):
        vt.library()


# ---------------------------------------------------------------------------
# filters
# ---------------------------------------------------------------------------


class Derivative:
    """The controllers' filtered differentiator (controllers/native/filters.c), called one sample at a time."""

    def __init__(self, cutoff_hz, sample_time):
        import ctypes

        self.lib = native_lib.library()
        self.state = ctypes.create_string_buffer(self.lib.ctrl_derivative_size())
        self.lib.ctrl_derivative_init(self.state, cutoff_hz, sample_time)
        self.wc, self.T = 2 * math.pi * cutoff_hz, sample_time

    def update(self, x):
        return self.lib.ctrl_derivative_update(self.state, x)

    def frequency_response(self, f):
        """H(z) = 2 wc (1 - z^-1) / ((2 + wc T) - (2 - wc T) z^-1), the bilinear map of s wc/(s + wc)."""
        zi = np.exp(-1j * 2 * np.pi * f * self.T)
        return 2 * self.wc * (1 - zi) / ((2 + self.wc * self.T) - (2 - self.wc * self.T) * zi)


def test_filtered_derivative():
    f = Derivative(50.0, 1e-3)
    t = np.arange(2000) * 1e-3
    y = [f.update(3.0 + 2.5 * tk) for tk in t]  # ramp: derivative 2.5 after the transient, no kick at t = 0
    assert y[0] == 0.0 and y[-1] == pytest.approx(2.5, rel=1e-9)
    # what it does to a sine is the bilinear transform's exact response
    f = Derivative(50.0, 1e-3)
    fr = 2.0
    y = np.array([f.update(v) for v in np.sin(2 * np.pi * fr * t)])
    H_ = f.frequency_response(fr)
    expected = np.abs(H_) * np.sin(2 * np.pi * fr * t + np.angle(H_))
    assert np.max(np.abs(y[1000:] - expected[1000:])) < 1e-6 * abs(H_)
    assert abs(H_) == pytest.approx(2 * np.pi * fr, rel=0.01)  # a differentiator well below 50 Hz
    # the continuous prototype's -3 dB point, within the bilinear map's frequency warping at 50 Hz / 1 kHz
    assert abs(f.frequency_response(50.0)) == pytest.approx(f.wc / math.sqrt(2), rel=0.03)
    # chained twice: the second derivative of t^2/2
    d1, d2 = Derivative(50.0, 1e-3), Derivative(50.0, 1e-3)
    out = [d2.update(d1.update(0.5 * tk * tk)) for tk in t]
    assert out[-1] == pytest.approx(1.0, rel=1e-6)


# ---------------------------------------------------------------------------
# parameters, gains, tuning
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("cls,kind", [(StandardSMC, "smc"), (MultipleSurfaceController, "mss")])
def test_validation_names_parameter_value_and_range(cls, kind):
    g = default_gains({}, kind)
    name = "lambda" if kind == "smc" else "kp1"
    with pytest.raises(ValueError, match=rf"gain {name} = -2.0 .* outside the valid range \(0"):
        cls({}, dict(g, **{name: -2.0}))
    with pytest.raises(ValueError, match=r"gain cutoff_hz = 900.0 Hz is outside the valid range \(0.0, 500.0\]"):
        cls({}, dict(g, cutoff_hz=900.0))
    with pytest.raises(ValueError, match=r"plant parameter line_length = -1.0 m is outside the valid range"):
        cls({"line_length": -1.0})
    with pytest.raises(ValueError, match="unknown plant parameter"):
        cls({"line_lenght": 5.0})
    with pytest.raises(ValueError, match=r"sample_time = 1.0 s is outside the valid range"):
        cls({}, None, sample_time=1.0)
    c = cls({"line_length": 5.0, "env_stiffness": 2000.0})  # plant-only keys are accepted
    params = c.parameter_values()
    assert params["line_a_length"] == params["line_b_length"] == 5.0 and params["sample_time"] == 1e-3
    assert {p.name for p in c.outputs} >= {"u", "p_chamber_a_est", "p_chamber_b_est"}
    assert {p.name for p in c.inputs} == {"F_ref", "p_valve_a", "p_valve_b", "x_piston", "F_load"}


def test_tuning_rule_is_one_rule_for_both_and_reported():
    expected_a = {}
    for L in (2.0, 5.0, 7.25, 10.0):
        rep = tuning_report({"line_length": L})
        a = rep["a"]
        expected_a[L] = a
        assert a == min(rep["candidates"].values())
        smc, mss = rep["smc"], rep["mss"]
        # the same closed-loop polynomial (p + a)^2 for both design models
        assert np.allclose(np.poly([-smc["lambda"], -smc["k"] / smc["phi"]]), [1, 2 * a, a * a])
        assert np.allclose([1, mss["kp1"], mss["ki1"]], [1, 2 * a, a * a])
        # the inner loop: below the line mode, the sample-rate cap and the wave-impedance bound kp2 L/(2c) <= 0.5,
        # and still faster than the force pole
        op, rule = rep["operating_point"], rep["rule"]
        assert rep["omega_inner"] == min(op["omega_L"], rule["inner_max_product"] / 1e-3,
                                         rule["inner_wave_product"] * op["c"] / L)
        assert mss["kp2"] == pytest.approx(2 * rep["omega_inner"]) and mss["kp2"] * L / (2 * op["c"]) <= 0.5 + 1e-12
        assert rep["omega_inner"] > 2.5 * a
        # the options are the same for both (controllers/native/shaping.h), the volume term from the desired
        # motion only where the line's delay is long against the piston's air-spring mode
        shared = ("env_stiffness", "integral_band", "feedforward_scale", "volume_scale", "reference_rate_limit",
                  "prefilter_hz", "preview_s")
        assert all(smc[k] == mss[k] for k in shared)
        assert (smc["env_stiffness"] > 0) == (op["omega_air"] * L / op["c"] >= rule["volume_feedback_phase"])
        assert default_gains({"line_length": L}, "smc") == smc and default_gains({"line_length": L}, "mss") == mss
        assert "a = min(" in rep["derivation"]
    # the 10 m line is limited by its line mode, the shorter ones by the environment's mode
    assert expected_a[10.0] < expected_a[7.25] <= expected_a[2.0]
    assert tuning_report({"line_length": 10.0})["limited_by"] == "line mode"
    assert tuning_report({"line_length": 2.0})["limited_by"] == "environment mode"
    with pytest.raises(ValueError, match="kind"):
        default_gains({}, "pid")


# ---------------------------------------------------------------------------
# each controller on its own design model
# ---------------------------------------------------------------------------


def test_smc_on_its_design_model_slides_as_its_lyapunov_function_says():
    plant = plant_from_dict({"line_length": 10.0})
    gains = dict(default_gains({"line_length": 10.0}, "smc"), **StandardSMC.paper_options())  # the paper's law
    ctrl = StandardSMC({"line_length": 10.0}, gains)
    design = StandardModelPlant(plant)
    F0 = design.initial_outputs()["F_load"]
    df = loop(ctrl, design, Step(time=0.0, initial=F0 + 8.0, final=F0 + 8.0), 3.0)
    s = df["ctrl.s"].to_numpy()
    e = (df["ref.y"] - df["plant.F_load"]).to_numpy()
    L = 0.5 * s ** 2
    # the standard-model estimate is exact on this plant
    assert np.max(np.abs(df["ctrl.p_chamber_a_est"] - df["plant.p_chamber_a"])) < 1.0  # Pa
    # dL/dt = -k s sat(s/phi) <= 0: L never increases (to the valve's rounding), and s decays at k/phi
    assert np.all(np.diff(L[2:]) <= 1e-6 * L[2])
    a = gains["k"] / gains["phi"]
    t = df.index.to_numpy()
    k1, k2 = np.searchsorted(t, 0.2), np.searchsorted(t, 0.6)
    rate = np.log(abs(s[k1]) / abs(s[k2])) / (t[k2] - t[k1])
    assert rate == pytest.approx(a, rel=0.15)
    # the errors converge: e -> 0 with the integral surface
    assert abs(e[-1]) < 0.02 and abs(s[-1]) < 0.02


def test_mss_on_its_design_model_converges_as_its_lyapunov_function_says():
    L_line = 10.0
    plant = plant_from_dict({"line_length": L_line})
    g = dict(default_gains({"line_length": L_line}, "mss"), **MultipleSurfaceController.paper_options())
    ctrl = MultipleSurfaceController({"line_length": L_line}, g)
    design = TwoSegmentPlant(plant)
    F0 = design.initial_outputs()["F_load"]
    df = loop(ctrl, design, Step(time=0.0, initial=F0 + 8.0, final=F0 + 8.0), 3.0)
    # the observer runs the same model: it reproduces the chamber pressures
    assert mse(df["ctrl.p_chamber_a_est"], df["plant.p_chamber_a"]) < 50.0 ** 2
    e1 = (df["ref.y"] - df["plant.F_load"]).to_numpy()
    e2 = (df["ctrl.F_Vd"] - df["ctrl.F_V"]).to_numpy()
    w1 = np.cumsum(e1) * H
    w2 = np.cumsum(e2) * H
    h_bar = df["ctrl.h_bar"].to_numpy()
    kp1, ki1, kp2, ki2 = g["kp1"], g["ki1"], g["kp2"], g["ki2"]
    c = 2.0 * np.max(h_bar) ** 2 / (4 * kp1 * kp2)  # > h_bar^2/(4 kp1 kp2): dL/dt negative definite
    L = 0.5 * (e1 ** 2 + ki1 * w1 ** 2) + c * 0.5 * (e2 ** 2 + ki2 * w2 ** 2)
    t = df.index.to_numpy()
    # L decreases (every 0.1 s window ends lower than it started) until it reaches the small invariant set the
    # perturbations d1, d2 of eq. 27 leave (eq. 38; here the leaks, f1 != f2 and the air's inertia), and stays in it
    idx = np.searchsorted(t, np.arange(0.05, 2.95, 0.1))
    Lw, L0 = L[idx], L[idx[0]]
    inside = np.flatnonzero(Lw < 1e-3 * L0)
    assert inside.size and inside[0] > 3
    assert np.all(np.diff(Lw[: inside[0] + 1]) < 0)
    assert np.all(Lw[inside[0]:] < 1e-3 * L0)
    assert abs(e1[-1]) < 0.05 and abs(e2[-1]) < 0.05


# ---------------------------------------------------------------------------
# the line observer on the finite-volume plant (paper Fig. 10b)
# ---------------------------------------------------------------------------


def _estimates(df, line_length, observer_friction=1):
    """Both estimators run on one recorded trajectory (same sensors, same commands)."""
    p = plant_from_dict({"line_length": line_length})
    std, obs = StandardModelEstimator(p), LineObserver(p, 4, observer_friction)
    u, pva, pvb, x = (df[c].to_numpy() for c in ("ctrl.u", "plant.p_valve_a", "plant.p_valve_b", "plant.x_piston"))
    S, O = np.empty((len(u), 2)), np.empty((len(u), 2))
    for k in range(len(u)):
        S[k] = std.advance(u[k - 1] if k else 0.0, pva[k], pvb[k], x[k], H)
        obs.advance(pva[k], pvb[k], x[k], H)
        O[k] = obs.pressures(x[k])
    true = np.c_[df["plant.p_chamber_a"].to_numpy(), df["plant.p_chamber_b"].to_numpy()]
    keep = df.index.to_numpy() >= 1.0
    return float(np.mean((S - true)[keep] ** 2)), float(np.mean((O - true)[keep] ** 2))


@pytest.fixture(scope="module")
def mss_10m_2hz():
    """MSS on actuator.fmu, 10 m, 10 N sine at 2 Hz; the plant as built (key "default") and with eq. 16's
    steady friction on the line (key 1)."""
    out = {}
    for key, params in (("default", {}), (1, {"line_friction": 1})):
        ctrl = MultipleSurfaceController({"line_length": 10.0, **params})
        out[key] = fmu_loop(ctrl, 10.0, Sine(amplitude=10.0, frequency_hz=2.0, unit="N"), 4.0, params)
    return out


def test_line_observer_beats_standard_model_on_the_finite_volume_plant(mss_10m_2hz):
    # same friction law in plant and observer (the plant's line_friction = 1 is eq. 16): the two-segment model
    # against the 20-cell finite-volume line
    std, obs = _estimates(mss_10m_2hz[1], 10.0)
    assert std / obs > 5.0, (std, obs)
    # the observer's own output in the closed loop is that estimate
    df = mss_10m_2hz[1][mss_10m_2hz[1].index >= 1.0]
    own = 0.5 * (mse(df["ctrl.p_chamber_a_est"], df["plant.p_chamber_a"])
                 + mse(df["ctrl.p_chamber_b_est"], df["plant.p_chamber_b"]))
    assert own == pytest.approx(obs, rel=1e-6)


def test_line_observer_on_the_default_plant_friction(mss_10m_2hz):
    """On the plant as built (its default line model and friction law), the observer that follows the plant's
    steady friction law (observer_friction = -1, resolved here to the plant's line_a_friction) estimates the chamber
    pressures at least 1.5 times better (MSE) than the standard model: the issue's claim (4), "about an order of
    magnitude", stated as the requirement the observer had on the old line.  Eq. 16 (laminar + turbulent added,
    the paper's over-estimate, ERRATA) is not asserted: its factor on this plant is measured and reported in the
    Turkseven study's sensitivity section (cosim.study_turkseven)."""
    law = int(plant_from_dict({"line_length": 10.0})["line_a_friction"])
    std, obs = _estimates(mss_10m_2hz["default"], 10.0, observer_friction=law)
    assert std / obs >= 1.5, (std, obs)


# ---------------------------------------------------------------------------
# closed loops on actuator.fmu
# ---------------------------------------------------------------------------

# MSE_F bound (N^2) for a 10 N, 1 Hz sine after the first second.  Two starts: lines vented (the FMU's default)
# and lines charged to the valve's null pressure (~4.5 bar), where the valve's leaks take them within ~7 s and
# where friction damps the line's modes least.
MSE_BOUND_1HZ = 3.0
CHARGED = {"p_initial_a": 4.5e5, "p_initial_b": 4.5e5}


@pytest.mark.parametrize("start", ["vented", "charged"])
@pytest.mark.parametrize("cls,line_length", [
    (StandardSMC, 2.0), (StandardSMC, 5.0), (StandardSMC, 7.25), (StandardSMC, 10.0),
    (MultipleSurfaceController, 2.0), (MultipleSurfaceController, 5.0), (MultipleSurfaceController, 7.25),
    (MultipleSurfaceController, 10.0)])
def test_closed_loop_stable_on_long_lines(cls, line_length, start):
    ctrl = cls({"line_length": line_length})
    df = fmu_loop(ctrl, line_length, Sine(amplitude=10.0, frequency_hz=1.0, unit="N"), 4.0,
                  CHARGED if start == "charged" else None)
    assert np.all(np.isfinite(df.to_numpy()))
    e = (df["ref.y"] - df["plant.F_load"]).to_numpy()
    t = df.index.to_numpy()
    late = t >= 1.0
    assert float(np.mean(e[late] ** 2)) < MSE_BOUND_1HZ
    assert np.max(np.abs(e[late])) < 5.0
    # no divergence: the last second is not worse than the second one
    second, last = (t >= 1.0) & (t < 2.0), t >= 3.0
    assert np.mean(e[last] ** 2) < 2.0 * np.mean(e[second] ** 2) + 0.2
    # the valve is not pinned at its stops, and the estimates are physical
    assert np.mean(np.abs(df["ctrl.u"].to_numpy()[late]) > 0.99) < 0.02
    for side in ("a", "b"):
        est = df[f"ctrl.p_chamber_{side}_est"].to_numpy()
        assert np.all((est > 5e4) & (est < 6.5e5))


def test_cylinder_geometry_equals_the_cylinder_fmu():
    """The ctypes mirror of models/cylinder.h gives the FMU's chamber volumes (catches a struct layout drift)."""
    from cosim.fmu_block import FMUBlock

    p = plant_from_dict({"cylinder_dead_volume_a": 3e-6, "cylinder_dead_volume_b": 5e-6})
    cyl = FMUBlock("cyl", ROOT / "fmus" / "build" / "cylinder.fmu", step_size=1e-3,
                   parameters={"cylinder_dead_volume_a": 3e-6, "cylinder_dead_volume_b": 5e-6, "x_initial": 0.05},
                   outputs=["chamber_a.V", "chamber_b.V"])
    try:
        out = cyl.initial_outputs()
    finally:
        cyl.terminate()
    v_a, v_b = p.chamber_volumes(0.05)
    assert v_a == pytest.approx(out["chamber_a.V"], rel=1e-14) and v_b == pytest.approx(out["chamber_b.V"], rel=1e-14)
    assert p.A1 - p.A2 == pytest.approx(p.A_rod, rel=1e-12)
