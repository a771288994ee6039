"""The robot's closed loops on the robot2dof FMU against Herzig et al. (2018), section 7.2 and Table 4: constant
reference (0.35, -0.005) m, K_pneu = (6000, 3000) N/m, B_cl = (250, 500) N s/m, one 50 N load per axis applied
from rest and held; the Cartesian closed-loop stiffness is the force over the steady displacement."""
import functools

import pytest

from controllers.robot2dof.backstepping import BacksteppingController
from controllers.robot2dof.impedance import ImpedanceController
from controllers.robot2dof.loop import disturbance_metrics, rest_pressures, run_loop
from controllers.robot2dof.references import RobotReference
from cosim.disturbance import PlanarLoad
from cosim.study_herzig import DIRECTIONS, PAPER_TABLE4

POSE, STIFFNESS_PNEU, DAMPING = (0.35, -0.005), (6000.0, 3000.0), (250.0, 500.0)
LOAD_TIME, DURATION = 1.0, 6.0  # s: from rest, then 5 s under the load (the slowest pole, ~3 1/s, has settled)
# Table 4, backstepping: {direction: {K_cl: (K_clxm, K_clym)}}, N/m; None where the paper reports no value
TABLE4 = {d: {K: tuple(axes.get(a, (None, None))[1] for a in "xy") for K, axes in PAPER_TABLE4["backstepping", d].items()}
          for d in DIRECTIONS}


@functools.lru_cache(maxsize=None)
def measured(kind: str, direction: str, stiffness: float, damping_scale: float = 1.0) -> dict:
    reference = RobotReference({"type": "constant", "x": POSE[0], "y": POSE[1]}, STIFFNESS_PNEU,
                               (stiffness, stiffness), tuple(damping_scale * b for b in DAMPING))
    controller = (BacksteppingController if kind == "backstepping" else ImpedanceController)(
        {}, None, 1e-3, reference)
    angle, magnitude = DIRECTIONS[direction]
    load = PlanarLoad(magnitude, angle, LOAD_TIME)
    trace = run_loop(rest_pressures({}, POSE, STIFFNESS_PNEU), controller, load, DURATION)
    return disturbance_metrics(trace, load)


@pytest.mark.parametrize("direction", DIRECTIONS)
@pytest.mark.parametrize("stiffness", [1500, 2250, 3000])
def test_backstepping_reproduces_table4_within_2_percent(direction, stiffness):
    """The requirement of issue 12. Table 4's own numbers carry up to 1 % of rounding (the left loads' 33 / 22 /
    16.6 mm), and the diagonal's -9 % in y is the geometry: under (-50, +50) N the arm turns ~0.1 rad, so the
    left load gains a tangential part, which eq. 67 (not conservative) does not know."""
    m = measured("backstepping", direction, stiffness)
    paper = TABLE4[direction][stiffness]
    for axis, value in zip("xy", paper):
        if value is not None:
            assert m[f"stiffness_{axis}"] == pytest.approx(value, rel=0.02), (axis, m)
    assert abs(m["steady_x"]) < 2e-4 and abs(m["steady_y"]) < 2e-4  # m: held until steady


@pytest.mark.parametrize("direction", DIRECTIONS)
def test_doubling_the_damping_leaves_the_stiffness(direction):
    """Eqs. 60/62: K_cl depends on C_a C_b, B_cl on C_a + C_b; doubling B_cl changes K_cl by < 1 % (issue 12)."""
    base, doubled = measured("backstepping", direction, 1500), measured("backstepping", direction, 1500, 2.0)
    for axis in "xy":
        if base[f"stiffness_{axis}"] is not None:
            assert doubled[f"stiffness_{axis}"] == pytest.approx(base[f"stiffness_{axis}"], rel=0.01)


def test_impedance_stiffness_is_the_set_one_in_every_direction():
    """impedance.py: J^T K (p_d - p) at the loaded pose with exact gravity compensation makes the displacement
    K^-1 F: within 1 % along every direction, also the diagonal where the backstepping controller is 9 % soft
    in y."""
    for direction in DIRECTIONS:
        m = measured("impedance", direction, 1500)
        for axis in "xy":
            if m[f"stiffness_{axis}"] is not None:
                assert m[f"stiffness_{axis}"] == pytest.approx(1500, rel=0.01), (direction, axis, m)


@pytest.mark.parametrize("gravity_joint2", [0.0, 1.0])
def test_the_joint2_gravity_is_what_the_papers_law_leaves(gravity_joint2):
    """Eq. 27 models cylinder 2 without gravity, but G2 = -M g cos(theta1) loads joint 2 (-1.95 N at (0.3, -0.03)
    m). Moving at a constant 4 mm/s along x there, the paper's law holds joint 2 off by -G2/K_cl2 (eq. 61's static
    balance, K_cl2 = 2000 N/m by eq. 67 here); with the option gravity_joint2 the offset goes (below 2 % of it:
    what remains is the left-out rate of G2 and the friction smoothing)."""
    from controllers.robot2dof.kinematics import Linkage
    from controllers.robot2dof.plant import robot_model

    pose, stiffness_pneu = (0.3, -0.03), (4000.0, 2000.0)
    position = {"type": "wave", "x0": pose[0], "rate": 0.004, "y0": pose[1], "amplitude": 0.0, "wavenumber": 1.0}
    reference = RobotReference(position, stiffness_pneu, (2000.0, 2000.0), (300.0, 400.0))
    controller = BacksteppingController({}, {"gravity_joint2": gravity_joint2}, 1e-3, reference)
    plant = {"x_c_initial": pose[0], "y_c_initial": pose[1], **rest_pressures({}, pose, stiffness_pneu)}
    trace = run_loop(plant, controller, PlanarLoad(0.0), 3.0, record=("error[0]", "stiffness_joint[1]"))
    late = trace.index > 2.0
    z1, K2 = trace["ctrl.error[0]"][late].mean(), trace["ctrl.stiffness_joint[1]"][late].mean()
    model, _ = robot_model({}, 1.2)
    link = Linkage({n: getattr(model.linkage, n) for n, _ in model.linkage._fields_})
    q = link.inverse(pose[0] + 0.004 * 2.5, pose[1])  # the mean pose of the window
    expected = -link.forces(q, (0.0, 0.0))["gravity"][1] / K2
    assert expected == pytest.approx(0.95e-3, rel=0.05)  # m: the hand number above
    if gravity_joint2:
        assert abs(z1) < 0.02 * expected
    else:
        assert z1 == pytest.approx(expected, rel=0.05)
