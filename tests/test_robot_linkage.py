"""The 2-DOF closed-chain mechanism (models/linkage2dof.c, Herzig et al. 2018 sections 2-3) against independent
references: finite differences of its own kinematics, Newton's law for the point payload in Cartesian
coordinates, conservation of energy with the four chambers as closed gas springs, and a hand-computed static
balance."""
import ctypes
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers.clib import library
from controllers.robot2dof.kinematics import Linkage

# Herzig et al. (2018) Table 3 with ../shared/papers/ERRATA.md (l1, l2 in m, gamma3 for "gamma5")
TABLE3 = dict(d3=0.644, d6=0.4775, gamma3=0.7401, k1=0.457, k2=0.25, stroke1=0.2, stroke2=0.4, mass=2.0,
              rod_mass1=0.0, rod_mass2=0.0, gravity=9.81)
S_P, S_N1, S_N2, P_ATM = 4.91e-4, 4.12e-4, 4.10e-4, 1e5  # Table 3, m2 and Pa


@pytest.fixture(scope="module")
def linkage():
    return Linkage(TABLE3)


def grid(n=5, inset=0.0):
    """Joint positions over the whole stroke (inset: fraction of each stroke kept away from the limits)."""
    h1, h2 = 0.1 * (1 - inset), 0.2 * (1 - inset)
    return [np.array([a, b]) for a in np.linspace(-h1, h1, n) for b in np.linspace(-h2, h2, n)]


def test_round_trip_inverse_forward(linkage):
    for q in grid():
        p = linkage.forward(q)
        assert linkage.inverse(*p) == pytest.approx(q, abs=1e-12)
        assert linkage.forward(linkage.inverse(*p)) == pytest.approx(p, abs=1e-12)


def test_paper_operating_point(linkage):
    """The section 7.2 pose (0.35, -0.005) m is inside the strokes, near the linearization point x_e of eq. 17
    (y1 = sqrt(d3^2 - d6^2) - k1, where cylinder 1 is normal to OB: theta5 = 0)."""
    q = linkage.inverse(0.35, -0.005)
    assert abs(q[0]) < 0.1 and abs(q[1]) < 0.2
    x_e = math.sqrt(0.644 ** 2 - 0.4775 ** 2) - 0.457
    assert abs(linkage.pose([x_e, 0.0]).theta5) < 1e-12
    assert q[0] == pytest.approx(x_e, abs=0.01)


def test_jacobian_matches_finite_differences(linkage):
    h = 1e-6  # central differences: truncation ~ h^2 |p'''| ~ 1e-11 m/m, rounding ~ eps |p| / h ~ 1e-10
    for q in grid():
        J = linkage.jacobian(q)
        fd = np.column_stack([(linkage.forward(q + e) - linkage.forward(q - e)) / (2 * h) for e in np.eye(2) * h])
        assert J == pytest.approx(fd, abs=1e-8)


def test_passive_joint_derivatives_and_eq7(linkage):
    h = 1e-5
    for q in grid():
        P = linkage.pose(q)
        e = np.array([h, 0.0])
        th = lambda x: linkage.pose(x).theta1  # noqa: E731
        d1 = (th(q + e) - th(q - e)) / (2 * h)
        d2 = (th(q + e) - 2 * th(q) + th(q - e)) / h ** 2  # error ~ h^2 |th''''| + eps/h^2 ~ 1e-6
        assert P.dtheta1 == pytest.approx(d1, rel=1e-8)
        assert P.ddtheta1 == pytest.approx(d2, rel=1e-4, abs=1e-5)
        # the arm of cylinder 1 about the pivot is d6 cos(theta5): dtheta1/dr4 = -1/(d6 cos theta5)
        assert P.dtheta1 == pytest.approx(-1 / (0.4775 * math.cos(P.theta5)), rel=1e-12)
        # eq. 7
        d3, d6, r4 = 0.644, 0.4775, P.r4
        assert math.cos(P.theta1 - 0.7401) == pytest.approx(
            math.sqrt(1 - ((r4 ** 2 - d3 ** 2 - d6 ** 2) / (2 * d3 * d6)) ** 2), rel=1e-12)
        assert math.cos(P.theta5) == pytest.approx(
            math.sqrt(1 - ((r4 ** 2 - d3 ** 2 + d6 ** 2) / (2 * r4 * d6)) ** 2), rel=1e-12)


def test_dynamics_is_newton_for_the_payload(linkage):
    """Lagrange in joint space (eq. 5) against Newton in the plane: M (J a + dJ/dt v) = J^-T f + F_ext - M g e_y.
    Massless links: the cylinder forces act on the payload as J^-T f (virtual work). Checks the inertia, the
    Coriolis factor (2, ERRATA), the centrifugal term and gravity at once."""
    rng = np.random.default_rng(1)
    M, g, h = 2.0, 9.81, 1e-6
    for q in grid(4, inset=0.05):
        v = rng.uniform(-1, 1, 2)
        f = rng.uniform(-200, 200, 2)
        F = rng.uniform(-50, 50, 2)
        a = linkage.accelerations(q, v, f, F)
        J = linkage.jacobian(q)
        Jdot_v = (linkage.jacobian(q + v * h) - linkage.jacobian(q - v * h)) @ v / (2 * h)
        newton = (np.linalg.solve(J.T, f) + F - np.array([0.0, M * g])) / M
        assert J @ a + Jdot_v == pytest.approx(newton, rel=1e-6, abs=1e-6)


def test_static_balance_by_hand(linkage):
    """At r4 = sqrt(d3^2 - d6^2) cylinder 1 is normal to OB (theta5 = 0) and its arm about the pivot is d6:
    theta1 = gamma3 + asin(d6/d3) = 1.575343 rad, x_c = r2 sin(theta1). Moments about O: f1 d6 = -M g x_c
    (cylinder 1 pulls: gravity would extend it); along the arm: f2 = -M g cos(theta1)."""
    d3, d6, M, g, r2 = 0.644, 0.4775, 2.0, 9.81, 0.35
    theta1 = 0.7401 + math.asin(d6 / d3)
    assert theta1 == pytest.approx(1.575343, abs=1e-6)
    q = np.array([math.sqrt(d3 ** 2 - d6 ** 2) - 0.457, r2 - 0.25])
    f = np.array([-M * g * r2 * math.sin(theta1) / d6, -M * g * math.cos(theta1)])
    assert f == pytest.approx([-14.3810, 0.08921], abs=1e-4)  # N, by hand
    assert linkage.accelerations(q, [0, 0], f) == pytest.approx([0, 0], abs=1e-12)
    # and 50 N up at O2: its tangential part 50 sin(theta1) is held by cylinder 1 through the lever r2/d6, its
    # radial part -50 cos(theta1) (the arm is 0.26 deg above horizontal) by cylinder 2
    extra = np.array([r2 * 50 * math.sin(theta1) / d6, 50 * math.cos(theta1)])
    assert linkage.accelerations(q, [0, 0], f + extra, (0.0, 50.0)) == pytest.approx([0, 0], abs=1e-12)


class _Chamber(ctypes.Structure):  # models/chamber.h ChamberParams
    _fields_ = [("heat", ctypes.c_int), ("polytropic_exponent", ctypes.c_double),
                ("heat_conductance", ctypes.c_double), ("wall_temperature", ctypes.c_double)]


def test_energy_is_conserved_with_closed_chambers(linkage):
    """No friction, valves closed, adiabatic chambers (models/chamber.c, wall exchange off): the payload's kinetic
    and potential energy, the internal energy p V / (gamma - 1) of the four chambers and the work of the
    atmosphere on the rods (p_atm (S_p - S_n) y per cylinder) add up to a constant."""
    lib = library()
    f = lib.chamber_derivatives
    f.restype = None
    pd = ctypes.POINTER(ctypes.c_double)
    f.argtypes = [ctypes.POINTER(_Chamber), pd, ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_double, pd]
    adiabatic = _Chamber(2, 1.4, 0.0, 293.15)
    dead, l = 5e-6, (0.2, 0.4)
    S_n = (S_N1, S_N2)
    x, dx = (ctypes.c_double * 2)(), (ctypes.c_double * 2)()

    def volumes(q, v):
        V, dV = [], []
        for i in range(2):
            V += [dead + S_P * (l[i] / 2 + q[i]), dead + S_n[i] * (l[i] / 2 - q[i])]
            dV += [S_P * v[i], -S_n[i] * v[i]]
        return V, dV

    def rhs(t, s):
        q, v, gas = s[0:2], s[2:4], s[4:].reshape(4, 2)
        V, dV = volumes(q, v)
        out = []
        for j in range(4):
            x[0], x[1] = gas[j]
            f(ctypes.byref(adiabatic), x, 0.0, 293.15, V[j], dV[j], dx)
            out += [dx[0], dx[1]]
        force = [gas[2 * i, 0] * S_P - gas[2 * i + 1, 0] * S_n[i] - P_ATM * (S_P - S_n[i]) for i in range(2)]
        return np.concatenate([v, linkage.accelerations(q, v, force), out])

    def energy(s):
        q, v, gas = s[0:2], s[2:4], s[4:].reshape(4, 2)
        V, _ = volumes(q, v)
        gas_energy = sum(gas[j, 0] * V[j] / 0.4 for j in range(4))
        atmosphere = sum(P_ATM * (S_P - S_n[i]) * q[i] for i in range(2))
        return linkage.energy(q, v) + gas_energy + atmosphere

    # unbalanced start: cylinder 1 lifts the arm, cylinder 2 extends; both oscillate inside their strokes
    s0 = np.array([-0.02, 0.1, 0.0, 0.0, 3e5, 293.15, 2e5, 293.15, 2.5e5, 293.15, 2e5, 293.15])
    sol = solve_ivp(rhs, (0.0, 1.0), s0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    assert sol.success
    ts = np.linspace(0, 1, 401)
    states = sol.sol(ts)
    assert np.all(np.abs(states[0]) < 0.1) and np.all(np.abs(states[1]) < 0.2)  # no end-stop contact
    kinetic = np.array([linkage.energy(s[0:2], s[2:4]) - linkage.energy(s[0:2], [0, 0]) for s in states.T])
    assert kinetic.max() > 1.0  # J: the test exchanges energy, it does not sit still
    E = np.array([energy(s) for s in states.T])
    # bound: the integrator's tolerance 1e-11 on energies of ~100 J, accumulated over ~10^4 steps
    assert np.max(np.abs(E - E[0])) < 1e-6 * kinetic.max()


def test_singular_geometry_is_refused():
    with pytest.raises(ValueError, match=r"linkage_k2 = 0\.21 m: the arm r2"):
        Linkage({**TABLE3, "k2": 0.21})  # r2 would reach 0.21 - 0.2 - 0.04 < 0 in the end-stop margin
    with pytest.raises(ValueError, match=r"linkage_k1 = 0\.2 m"):
        Linkage({**TABLE3, "k1": 0.2})  # r4 down to 0.08 m: below |d3 - d6|, the triangle goes flat
    link = Linkage(TABLE3)
    with pytest.raises(ValueError, match="outside the regular range"):
        link.pose([0.0, -0.26])  # r2 = -0.01 m
    with pytest.raises(ValueError, match="not reachable"):
        link.inverse(-0.3, 0.3)
