"""The signals of the robot's controllers: the robot2dof contract's measured outputs they read, the reference
signals of their task (controllers.robot2dof.references.RobotReference, in the order of RobotInputs in
controllers/robot2dof/control.h after the measurements) and the block outputs (the four valve commands first)."""

from cosim.blocks import Port

__all__ = ["MEASURED", "REFERENCE", "OUTPUTS"]

MEASURED = (
    Port("y1", "m", "piston position of cylinder 1 (vertical) from mid-stroke"),
    Port("y2", "m", "piston position of cylinder 2 (horizontal) from mid-stroke"),
    Port("v1", "m/s", "piston velocity of cylinder 1"),
    Port("v2", "m/s", "piston velocity of cylinder 2"),
    Port("p_p1", "Pa", "pressure in chamber P1 (cylinder 1, cap side), abs"),
    Port("p_n1", "Pa", "pressure in chamber N1 (cylinder 1, rod side), abs"),
    Port("p_p2", "Pa", "pressure in chamber P2, abs"),
    Port("p_n2", "Pa", "pressure in chamber N2, abs"),
)
REFERENCE = (
    Port("x_cd", "m", "end-effector reference x"), Port("y_cd", "m", "end-effector reference y"),
    Port("vx_cd", "m/s", "d x_cd/dt"), Port("vy_cd", "m/s", "d y_cd/dt"),
    Port("ax_cd", "m/s2", "d2 x_cd/dt2"), Port("ay_cd", "m/s2", "d2 y_cd/dt2"),
    Port("jx_cd", "m/s3", "d3 x_cd/dt3"), Port("jy_cd", "m/s3", "d3 y_cd/dt3"),
    Port("K_pneu1_ref", "N/m", "pneumatic stiffness reference of cylinder 1"),
    Port("K_pneu2_ref", "N/m", "pneumatic stiffness reference of cylinder 2"),
    Port("dK_pneu1_ref", "N/(m.s)", "its rate"), Port("dK_pneu2_ref", "N/(m.s)", "its rate"),
    Port("K_clx", "N/m", "Cartesian closed-loop stiffness along x"),
    Port("K_cly", "N/m", "Cartesian closed-loop stiffness along y"),
    Port("B_cl1", "N.s/m", "closed-loop damping of joint 1"), Port("B_cl2", "N.s/m", "closed-loop damping of joint 2"),
)
OUTPUTS = (
    Port("u_p1", "1", "command of the valve of chamber P1"), Port("u_n1", "1", "command of the valve of chamber N1"),
    Port("u_p2", "1", "command of the valve of chamber P2"), Port("u_n2", "1", "command of the valve of chamber N2"),
    Port("K_pneu1", "N/m", "pneumatic stiffness of cylinder 1 (eq. 15)"),
    Port("K_pneu2", "N/m", "pneumatic stiffness of cylinder 2 (eq. 15)"),
    Port("y_d1", "m", "joint reference of cylinder 1"), Port("y_d2", "m", "joint reference of cylinder 2"),
)
