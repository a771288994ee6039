"""What the robot's controllers know of the plant, as the C control model (controllers/robot2dof/control.h).

A controller is built from plain data: ``plant`` is a dict of physical parameters named as the robot2dof FMU's
parameters (SI units); missing keys take the FMU's defaults, read from its model description (the one place they
are declared, fmus/robot2dof/config.h). Only what a rig's engineer knows goes in: the linkage, the payload, the
cylinders' areas and friction, supply, air and the valve table. The chambers' heat exchange, dead volumes and
the end stops are the plant's business; the control model is eq. 13 with ``polytropic_exponent`` k.
"""

from __future__ import annotations

import ctypes
import functools
import math
from pathlib import Path
from typing import Any, Mapping

from controllers.valve_table import VALVE_DIR, ValveTable
from cosim.aliases import expand

from .native import library, struct

__all__ = ["PLANT_FMU", "KNOWN", "plant_declaration", "robot_model"]

PLANT_FMU = Path(__file__).resolve().parents[2] / "fmus" / "build" / "robot2dof.fmu"

VALVES = ("valve_p1", "valve_n1", "valve_p2", "valve_n2")
KNOWN = ("linkage_d3", "linkage_d6", "linkage_gamma3", "linkage_k1", "linkage_k2", "payload_mass", "gravity",
         *(f"cylinder{i}_{k}" for i in (1, 2) for k in ("bore", "rod_diameter", "stroke", "piston_mass", "coulomb",
                                                        "viscous", "smoothing_velocity")),
         "p_supply", "p_atm", "T_air", *(f"{v}_{k}" for v in VALVES for k in ("preset", "laminar_ratio")))
"""Plant parameters the controllers read (the rest of the FMU's parameters, and its aliases, are accepted)."""

GAS_CONSTANT = 287.0
"""r of the control model, J/(kg K): Table 3 (the plant's is models/air.h's 287.05)."""

_PRESETS = {1: "enfield_lh05.csv", 2: "festo_mpye5_m5_010b.csv"}  # the FMU's valve_preset values


@functools.lru_cache(maxsize=None)
def plant_declaration(fmu_path: Path = PLANT_FMU) -> tuple[dict[str, tuple], frozenset]:
    """({name: (default, unit, low, high, description)} for KNOWN, every parameter name of the FMU)."""
    if not Path(fmu_path).exists():
        raise FileNotFoundError(f"{fmu_path} is missing: run `make fmus`")
    from fmpy import read_model_description

    variables = {v.name: v for v in read_model_description(str(fmu_path)).modelVariables}
    known = {}
    for name in KNOWN:
        v = variables[name]
        known[name] = (float(v.start), v.unit or "1", float(v.min), float(v.max), v.description or "")
    return known, frozenset(n for n, v in variables.items() if v.causality == "parameter")


def _values(plant: Mapping[str, Any] | None) -> dict[str, float]:
    declared, fmu_parameters = plant_declaration()
    plant = expand("robot2dof", plant or {})
    values = {}
    for name, (default, unit, lo, hi, _d) in declared.items():
        x = plant.pop(name, default)
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not (math.isfinite(x) and lo <= x <= hi):
            raise ValueError(f"plant parameter {name} = {x!r} {unit} is outside the valid range [{lo}, {hi}] {unit}")
        values[name] = float(x)
    unknown = sorted(k for k in plant if k not in fmu_parameters)
    if unknown:
        raise ValueError(f"unknown plant parameter(s) {unknown}; known: {sorted(declared)}")
    for key in ("preset", "laminar_ratio"):
        first = values[f"{VALVES[0]}_{key}"]
        for name in VALVES[1:]:
            if values[f"{name}_{key}"] != first:
                raise ValueError(f"plant parameter {name}_{key} = {values[f'{name}_{key}']:g} differs from "
                                 f"{VALVES[0]}_{key} = {first:g}: the controllers model the four valves alike")
    if int(values["valve_p1_preset"]) not in _PRESETS:
        raise ValueError(f"plant parameter valve_p1_preset = {values['valve_p1_preset']:g} is outside the valid range "
                         f"{sorted(_PRESETS)} (the controllers read the preset tables)")
    return values


def robot_model(plant: Mapping[str, Any] | None, polytropic_exponent: float = 1.2):
    """(RobotModel ctypes struct, validated plant values) for the C controllers.

    ``polytropic_exponent``: k of the control model (eq. 13); 1.2 matches the paper's initial stiffnesses 1091 and
    540 N/m with both chambers at 1 bar (../shared/papers/ERRATA.md). Raises ValueError naming the parameter."""
    v = _values(plant)
    table = ValveTable(VALVE_DIR / _PRESETS[int(v["valve_p1_preset"])], v["valve_p1_laminar_ratio"])
    Model = struct("RobotModel")
    m = Model()
    for name in ("d3", "d6", "gamma3", "k1", "k2"):
        setattr(m.linkage, name, v[f"linkage_{name}"])
    m.linkage.stroke1, m.linkage.stroke2 = v["cylinder1_stroke"], v["cylinder2_stroke"]
    m.linkage.mass, m.linkage.gravity = v["payload_mass"], v["gravity"]
    m.linkage.rod_mass1, m.linkage.rod_mass2 = v["cylinder1_piston_mass"], v["cylinder2_piston_mass"]
    ctypes.memmove(ctypes.byref(m.valve), ctypes.byref(table.c_table), ctypes.sizeof(m.valve))
    for i, n in enumerate(("1", "2")):
        bore, rod = v[f"cylinder{n}_bore"], v[f"cylinder{n}_rod_diameter"]
        m.area_p[i] = 0.25 * math.pi * bore ** 2
        m.area_n[i] = 0.25 * math.pi * (bore ** 2 - rod ** 2)
        m.coulomb[i], m.viscous[i] = v[f"cylinder{n}_coulomb"], v[f"cylinder{n}_viscous"]
        m.friction_velocity[i] = v[f"cylinder{n}_smoothing_velocity"]
    m.polytropic_exponent[0] = polytropic_exponent
    m.gas_constant[0], m.temperature[0] = GAS_CONSTANT, v["T_air"]
    m.p_supply[0], m.p_atm[0] = v["p_supply"], v["p_atm"]
    message = ctypes.create_string_buffer(512)
    if library().robot_model_check(ctypes.byref(m), message, 512):
        raise ValueError(f"plant parameter {message.value.decode()}")
    return m, v
