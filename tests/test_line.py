"""Line: conservation of mass and energy, relaxation to the wall temperature, steady friction against
Hagen-Poiseuille / Darcy-Weisbach, wave arrival, and refusal of bad settings. (Small-signal response against
Bergh-Tijdeman: tests/test_line_bt.py; the friction and thermal modules: tests/test_line_friction.py, _thermal.py.)"""
import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import fmu, simulate
from cosim.aliases import expand_for_fmu
from line_c import Line


def actuator(parameters):
    """The actuator's per-line parameters from the shared names (line_length -> line_a_length, line_b_length)."""
    return expand_for_fmu(fmu("actuator"), parameters)

R, T, MU, GAMMA = 287.05, 293.15, 1.81e-5, 1.4
CP = GAMMA * R / (GAMMA - 1)
C_ISO, C_ADIABATIC = math.sqrt(R * T), math.sqrt(GAMMA * R * T)  # isothermal and adiabatic sound speeds, m/s
SEALED = {"valve_preset": 0, "valve_table_points": 2, "valve_opening[1]": 0.0, "valve_opening[2]": 1.0,
          "valve_conductance[1]": 0.0, "valve_conductance[2]": 5e-9}  # no leakage: u = 0 closes every edge


@pytest.mark.parametrize("line_model", [1, 0])
def test_closed_lines_and_chambers_conserve_mass(line_model):
    """Unequal initial pressures and a closed valve: waves run and the piston moves, the air mass stays. The lines
    conserve their mass exactly (it is their state); the chambers' states are (p, T), whose mass p V / (R T)
    drifts with the integrator's error (measured 4.7e-9 / 7e-10 / 9e-11 at solver_tolerance 1e-6 / 1e-7 / 1e-8),
    so the bound is checked at 1e-8."""
    df = simulate("actuator", 1.0, 1e-3, actuator({**SEALED, "p_initial_a": 4e5, "p_initial_b": 1.2e5,
                                                   "line_model": line_model, "solver_tolerance": 1e-8}),
                  {"u": 0.0}, ["air_mass", "x_piston"])
    assert np.ptp(df.x_piston) > 0.01
    drift = np.max(np.abs(df.air_mass / df.air_mass.iloc[0] - 1))
    assert drift < 1e-9


def random_state(line, rng, p0=4e5):
    """A physical but far-from-rest state: pressures, flows, filtered flows and temperatures all perturbed."""
    x = line.initial(p0)
    n = line.p.segments
    x[:n] *= rng.uniform(0.5, 1.5, n)
    x[n:] = rng.normal(scale=2e-4, size=x.size - n)  # flows (kg/s) and filtered flows
    x[2 * n:6 * n] = rng.normal(scale=5.0, size=4 * n)  # thermal modes, K
    return x


@pytest.mark.parametrize("seed", range(5))
def test_mass_and_energy_balance_hold_at_any_state(seed):
    """Pointwise identities of the right-hand side (so any Runge-Kutta step keeps the mass exactly, and the energy
    to its accuracy): d/dt sum M = m_a - m_b, and d/dt sum M c_v T = enthalpy in at a - enthalpy out at b + wall
    heat (the face fluxes telescope). Flow in at a from the valve (T_a), flow at b either way."""
    rng = np.random.default_rng(seed)
    line = Line(length=10.0, diameter=0.004, segments=12, model=1)
    n = line.p.segments
    x = random_state(line, rng)
    m_a, T_a, T_b = 3e-4 * (1 if seed % 2 else -1), 300.0, 280.0
    dx, out = line.derivatives(x, m_a, p_b=3.9e5, T_a=T_a, T_b=T_b)
    M, T_node = x[:n], T + x[2 * n:6 * n].reshape(n, 4).sum(axis=1)
    dM, dT = dx[:n], dx[2 * n:6 * n].reshape(n, 4).sum(axis=1)
    assert dM.sum() == pytest.approx(m_a - out.m_flow_b, abs=1e-15)
    dU = CP / GAMMA * np.sum(dM * T_node + M * dT)
    h_a = m_a * CP * (T_a if m_a > 0 else out.T_a)
    h_b = out.m_flow_b * CP * (out.T_b if out.m_flow_b > 0 else T_b)
    assert dU == pytest.approx(h_a - h_b + line.heat(x), rel=1e-10, abs=1e-9 * abs(h_a))


def test_sloshing_line_relaxes_to_wall_temperature():
    """10 m x 4 mm at 6 bar, port a closed, port b held at 2 bar: the gas expands, flows and sloshes, is cooled and
    heated by kelvins, and comes back to rest at the wall temperature: the last node at T_air, no wall heat, and
    internal energy c_v p_b V / R and mass p_b V / (R T) of the tube (the modes decay at >= 5.8 kappa / R^2)."""
    L, D, p_b = 10.0, 0.004, 2e5
    df = simulate("line", 4.0, 1e-3, {"line_length": L, "line_diameter": D, "p_initial": 6e5},
                  {"port_a.m_flow": 0.0, "port_b.p": p_b},
                  ["port_b.T_out", "wall_heat_flow", "air_internal_energy", "air_mass"])
    V = math.pi * D * D / 4 * L
    assert df["port_b.T_out"].min() < T - 1.0  # the expansion cools the gas
    end = df.iloc[-1]
    assert end["port_b.T_out"] == pytest.approx(T, abs=1e-3)
    assert abs(end["wall_heat_flow"]) < 1e-6 * np.max(np.abs(df.wall_heat_flow))
    assert end["air_internal_energy"] == pytest.approx(CP / GAMMA * p_b * V / R, rel=1e-6)
    assert end["air_mass"] == pytest.approx(p_b * V / (R * T), rel=1e-6)


DARCY = {0: lambda Re: 64 / Re if Re < 2300 else 0.3164 * Re ** -0.25,  # Hagen-Poiseuille / Blasius, outside the blend
         1: lambda Re: 64 / Re + 0.316 * Re ** -0.25,                     # Turkseven & Ueda eq. (43): both terms
         2: lambda Re: 64 / Re}


@pytest.mark.parametrize("line_model", [1, 0])
@pytest.mark.parametrize("friction, flow", [(2, 1e-4), (0, 4e-4), (0, 1e-4), (1, 3e-4)])
def test_steady_pressure_drop(friction, flow, line_model):
    """Isothermal compressible pipe flow: p1^2 - p2^2 = lambda q^2 R T L / (D A^2) (Darcy-Weisbach), p1 at x = 0.
    The unsteady friction terms vanish in steady flow and the gas stays at the wall temperature (the energy
    equation neglects frictional heating, as the isothermal law does)."""
    L, D, N, p2 = 2.0, 0.004, 10, 1e5
    A = math.pi * D * D / 4
    Re = 4 * flow / (math.pi * D * MU)
    assert not 2300 < Re < 4000
    lam = DARCY[friction](Re)
    p1 = math.sqrt(p2 ** 2 + lam * flow ** 2 * R * T * L / (D * A * A))
    df = simulate("line", 3.0, 1e-3, {"line_length": L, "line_segments": N, "line_friction": friction,
                                      "line_model": line_model, "p_initial": p2, "solver_tolerance": 1e-9},
                  {"port_a.m_flow": flow, "port_b.p": p2}, ["port_a.p", "port_b.m_flow"])
    end = df.iloc[-1]
    assert end["port_b.m_flow"] == pytest.approx(flow, rel=1e-6)
    # the lumped steady drop is exact for the quadratic law up to the density's variation over a cell: 1e-3
    assert end["port_a.p"] - p2 == pytest.approx(p1 - p2, rel=0.01)


@pytest.mark.parametrize("length, segments", [(10.0, 20), (10.0, 64), (2.0, 20)])
def test_valve_step_reaches_the_chamber_after_l_over_c(length, segments):
    """The valve opens fully: the chamber rises 2 kPa after about L / c (the front's arrival against BT:
    tests/test_line_bt.py). The large step is turbulent and its front is attenuated on the way, so 2 kPa is
    crossed a little after L / c (c adiabatic, the high-frequency limit): within -6 % .. +8 %."""
    df = simulate("actuator", 1.5 * length / C_ISO, 1e-5 * length,
                  actuator({"line_length": length, "line_segments": segments}),
                  {"u": 1.0}, ["p_chamber_a", "p_valve_a"])
    rise = df.index[np.argmax(df.p_chamber_a.values > 101325 + 2000)]
    assert df.index[np.argmax(df.p_valve_a.values > 101325 + 2000)] <= 2e-4  # the valve side sees it at once
    assert 0.94 < rise / (length / C_ADIABATIC) < 1.08


def test_short_line_has_no_delay():
    df = simulate("actuator", 0.005, 1e-4, {"line_a_length": 0.02, "line_b_length": 0.02,
                                         "line_a_segments": 2, "line_b_segments": 2}, {"u": 1.0}, ["p_chamber_a"])
    assert df.index[np.argmax(df.p_chamber_a.values > 101325 + 2000)] <= 3e-4


@pytest.mark.parametrize("name, value, allowed", [("line_a_model", 2, "[0, 1]"), ("line_b_model", -1, "[0, 1]"),
                                                   ("line_a_friction", 3, "[0, 2]")])
def test_bad_line_settings_refused_at_initialization(name, value, allowed):
    messages = []
    with pytest.raises(Exception):
        simulate_fmu(fmu("actuator"), stop_time=0.01, start_values={name: value},
                     logger=lambda *args: messages.append(args[-1].decode() if isinstance(args[-1], bytes) else str(args[-1])))
    text = " ".join(messages)
    assert f"{name} = {value}" in text and allowed in text, text


@pytest.mark.parametrize("line_model", [1, 0])
def test_expansion_wave_does_not_empty_a_node(line_model):
    """Issue 9: 10 m lines, line and chamber A at 10 bar against 1 bar, valve closed: the piston slams into its end
    stop and the expansion wave used to overdraw chamber B through the last face's inertial flow (p_b < 0 at 15 ms).
    The transported flow falls to 0 as its upstream node empties (line.c, transport_factor): every pressure stays
    positive."""
    df = simulate("actuator", 0.1, 1e-3, actuator({"p_initial_a": 1e6, "line_model": line_model}), {"u": 0.0},
                  ["p_chamber_b", "p_chamber_a", "p_valve_a", "p_valve_b", "x_piston"])
    assert df.x_piston.max() > 0.15  # the piston went to the end of the stroke
    for name in ("p_chamber_b", "p_chamber_a", "p_valve_a", "p_valve_b"):
        assert df[name].min() > 1e3, name
