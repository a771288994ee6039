"""The line's stiff operator as the co-simulation solver uses it (models/line.c, fmus/fmi/solver.c): the inlet
node's coupling, the factored solve, and the solver's convergence to a tight-tolerance reference."""
import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import fmu
from line_c import Line

def sloshing_state(line, seed=0):
    """A non-uniform state: pressures, flows, thermal modes and filtered flows all away from rest."""
    rng = np.random.default_rng(seed)
    x = line.initial(3e5)
    n = line.p.segments
    x[:n] *= 1 + 0.05 * rng.standard_normal(n)
    x[n:] = 1e-4 * rng.standard_normal(x.size - n)
    x[2 * n:2 * n + 4 * n] *= 1e3  # thermal modes in K: +-0.1 K
    return x


def test_inlet_coupling_is_the_valve_side_jacobian():
    """With an inlet flow m_a(p_a) = m0 - G (p_a - p0), d(dM_0/dt)/dM_0 at fixed temperature is -G R T_0 / V_0, the
    operator's inlet entry; L stays zero on every other mass."""
    line, G = Line(segments=12), 2e-8  # kg/(s Pa): an LH-05-sized orifice near its laminar range
    x = sloshing_state(line)
    op = line.operator(x, p_b=3e5, inlet_conductance=G)
    e0 = np.zeros(line.n)
    e0[0] = 1.0
    L00 = line.apply(op, e0)[0]

    p0 = 3e5

    def dM0(x):
        _, out = line.derivatives(x, p_b=3e5)
        dx, _ = line.derivatives(x, m_flow_a=-G * (out.p_a - p0), p_b=3e5)
        return dx[0]

    dm = 1e-7 * x[0]
    fd = (dM0(x + dm * e0) - dM0(x - dm * e0)) / (2 * dm)
    # the inlet entry is the valve part only; the line's own d(dM_0)/dM_0 is 0 (the flows are states)
    assert L00 == pytest.approx(fd, rel=1e-6)
    assert L00 < 0
    n = line.p.segments
    for i in range(1, n):
        e = np.zeros(line.n)
        e[i] = 1.0
        assert np.all(line.apply(op, e)[:n] == 0.0)


@pytest.mark.parametrize("line_model", [0, 1])
def test_factored_solve_inverts_i_minus_g_l(line_model):
    """solve(g, (I - g L) v) = v to rounding, for several right-hand sides with one g (the factors are kept),
    then another g, then the first again (the kept factors must follow g), and after a new freeze."""
    line = Line(segments=16, model=line_model)
    x = sloshing_state(line, 1)
    rng = np.random.default_rng(2)
    op = line.operator(x, p_b=3e5, inlet_conductance=3e-8)
    for g in (1e-3, 1e-3, 2.5e-4, 1e-3):
        for _ in range(2):
            v = rng.standard_normal(line.n)
            r = v - g * line.apply(op, v)
            assert np.allclose(line.solve(op, g, r), v, rtol=1e-12, atol=1e-12 * np.abs(v).max())
    op2 = line.operator(sloshing_state(line, 3), p_b=2e5)
    v = rng.standard_normal(line.n)
    assert np.allclose(line.solve(op2, 1e-3, v - 1e-3 * line.apply(op2, v)), v, rtol=1e-12, atol=1e-12)


def run_actuator(tolerance):
    """0.3 s of the default actuator (10 m, line_model 1, default N) from vented lines, valve at u = 0.4: the
    filling transient drives every line mode."""
    names = ["p_valve_a", "p_chamber_a", "p_chamber_b", "x_piston"]
    r = simulate_fmu(fmu("actuator"), fmi_type="CoSimulation", stop_time=0.3, output_interval=1e-3, output=names,
                     start_values={"u": 0.4, "solver_tolerance": tolerance})
    return {n: r[n] for n in names}


def test_solver_converges_to_a_tight_tolerance_reference():
    """The error at tolerance tol against a 1e-10 reference, per output, relative to the output's largest value.

    Requirement: the relative tolerance means what it says on the outputs, |y - y_ref| <= tol max |y_ref|. It is
    what the error control aims at: every accepted step keeps the weighted RMS of its error estimate <= 1 with
    weights tol (|x| + nominal), and the line is dissipative, so the local errors do not grow (the estimate is
    that of the 2nd-order embedded solution; the 3rd-order one that is kept errs less, which leaves room for the
    errors of several steps adding up). And the error must fall with the tolerance, at least 10x for 100x: a solver
    that ignored its tolerance in part of the state (e.g. the stiff one), or a method of the wrong order, would
    not. (Measured at this writing: 0.1-0.3 tol on p_valve_a, less elsewhere; 33x from 1e-5 to 1e-7.)"""
    ref = run_actuator(1e-10)
    errors = {}
    for tol in (1e-5, 1e-7):
        out = run_actuator(tol)
        errors[tol] = {n: np.max(np.abs(out[n] - ref[n])) / np.max(np.abs(ref[n])) for n in ref}
        for n, e in errors[tol].items():
            assert e < tol, (tol, n, e)
    for n in ref:
        assert errors[1e-7][n] < errors[1e-5][n] / 10, (n, errors[1e-5][n], errors[1e-7][n])
