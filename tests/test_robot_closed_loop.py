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
