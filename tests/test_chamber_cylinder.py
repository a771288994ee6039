"""Chamber thermodynamics (the C function, integrated here) and the cylinder's force balance and stops."""
import ctypes
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import simulate
from controllers import clib
from test_line import SEALED


@pytest.fixture(scope="module")
def chamber():
    f = clib.library().chamber_derivatives

    def compress(heat, exponent=1.2, conductance=0.0, V0=1e-4, rate=0.6):
        """Close the chamber and shrink it: V(t) = V0 (1 - rate t). Returns t, p, T, V."""
        params = clib.CChamberParams(heat=heat, polytropic_exponent=exponent, heat_conductance=conductance,
                                     wall_temperature=293.15)
        x, dx = (ctypes.c_double * 2)(), (ctypes.c_double * 2)()

        def rhs(t, y):
            x[0], x[1] = y
            f(ctypes.byref(params), x, 0.0, 293.15, V0 * (1 - rate * t), -V0 * rate, dx)
            return [dx[0], dx[1]]

        sol = solve_ivp(rhs, (0, 1), [1e5, 293.15], rtol=1e-11, atol=[1e-6, 1e-9], t_eval=np.linspace(0, 1, 11))
        return sol.t, sol.y[0], sol.y[1], V0 * (1 - rate * sol.t)

    return compress


def test_isothermal_compression_keeps_pv(chamber):
    t, p, T, V = chamber(0)
    assert p[-1] / p[0] == pytest.approx(1 / 0.4, rel=1e-6)  # actually compressed 2.5x
    assert np.max(np.abs(p * V / (p[0] * V[0]) - 1)) < 1e-8


def test_adiabatic_compression_keeps_pv_gamma(chamber):
    t, p, T, V = chamber(2, conductance=0.0)
    assert np.max(np.abs(p * V ** 1.4 / (p[0] * V[0] ** 1.4) - 1)) < 1e-8
    assert np.max(np.abs(T * V ** 0.4 / (T[0] * V[0] ** 0.4) - 1)) < 1e-8  # ideal gas, closed: T V^(gamma-1)


def test_polytropic_compression_keeps_pv_n(chamber):
    t, p, T, V = chamber(1, exponent=1.2)
    assert np.max(np.abs(p * V ** 1.2 / (p[0] * V[0] ** 1.2) - 1)) < 1e-8


def test_polytropic_compression_heats_as_t_v_n_minus_1_and_keeps_the_mass(chamber):
    """A closed polytropic process: p V^n and T V^(n-1) constant, so the mass p V / (R T) is too."""
    t, p, T, V = chamber(1, exponent=1.2)
    assert T[-1] / T[0] == pytest.approx(0.4 ** -0.2, rel=1e-8)  # compressed 2.5x: actually heated
    assert np.max(np.abs(T * V ** 0.2 / (T[0] * V[0] ** 0.2) - 1)) < 1e-8
    assert np.max(np.abs(p * V / T / (p[0] * V[0] / T[0]) - 1)) < 1e-8


def test_wall_exchange_cools_toward_the_wall(chamber):
    _, _, T_adiabatic, _ = chamber(2, conductance=0.0)
    _, _, T_cooled, _ = chamber(2, conductance=0.5)
    assert 293.15 < T_cooled[-1] < T_adiabatic[-1]


@pytest.mark.parametrize("heat_model", [0, 1, 2])
def test_sealed_actuator_conserves_air_mass_with_every_heat_model(heat_model):
    """Valve closed without leakage, unequal pressures: waves run, the piston moves, the chambers compress and
    expand (and, with model 2, exchange heat with the wall); the air mass stays. Bound 1e-9: the solver's
    relative tolerance 1e-10 here; the mass balance itself is exact (issue 9: polytropic drifted 8e-4)."""
    df = simulate("actuator", 1.0, 1e-3, {**SEALED, "p_initial_a": 4e5, "p_initial_b": 1.2e5, "solver_tolerance": 1e-10,
                                          "chamber_a_heat_model": heat_model, "chamber_b_heat_model": heat_model},
                  {"u": 0.0}, ["air_mass", "x_piston", "T_chamber_a"])
    assert np.ptp(df.x_piston) > 0.01
    if heat_model:
        assert np.ptp(df.T_chamber_a) > 1.0  # the chambers' temperature moves: the mass is not pV/(R T_air)
    assert np.max(np.abs(df.air_mass / df.air_mass.iloc[0] - 1)) < 1e-9


def test_static_balance_against_the_spring():
    """Sealed valve, unequal pressures: the piston settles where the spring carries
    F_load = p_a A_a - p_b A_b - p_atm A_rod."""
    bore, rod, p_atm = 0.024, 0.00635, 101325.0
    A_a = math.pi * bore ** 2 / 4
    A_rod = math.pi * rod ** 2 / 4
    df = simulate("actuator", 3.0, 1e-3, {**SEALED, "p_initial_a": 2.0e5, "p_initial_b": 1.5e5, "env_damping": 100.0},
                  {"u": 0.0}, ["p_chamber_a", "p_chamber_b", "F_load", "v_piston"])
    end = df.iloc[-1]
    assert abs(end.v_piston) < 1e-5
    balance = end.p_chamber_a * A_a - end.p_chamber_b * (A_a - A_rod) - p_atm * A_rod
    assert end.F_load == pytest.approx(balance, rel=1e-3)
    assert end.F_load > 5.0


def test_end_stops_keep_the_piston_inside_the_stroke():
    df = simulate("actuator", 1.5, 1e-3, {"line_a_length": 2.0, "line_b_length": 2.0, "env_stiffness": 0.0}, {"u": 1.0}, ["x_piston"])
    assert df.x_piston.iloc[-1] == pytest.approx(0.16, abs=1e-3)
    assert df.x_piston.max() < 0.16 + 2e-3  # impact at ~1.7 m/s into a 1e6 N/m stop: ~1.3 mm
    df = simulate("actuator", 1.5, 1e-3, {"line_a_length": 2.0, "line_b_length": 2.0, "env_stiffness": 0.0},
                  {"u": -1.0}, ["x_piston"])
    assert df.x_piston.min() > -2e-3 and df.x_piston.iloc[-1] == pytest.approx(0.0, abs=1e-3)


@pytest.mark.parametrize("force, moves", [(0.25, False), (0.6, True)])
def test_lugre_sticks_below_breakaway(force, moves):
    """LuGre: a steady force below the 0.3 N breakaway gives only bristle deflection; above it the piston slides."""
    A_a = math.pi * 0.024 ** 2 / 4
    A_b = A_a - math.pi * 0.00635 ** 2 / 4
    p_b = 1e5
    p_a = (force + p_b * A_b + 101325.0 * (A_a - A_b)) / A_a
    df = simulate("cylinder", 0.5, 1e-3, {"cylinder_friction_model": 2, "env_stiffness": 0.0, "cylinder_viscous": 0.0},
                  {"port_a.p": p_a, "port_b.p": p_b}, ["flange.s"])
    travel = df["flange.s"].iloc[-1] - 0.08
    assert (travel > 1e-3) == moves
    assert travel < 1e-4 or moves


def test_lugre_without_friction_slides_freely():
    """Coulomb = stiction = 0: LuGre has nothing to hold with; it must move as the frictionless model does."""
    common = {"env_stiffness": 0.0, "cylinder_viscous": 0.0, "cylinder_coulomb": 0.0, "cylinder_stiction": 0.0}
    inputs = {"port_a.p": 1.5e5, "port_b.p": 1.5e5}
    free = simulate("cylinder", 0.2, 1e-3, {**common, "cylinder_friction_model": 0}, inputs, ["flange.s"])
    lugre = simulate("cylinder", 0.2, 1e-3, {**common, "cylinder_friction_model": 2}, inputs, ["flange.s"])
    assert free["flange.s"].iloc[-1] - 0.08 > 5e-3
    assert lugre["flange.s"].iloc[-1] == pytest.approx(free["flange.s"].iloc[-1], rel=1e-6)


def test_cylinder_drives_the_spring_mass_damper_load():
    """Frictionless cylinder, constant pressures: the rod and its load (models/load.c) follow the damped
    oscillation of (m_piston + m) x'' = F - k (x - x_rest) - c x' from rest at x_rest, F the area balance."""
    bore, rod, p_atm, p_a, p_b = 0.024, 0.00635, 101325.0, 2e5, 1e5
    A_a, A_rod = math.pi * bore ** 2 / 4, math.pi * rod ** 2 / 4
    F = p_a * A_a - p_b * (A_a - A_rod) - p_atm * A_rod
    m, k, c, rest = 0.08 + 0.5, 1000.0, 10.0, 0.08  # piston + env mass, env spring and damper (defaults)
    frictionless = {"cylinder_viscous": 0.0, "cylinder_coulomb": 0.0, "cylinder_stiction": 0.0,
                    "solver_tolerance": 1e-10}
    df = simulate("cylinder", 0.5, 1e-3, frictionless, {"port_a.p": p_a, "port_b.p": p_b}, ["flange.s", "F_load"])
    t = df.index.values
    wn, zeta = math.sqrt(k / m), c / (2 * math.sqrt(k * m))
    wd = wn * math.sqrt(1 - zeta ** 2)
    x = rest + F / k * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t)))
    assert df["flange.s"].max() < 0.16  # no end-stop contact on the way
    # rtol 1e-10 per step over 500 steps: the global error stays far below 1e-7 of the 4.5 cm amplitude
    assert np.max(np.abs(df["flange.s"].values - x)) < 1e-7 * F / k
    assert np.allclose(df["F_load"].values, k * (df["flange.s"].values - rest), rtol=1e-12, atol=0)


def test_chamber_volumes_beyond_a_stop_never_fall_below_half_the_dead_volume():
    """Issue 9: the stop's compliance is the bumper's, not the chamber's. Beyond an end the gas position is
    end + b tanh(overrun / b), b = V_dead / (2 A) (models/cylinder.c): V(s) and dV/dt continuous at the ends (a kink
    let the integrator's error through), the volume follows the piston for a sub-mm deflection and tends to half
    the dead volume, never below, however far the stop deflects."""
    lib = clib.library()
    params = clib.CCylinderParams(bore=0.024, rod_diameter=0.00635, stroke=0.16, dead_volume_a=2e-6,
                                  dead_volume_b=3e-6)
    out, message = clib.CCylinderOutputs(), ctypes.create_string_buffer(256)

    def at(s, v=1.0):
        assert lib.cylinder_geometry(ctypes.byref(params), s, v, ctypes.byref(out), message, 256) == 0
        return np.array([out.volume_a, out.volume_b, out.dvolume_a, out.dvolume_b])

    inside = at(0.08)
    assert inside == pytest.approx([2e-6 + out.area_a * 0.08, 3e-6 + out.area_b * 0.08, out.area_a, -out.area_b])
    for end in (0.0, 0.16):
        eps = 1e-9
        assert at(end + eps) == pytest.approx(at(end - eps), rel=1e-6)  # continuous volumes and rates
    b = 3e-6 / (2 * out.area_b)
    for over in (3e-4, 5e-3, 0.1):
        V_b = at(0.16 + over)[1]
        assert V_b == pytest.approx(3e-6 - out.area_b * b * math.tanh(over / b), rel=1e-12)
        assert V_b > 1.5e-6 * (1 - 1e-12)
    assert 3e-6 - at(0.16 + 3e-4)[1] == pytest.approx(out.area_b * 3e-4, rel=0.01)  # follows a sub-mm deflection
    assert at(0.16 + 0.1)[1] == pytest.approx(1.5e-6, rel=1e-9)
    assert at(-0.1)[0] == pytest.approx(1e-6, rel=1e-9)


@pytest.mark.parametrize("p_initial_a", [1.9e6, 1e6])
def test_a_hard_impact_into_the_stop_simulates(p_initial_a):
    """Issue 9: a 19 bar chamber against 1 bar through 10 m lines, valve closed, used to die at 12.8 ms: the piston
    hit the stop at ~10 m/s, overran it by 4.8 mm and squeezed chamber B's gas volume to 0. Every legal start must
    simulate: every pressure stays positive, and the overrun lies between the static deflection under the largest
    pneumatic force (p_initial_a A_a / k) and the undamped energy bound 1/2 k x^2 = 1/2 m v^2 + F x."""
    params = {"p_initial_a": p_initial_a, "line_a_length": 10.0, "line_b_length": 10.0}
    df = simulate("actuator", 0.1, 1e-4, params, {"u": 0.0},
                  ["p_chamber_a", "p_chamber_b", "p_valve_a", "p_valve_b", "x_piston", "v_piston"])
    for name in ("p_chamber_a", "p_chamber_b", "p_valve_a", "p_valve_b"):
        assert df[name].min() > 1e3, name
    k, stroke, mass = 1e6, 0.16, 0.08 + 0.5  # stop stiffness, stroke, piston + environment (the defaults)
    force = p_initial_a * math.pi / 4 * 0.024 ** 2
    v_impact = df.v_piston[df.x_piston > stroke].iloc[0]
    overrun = df.x_piston.max() - stroke
    bound = (force + math.sqrt(force ** 2 + k * mass * v_impact ** 2)) / k
    assert 0.5 * force / k < overrun < bound, (overrun, force / k, bound)
