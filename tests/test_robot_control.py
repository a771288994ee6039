"""The robot's controllers (controllers/robot2dof, Herzig et al. 2018 sections 4-6) against their design model, here
written again from the paper (eqs. 13, 18, 27 with the errata): the Lyapunov identity of eq. 56, the derivative of
eq. 44 against a finite difference, the gains of eqs. 63 and 67, the A-T transformation and the valve inversion
against the plant's own valve functions."""
import ctypes
import math

import numpy as np
import pytest

from controllers.clib import library as plant_library
from controllers.robot2dof.backstepping import BacksteppingController
from controllers.robot2dof.impedance import ImpedanceController
from controllers.robot2dof.kinematics import Linkage
from controllers.robot2dof.native import library, struct
from controllers.robot2dof.plant import robot_model
from controllers.robot2dof.tuning import joint_gains

K_POLY, RT = 1.2, 287.0 * 298.0  # the control model's k (ERRATA) and r T (Table 3)
M, G, D3, D6, K1, K2, L = 2.0, 9.81, 0.644, 0.4775, 0.457, 0.25, (0.2, 0.4)


def linkage():
    m, _ = robot_model({})
    return Linkage({n: getattr(m.linkage, n) for n, _ in m.linkage._fields_})


class Law:
    """One controller's C evaluate on a model; ``at(state, t)`` gives the outputs at a design-model state."""

    def __init__(self, kind="backstepping", plant=None, gains=None, reference=None):
        self.model, _ = robot_model(plant or {})
        self.kind = kind
        self.g = struct("BacksteppingGains" if kind == "backstepping" else "ImpedanceGains")()
        defaults = dict(C3=150, C4=200, Ki3=1500, C7=150, C8=200, Ki7=1500) if kind == "backstepping" else dict(
            force_gain=150, force_integral=1500, stiffness_gain=200, gravity_compensation=1, friction_compensation=1)
        for n, v in {**defaults, **(gains or {})}.items():
            getattr(self.g, n)[:] = v if isinstance(v, list) else [v]
        self.s = struct("BacksteppingState" if kind == "backstepping" else "ImpedanceState")()
        self.i, self.o = struct("RobotInputs")(), struct("RobotOutputs")()
        self.reference = reference or {}
        self.area_p, self.area_n = list(self.model.area_p), list(self.model.area_n)

    def ref(self, t):
        """A cubic Cartesian reference (its jerk constant, so eq. 22's derivatives are exact) and a linear K*."""
        r = self.reference
        p0, v0 = np.array(r.get("p", (0.35, -0.005))), np.array(r.get("v", (0.0, 0.0)))
        a0, j0 = np.array(r.get("a", (0.0, 0.0))), np.array(r.get("j", (0.0, 0.0)))
        K0, dK = np.array(r.get("K", (6000.0, 3000.0))), np.array(r.get("dK", (0.0, 0.0)))
        return (p0 + v0 * t + a0 * t * t / 2 + j0 * t ** 3 / 6, v0 + a0 * t + j0 * t * t / 2, a0 + j0 * t, j0,
                K0 + dK * t, dK)

    def at(self, x, t=0.0, integral=(0.0, 0.0), stiffness=(1500.0, 1500.0), damping=(250.0, 500.0)):
        """x = (y1, y2, v1, v2, p_p1, p_n1, p_p2, p_n2)."""
        p, v, a, j, K, dK = self.ref(t)
        i = self.i
        i.y[:], i.v[:], i.p[:] = x[0:2], x[2:4], x[4:8]
        i.position[:], i.velocity[:], i.acceleration[:], i.jerk[:] = p, v, a, j
        i.stiffness_pneu[:], i.stiffness_pneu_rate[:] = K, dK
        i.stiffness_cl[:], i.damping_cl[:] = stiffness, damping
        self.s.integral[:] = integral
        evaluate = getattr(library(), f"{self.kind}_evaluate")
        assert evaluate(ctypes.byref(self.model), ctypes.byref(self.g), ctypes.byref(self.s), ctypes.byref(i),
                        ctypes.byref(self.o)) == 0
        return self.o


WIDTH = 5e-3  # m/s, the plant's default cylinder<i>_smoothing_velocity, which the controllers' model takes


def friction(v, coulomb, viscous=50.0):
    return coulomb * math.tanh(v / WIDTH) + viscous * v


def design_model(x, q, area_p, area_n, coulomb=0.0):
    """dx/dt of the control model for chamber flows q (kg/s): eq. 13 per chamber (volumes S L(y)), eq. 27 for
    cylinder 2 (no gravity), eq. 18 with the Coriolis factor 2 for cylinder 1."""
    y1, y2, v1, v2 = x[0:4]
    P = x[4:8]
    r4, r2 = y1 + K1, y2 + K2
    theta1 = 0.7401 + math.asin((D3 ** 2 + D6 ** 2 - r4 ** 2) / (2 * D3 * D6))
    c5 = math.sqrt(1 - ((r4 ** 2 + D6 ** 2 - D3 ** 2) / (2 * r4 * D6)) ** 2)
    F = [P[2 * i] * area_p[i] - P[2 * i + 1] * area_n[i] for i in range(2)]
    F_ext = [1e5 * (area_p[i] - area_n[i]) for i in range(2)]
    m1 = M * r2 ** 2 / (D6 ** 2 * c5)
    a1 = (F[0] - F_ext[0] - friction(v1, coulomb) - 2 * M * r2 * v2 * v1 / (D6 ** 2 * c5)
          + M * G * r2 * math.sin(theta1) / (D6 * c5)) / m1
    a2 = (F[1] - F_ext[1] - friction(v2, coulomb)) / M
    dP = []
    for i, (y, v) in enumerate(((y1, v1), (y2, v2))):
        Lp, Ln = L[i] / 2 + y, L[i] / 2 - y
        dP += [K_POLY / (area_p[i] * Lp) * (RT * q[2 * i] - P[2 * i] * area_p[i] * v),
               K_POLY / (area_n[i] * Ln) * (RT * q[2 * i + 1] + P[2 * i + 1] * area_n[i] * v)]
    return np.array([v1, v2, a1, a2, *dP])


def states(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (np.array([*rng.uniform(-0.06, 0.06, 1), *rng.uniform(-0.12, 0.12, 1), *rng.uniform(-0.2, 0.2, 2),
                         *rng.uniform(2.5e5, 6e5, 4)]), rng.uniform(-0.05, 0.05, 2))


FIXED_GAINS = {"joint_gains": [120.0, 6.0, 90.0, 8.0]}  # C1, C2, C5, C6 held constant: eq. 56 assumes them so
MOVING = {"v": (0.02, -0.03), "a": (0.1, 0.2), "j": (-0.5, 0.8), "dK": (200.0, -150.0)}


def lyapunov(o, integral, gains):
    z = np.array(o.error[:])
    return 0.5 * z @ z + 0.5 * (gains.Ki7[0] * integral[0] ** 2 + gains.Ki3[0] * integral[1] ** 2)


@pytest.mark.parametrize("coulomb", [0.0, 15.0])
def test_lyapunov_derivative_is_minus_sum_of_gains_times_errors(coulomb):
    """eq. 56: dV/dt = -sum C_i z_i^2 along the control model, V = sum z_i^2/2 + Ki3 z3i^2/2 + Ki7 z7i^2/2 (unit
    weights, eq. 48 re-derived). dV/dt by a central difference in time along the model's flow (h = 1e-7 s: its
    truncation ~ h^2 d3V/dt3 stays near 1e-7 relative even at the knee of the smoothed Coulomb law (measured: it
    scales as h^2, 1e-3 at h = 1e-5 s), rounding ~1e-9). With Coulomb friction the law leaves
    the rate of its Coulomb term out of dF*/dt (backstepping.py), and the identity holds up to exactly that:
    -z3 F_c2' v2' - z7 F_c1' v1', F_c' = F_c/v_c sech^2(v/v_c)."""
    law = Law(plant={"cylinder_coulomb": coulomb}, gains=FIXED_GAINS, reference=MOVING)
    assert list(law.model.friction_velocity) == [WIDTH, WIDTH]
    C = [120.0, 6.0, 150.0, 200.0, 90.0, 8.0, 150.0, 200.0]
    h = 1e-7
    for x, integral in states(20, seed=int(coulomb)):
        o = law.at(x, 0.0, integral)
        z = np.array(o.error[:])
        q = list(o.mass_flow)
        dx = design_model(x, q, law.area_p, law.area_n, coulomb)
        dz_int = np.array([z[6], z[2]])
        V = [lyapunov(law.at(x + s * h * dx, s * h, integral + s * h * dz_int), integral + s * h * dz_int, law.g)
             for s in (-1, 1)]
        dV = (V[1] - V[0]) / (2 * h)
        expected = -float(np.dot(C, z * z))
        if coulomb:
            slope = lambda v: coulomb / WIDTH * (1 - math.tanh(v / WIDTH) ** 2)  # noqa: E731
            expected -= z[2] * slope(x[3]) * dx[3] + z[6] * slope(x[2]) * dx[2]
        assert dV == pytest.approx(expected, rel=1e-6, abs=1e-6 * abs(float(np.dot(C, z * z))))


def test_derivative_of_eq44_matches_a_finite_difference():
    """dF*_pneu1/dt (the law's replacement of Appendix A) and dF*_pneu2/dt against central differences of eqs. 44
    and 28 along the control model, with a moving reference and constant gains."""
    law = Law(plant={"cylinder_coulomb": 0.0}, gains=FIXED_GAINS, reference=MOVING)
    h = 1e-6
    for x, integral in states(20, seed=3):
        o = law.at(x, 0.0, integral)
        rate = list(o.force_ref_rate)
        dx = design_model(x, list(o.mass_flow), law.area_p, law.area_n)
        F = [list(law.at(x + s * h * dx, s * h, integral).force_ref) for s in (-1, 1)]
        fd = [(F[1][k] - F[0][k]) / (2 * h) for k in range(2)]
        assert rate == pytest.approx(fd, rel=1e-6, abs=1e-3)  # N/s; rates are 1e2..1e5 N/s here


def test_pressurizing_and_active_flows_follow_eqs_14_16():
    """The chamber flows the law asks for, put through eq. 13 (the design model's pressures) and eq. 15, give the
    rates of eq. 16 the law designed: dK_pneu/dt = dK*/dt - C4 z4 (eq. 38) and dF_pneu/dt = 2krT q_mA/l - K_pneu v."""
    law = Law(plant={"cylinder_coulomb": 0.0}, gains=FIXED_GAINS, reference=MOVING)
    h = 1e-7
    for x, integral in states(10, seed=5):
        o = law.at(x, 0.0, integral)
        q = list(o.mass_flow)
        dx = design_model(x, q, law.area_p, law.area_n)
        for i, (zK, gain) in enumerate(((7, 200.0), (3, 200.0))):
            def stiffness(state):
                y, Pp, Pn = state[i], state[4 + 2 * i], state[5 + 2 * i]
                return K_POLY * (Pp * law.area_p[i] / (L[i] / 2 + y) + Pn * law.area_n[i] / (L[i] / 2 - y))
            dK = (stiffness(x + h * dx) - stiffness(x - h * dx)) / (2 * h)
            assert dK == pytest.approx(MOVING["dK"][i] - gain * o.error[zK], rel=1e-5, abs=1e-2)
            force = lambda s: s[4 + 2 * i] * law.area_p[i] - s[5 + 2 * i] * law.area_n[i]  # noqa: E731
            dF = (force(x + h * dx) - force(x - h * dx)) / (2 * h)
            assert dF == pytest.approx(2 * K_POLY * RT * o.flow_active[i] / L[i] - o.stiffness[i] * x[2 + i], rel=1e-6)
            # and eq. 14 forward of the chamber flows gives back (q_mA, q_mT)
            Lp, Ln = L[i] / 2 + x[i], L[i] / 2 - x[i]
            qp, qn = q[2 * i], q[2 * i + 1]
            assert L[i] / 2 * (qp / Lp - qn / Ln) == pytest.approx(o.flow_active[i], rel=1e-12)
            assert L[i] / 2 * (qp / Lp + qn / Ln) == pytest.approx(o.flow_pressurizing[i], rel=1e-12)


def test_gains_from_stiffness_and_damping_eqs_60_to_64():
    for K, B, m in ((1500.0, 500.0, 2.0), (806.0, 250.0, 1.07), (3000.0, 1000.0, 2.0)):
        a, b, clipped = joint_gains(K, B, m)
        assert not clipped and a >= b > 0
        assert m * (a * b + 1) == pytest.approx(K, rel=1e-12)  # eq. 60
        assert m * (a + b) == pytest.approx(B, rel=1e-12)  # eq. 62
    a, b, clipped = joint_gains(1500.0, 50.0, 2.0)  # below 2 sqrt(m (K - m)) = 109.5 N s/m (eq. 64)
    assert clipped and a == pytest.approx(b) and m * (a + b) == pytest.approx(50.0)


def test_joint_stiffness_eq67_at_the_pose():
    """For K_x = K_y the columns of J are normal to each other (tangential and radial), so J^T K J is diagonal:
    K_cl2 = K and K_cl1 = K (r2 dtheta1/dr4)^2; for K_x != K_y the diagonal of J^T diag(K) J."""
    link, law = linkage(), Law()
    for x, _ in states(5, seed=7):
        P = link.pose(x[0:2])
        o = law.at(x, stiffness=(1500.0, 1500.0))
        assert list(o.stiffness_joint) == pytest.approx([1500.0 * (P.r2 * P.dtheta1) ** 2, 1500.0], rel=1e-12)
        assert (P.jacobian.T @ P.jacobian)[0, 1] == pytest.approx(0.0, abs=1e-12)
        o = law.at(x, stiffness=(1000.0, 3000.0))
        Kq = P.jacobian.T @ np.diag([1000.0, 3000.0]) @ P.jacobian
        assert list(o.stiffness_joint) == pytest.approx([Kq[0, 0], Kq[1, 1]], rel=1e-12)


def test_valve_inversion_gives_the_asked_flow_through_the_plant_valve():
    """robot_valve_command inverts the plant's own valve (models/valve.c valve_port_flows, port A, port B vented):
    the plant's flow at the command equals the flow asked for, inside the table's range; beyond, saturation."""
    law = Law()
    lib = plant_library()
    ma, mb = ctypes.c_double(), ctypes.c_double()
    table = law.model.valve
    for p in (1.3e5, 3e5, 5e5, 6.6e5):
        for q in np.linspace(-2e-3, 2e-3, 21):
            law.i.p[:] = [p] * 4
            law.i.y[:] = [0.0, 0.0]
            sat = ctypes.c_int()
            u = library().robot_valve_command(ctypes.byref(law.model), ctypes.c_double(q), ctypes.c_double(p),
                                              ctypes.byref(sat))
            lib.valve_port_flows(ctypes.byref(table), u, 7e5, 1e5, p, 1e5, 298.0, 298.0, 298.0, ctypes.byref(ma),
                                 ctypes.byref(mb))
            if sat.value:
                assert abs(u) == 1.0 and abs(ma.value) < abs(q)
            else:
                assert ma.value == pytest.approx(q, rel=1e-9, abs=1e-12)


def test_impedance_force_reference_is_jt_spring_damper_plus_gravity():
    """impedance.py: F_pneu,ref - F_pext - F_f = J^T (K (p_d - p) + D (dp_d - dp)) + G with D = J^-T diag(B) J^-1."""
    link = linkage()
    law = Law("impedance", plant={"cylinder_coulomb": 0.0}, reference={"v": (0.01, 0.02)})
    for x, _ in states(5, seed=9):
        o = law.at(x, stiffness=(1500.0, 2500.0), damping=(250.0, 500.0))
        P = link.pose(x[0:2])
        J = P.jacobian
        e = np.array([0.35, -0.005]) - P.position
        de = np.array([0.01, 0.02]) - J @ x[2:4]
        tau = J.T @ (np.diag([1500.0, 2500.0]) @ e) + np.diag([250.0, 500.0]) @ np.linalg.solve(J, de)
        gravity = link.forces(x[0:2], x[2:4])["gravity"]
        F_atm = np.array([1e5 * (law.area_p[i] - law.area_n[i]) for i in range(2)])
        expected = F_atm + tau + gravity + np.array([50.0 * x[2], 50.0 * x[3]])
        assert list(o.force_ref) == pytest.approx(list(expected), rel=1e-9)


def test_blocks_refuse_bad_gains_and_plant_data():
    with pytest.raises(ValueError, match=r"gain C3 = -1"):
        BacksteppingController({}, {"C3": -1.0})
    with pytest.raises(ValueError, match=r"gain nonsense is not a gain"):
        ImpedanceController({}, {"nonsense": 1.0})
    with pytest.raises(ValueError, match=r"plant parameter linkage_k2 = 0.21 m: the arm"):
        BacksteppingController({"linkage_k2": 0.21})
    with pytest.raises(ValueError, match=r"valve_n2_preset = 1 differs from valve_p1_preset = 2"):
        BacksteppingController({"valve_n2_preset": 1})
    with pytest.raises(ValueError, match=r"sample_time = 0.5 s is outside"):
        BacksteppingController({}, None, 0.5)
