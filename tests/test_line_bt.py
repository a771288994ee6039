"""The default line against Bergh-Tijdeman (1965): a representative subset of issue 6's grid (the whole grid is
`python -m cosim freqresp --grid`, README), and a pressure step in the time domain."""
import math

import numpy as np
import pytest

from conftest import simulate
from cosim import bergh_tijdeman, line_grid

TARGETS = line_grid.TARGETS  # f1 2 %, g1 5 %, f2 3 %, low-frequency gain 3 % and phase 3 deg (issue 6)

# the grid's corners (where the study found the worst cases: the highest and lowest s^ = w R^2 / nu) and the
# project's own lines (4 mm, 2/5/10 m, the actuator's chamber size)
SUBSET = ([dict(diameter=D, length=L, pressure=p, end_volume=V, end_exponent=1.4)
           for D in (0.002, 0.006) for L in (1.0, 20.0) for p in (1e5, 6e5) for V in (0.0, 50e-6)]
          + [dict(diameter=0.004, length=L, pressure=3e5, end_volume=20e-6, end_exponent=k)
             for L in (2.0, 5.0, 10.0) for k in (1.0, 1.4)])


def _id(case):
    return (f"{case['diameter'] * 1e3:g}mm-{case['length']:g}m-{case['pressure'] / 1e5:g}bar-"
            f"{case['end_volume'] * 1e6:g}cm3-k{case['end_exponent']:g}")


@pytest.fixture(scope="module")
def results():
    return line_grid.run_grid(SUBSET, segments=20, line_model=1)


@pytest.mark.parametrize("index", range(len(SUBSET)), ids=[_id(c) for c in SUBSET])
def test_grid_case_meets_targets(results, index):
    row = results.iloc[index]
    for name, bound in TARGETS.items():
        value = row[name]
        assert not abs(value) > bound, f"{name} = {value:+.4g} outside +-{bound:g} ({_id(SUBSET[index])})"


def test_subset_has_clear_peaks_and_overdamped_cases(results):
    # the subset exercises both kinds of criteria
    assert results.clear_peak.sum() >= 10 and (~results.clear_peak).sum() >= 2


def test_the_steady_isothermal_model_misses_the_peak_targets():
    """The reason for issue 6: today's model peaks far above BT (4 mm / 10 m / 3 bar / 20 cm3)."""
    case = dict(diameter=0.004, length=10.0, pressure=3e5, end_volume=20e-6, end_exponent=1.4)
    row = line_grid.run_grid([case], segments=20, line_model=0).iloc[0]
    assert row.g1 > 0.3 and abs(row.f1) > 0.02


C_ADIABATIC = math.sqrt(1.4 * 287.05 * 293.15)
GAS = bergh_tijdeman.Gas(viscosity=1.81e-5, gas_constant=287.05)


def blocked_end_step(L, p0, dp, duration, step, **parameters):
    """A pressure step dp at one end of a line (4 mm) at p0, the other end blocked: the normalized blocked-end
    pressure of the line FMU and BT's step response (numerical inverse transform of pressure_ratio, end_volume 0).
    The line FMU imposes pressure at port b and takes a flow at port a, so the step enters at port b and port a is
    the blocked end (node 0 at x = 0): the tube of BT's blocked-end case seen from its other end."""
    df = simulate("line", duration, step, {"line_length": L, "p_initial": p0, "solver_tolerance": 1e-8, **parameters},
                  {"port_a.m_flow": 0.0, "port_b.p": lambda t: p0 + dp}, ["port_a.p"])
    t = df.index.values
    y = bergh_tijdeman.step_response(
        t, lambda f: bergh_tijdeman.pressure_ratio(f, L, 0.004, 0.0, p0, 293.15, gas=GAS), f_max=2e4 / L)
    return t, (df["port_a.p"].values - p0) / dp, y


@pytest.mark.parametrize("dp, friction", [(1e4, 2), (1e3, 0)])
def test_pressure_step_matches_bergh_tijdeman_step_response(dp, friction):
    """0.1 bar at one end of 10 m x 4 mm at 3 bar: RMS within 3 % of the step over the first 0.5 s (issue 6).
    BT is laminar theory; a 0.1 bar step drives the flow at the front to Re ~ 6500 (q ~ dp A / c), where the default
    friction law is turbulent and damps the waves more (RMS 8 % from BT, physically so): hence the laminar law
    (line_friction = 2) at 0.1 bar, and the default law at 0.01 bar, where the flow stays laminar (Re ~ 650)."""
    t, simulated, y = blocked_end_step(10.0, 3e5, dp, 0.5, 2e-4, line_friction=friction)
    assert np.ptp(y) > 1.5  # a real test: the blocked end overshoots towards 2
    rms = math.sqrt(np.mean((simulated - y) ** 2))
    assert rms < 0.03


@pytest.mark.parametrize("L, p0", [(2.0, 3e5), (10.0, 3e5), (20.0, 6e5)])
def test_step_arrives_at_l_over_c(L, p0):
    """The front reaches the blocked end after L / c (c adiabatic: the front is the high-frequency limit). Arrival:
    the first crossing of 25 % of the step (an eighth of the doubled front), within 3 % of L / c; by the same
    measure BT's own front arrives within 2 % of L / c in these cases (viscosity delays it; at 1 bar more)."""
    t, simulated, y = blocked_end_step(L, p0, 1e3, 1.5 * L / C_ADIABATIC, 1e-5 * L)
    assert t[np.argmax(y > 0.25)] == pytest.approx(L / C_ADIABATIC, rel=0.02)
    assert t[np.argmax(simulated > 0.25)] == pytest.approx(L / C_ADIABATIC, rel=0.03)
