"""The robot's closed loop and the disturbance study's measurement (Herzig et al. 2018, section 7.2).

    ctrl (backstepping | impedance, with its RobotReference) ── u_p1 .. u_n2 ──> plant (robot2dof FMU)
    load (cosim.disturbance.PlanarLoad) ─── F_ex, F_ey ──────────────────────────────────────> plant
    plant ── y1 y2 v1 v2 p_p1 .. p_n2 (measured) ──> ctrl

Block names are the prefixes of the trace's columns (``plant.y_c``, ``ctrl.u_p1``, ...). A controller built without
its reference is wired to a reference block ``ref`` instead.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd

from cosim.blocks import Block
from cosim.disturbance import PlanarLoad
from cosim.fmu_block import FMUBlock
from cosim.master import Master
from cosim.metrics import disturbance_metrics as _disturbance_metrics

from .ports import MEASURED, OUTPUTS
from .kinematics import Linkage
from .plant import PLANT_FMU, robot_model
from .references import RobotReference

__all__ = ["PLANT_OUTPUTS", "build_master", "run_loop", "disturbance_metrics", "rest_pressures", "tracking_metrics"]

PLANT_OUTPUTS = tuple(p.name for p in MEASURED) + ("x_c", "y_c", "vx_c", "vy_c")
COMMANDS = tuple(p.name for p in OUTPUTS[:4])


def build_master(plant: Mapping[str, Any], controller: Block, load: PlanarLoad, reference: RobotReference | None = None,
                 step: float = 1e-3, outputs=PLANT_OUTPUTS, record=(), fmu_path: Path = PLANT_FMU) -> Master:
    """The Master of the loop above (the caller runs and terminates it). ``plant``: FMU parameters (aliases of
    fmus/contracts/robot2dof_aliases.csv expanded); ``reference``: a reference block, for a controller that reads
    its reference as inputs; ``record``: controller variables to record (``error[2]``, ...)."""
    from cosim.aliases import expand

    fmu = FMUBlock("plant", fmu_path, parameters=expand("robot2dof", plant), inputs=[*COMMANDS, "F_ex", "F_ey"],
                   outputs=list(dict.fromkeys([*(p.name for p in MEASURED), *outputs])), step_size=step)
    m = Master()
    try:
        m.add(load, "load")
        m.add(controller, "ctrl")
        m.add(fmu, "plant")
        if reference is not None:
            m.add(reference, "ref")
            for n in reference.output_names:
                m.connect(f"ref.{n}", f"ctrl.{n}")
        for p in MEASURED:
            m.connect(f"plant.{p.name}", f"ctrl.{p.name}")
        for n in COMMANDS:
            m.connect(f"ctrl.{n}", f"plant.{n}")
        m.connect("load.F_ex", "plant.F_ex")
        m.connect("load.F_ey", "plant.F_ey")
        if record:
            m.record([f"ctrl.{n}" for n in record])
    except BaseException:
        m.terminate()
        fmu.terminate()
        raise
    return m


def run_loop(plant, controller, load, duration: float, step: float = 1e-3, **kw) -> pd.DataFrame:
    """Build, run for ``duration`` s and terminate; the trace (DataFrame indexed by time)."""
    m = build_master(plant, controller, load, step=step, **kw)
    try:
        return m.run(duration, step, progress=False)
    finally:
        m.terminate()


def disturbance_metrics(trace: pd.DataFrame, load: PlanarLoad) -> dict[str, float | None]:
    """cosim.metrics.disturbance_metrics of ``load`` on the end effector: stiffness_x = F_ex / dx_c, ... (N/m)."""
    force = dict(zip("xy", load.force))
    displaced = {a: trace[f"plant.{a}_c"].to_numpy(float) for a in "xy"}
    return _disturbance_metrics(trace.index.to_numpy(float), force, displaced, load.time)[0]


def rest_pressures(plant: Mapping[str, Any] | None, position: tuple[float, float], stiffness_pneu: tuple[float, float],
                   polytropic_exponent: float = 1.2) -> dict[str, float]:
    """Chamber pressures (Pa, as the FMU parameters p_initial_p1 .. p_initial_n2) that hold the robot at rest at the
    end-effector ``position`` against gravity with the pneumatic stiffnesses ``stiffness_pneu`` (N/m) of the
    control model: per cylinder, S_p P_p - S_n P_n = F_pext + G (eqs. 5, 8, 9 at rest) and
    k (S_p P_p / L_p + S_n P_n / L_n) = K_pneu (eq. 15), two linear equations. So a disturbance study starts from
    rest instead of from atmospheric chambers (whose settling the paper cuts off as "stabilization time").

    Raises ValueError when a pressure falls outside [p_atm, p_supply] (that stiffness is not reachable there)."""
    model, values = robot_model(plant, polytropic_exponent)
    names = [n for n, _ in model.linkage._fields_]
    link = Linkage({n: getattr(model.linkage, n) for n in names})
    q = link.inverse(*position)
    gravity = link.forces(q, (0.0, 0.0))["gravity"]
    out = {}
    for i, (p, n) in enumerate((("p1", "n1"), ("p2", "n2"))):
        l = (model.linkage.stroke1, model.linkage.stroke2)[i]
        Lp, Ln = 0.5 * l + q[i], 0.5 * l - q[i]
        force = model.p_atm[0] * (model.area_p[i] - model.area_n[i]) + gravity[i]
        b = (stiffness_pneu[i] / polytropic_exponent - force / Lp) / (1.0 / Lp + 1.0 / Ln)  # S_n P_n
        out[f"p_initial_{p}"], out[f"p_initial_{n}"] = float((force + b) / model.area_p[i]), float(b / model.area_n[i])
    for name, value in out.items():
        if not values["p_atm"] <= value <= values["p_supply"]:
            raise ValueError(f"{name} = {value:.4g} Pa for K_pneu = {list(stiffness_pneu)} N/m at {list(position)} m "
                             f"is outside [p_atm, p_supply] = [{values['p_atm']:g}, {values['p_supply']:g}] Pa")
    return out


def tracking_metrics(trace: pd.DataFrame, reference: RobotReference, window: tuple[float, float]) -> dict[str, float]:
    """RMS tracking errors over ``window`` (s): end-effector position (m) along x, y and in the plane, and the
    pneumatic stiffnesses (N/m) against the reference's K*_pneu (the controller's ``K_pneu1``/``K_pneu2`` outputs,
    eq. 15 of the control model)."""
    t = trace.index.to_numpy()
    s = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    ref = np.array([reference.values(float(x)) for x in t[s]])
    ex = trace["plant.x_c"].to_numpy()[s] - ref[:, 0]
    ey = trace["plant.y_c"].to_numpy()[s] - ref[:, 1]
    e1 = trace["ctrl.K_pneu1"].to_numpy()[s] - ref[:, 8]
    e2 = trace["ctrl.K_pneu2"].to_numpy()[s] - ref[:, 9]
    rms = lambda e: float(np.sqrt(np.mean(e * e)))  # noqa: E731
    return {"rms_x": rms(ex), "rms_y": rms(ey), "rms_position": rms(np.hypot(ex, ey)),
            "rms_stiffness_pneu1": rms(e1), "rms_stiffness_pneu2": rms(e2)}
