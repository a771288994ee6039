"""Plant data, validation and gain checks shared by the force controllers.

A controller is built from plain data: ``plant`` is a dict of physical parameters named as the plant FMU's
parameters (SI units, see fmus/fmi/components.h); missing keys take the FMU's defaults.  Only the data a rig's
engineer knows go in: geometry, supply, air, lines, the moving mass and the damping ahead of the load cell.

Lines are per side (the observer is per side anyway): ``line_a_length``, ``line_b_length``, ``line_a_diameter``,
``line_b_diameter`` (line A joins valve port A to chamber A).  The plant's aliases (fmus/contracts/
actuator_aliases.csv: ``line_length``, ``line_diameter``, ``piston_mass``, ...) are expanded by the scenarios' rule
(cosim.aliases): an alias sets each of its targets that is not given a value of its own.

This module imports nothing of the controllers (controllers.tuning and the controller classes import it).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from cosim.aliases import aliases, expand
from cosim.blocks import Port

from .clib import AIR_GAS_CONSTANT, CylinderGeometry
from .valve_table import DEFAULT_TABLE_PATH, VALVE_DIR, ValveTable

__all__ = ["KNOWN", "MODEL", "GAS_CONSTANT", "SHARED_OPTIONS_OFF", "ACTUATOR_INPUTS", "Plant", "plant_declaration", "plant_from_dict",
           "check_sample_time", "check_gain", "GainSpec"]

GAS_CONSTANT = AIR_GAS_CONSTANT
"""Specific gas constant of dry air, J/(kg K) (models/air.h, through fmus/build/layout.json)."""

# The plant parameters a controller knows. Defaults, units, ranges and descriptions are read from the plant FMU's
# model description, the one place they are declared (fmus/fmi/components.h).
KNOWN = ("line_a_length", "line_b_length", "line_a_diameter", "line_b_diameter", "p_supply", "p_atm", "T_air",
         "air_viscosity", "cylinder_bore", "cylinder_rod_diameter", "cylinder_stroke", "cylinder_dead_volume_a",
         "cylinder_dead_volume_b", "cylinder_piston_mass", "env_mass", "cylinder_viscous", "env_damping",
         "valve_laminar_ratio", "line_a_friction", "line_b_friction")
MODEL = "actuator"
"""The plant contract (modelName of the FMU) whose aliases the plant data follow."""
PLANT_FMU = Path(__file__).resolve().parents[1] / "fmus" / "build" / "actuator.fmu"

SHARED_OPTIONS_OFF = {"reference_rate_limit": 0.0, "prefilter_hz": 0.0, "preview_s": 0.0, "prediction_s": 0.0,
                      "feedforward_scale": 1.0, "env_stiffness": 0.0, "volume_scale": 1.0, "integral_band": 0.0}
"""The options both controllers add to the paper's laws (controllers/native/shaping.h) at the values that switch
them off."""

ACTUATOR_INPUTS = ("F_ref", "p_valve_a", "p_valve_b", "x_piston", "F_load")
"""What every actuator force controller reads, in this order: the reference and the rig's four sensors (the
order of controllers/native/controller.h CTRL_ACTUATOR_INPUTS)."""


@functools.lru_cache(maxsize=None)
def plant_declaration(fmu_path: Path = PLANT_FMU) -> tuple[dict[str, tuple], frozenset]:
    """({name: (default, unit, low, high, description)} for KNOWN, every parameter name of the plant FMU and its
    aliases)."""
    if not Path(fmu_path).exists():
        raise FileNotFoundError(f"{fmu_path} is missing: run `make fmus`")
    from fmpy import read_model_description

    variables = {v.name: v for v in read_model_description(str(fmu_path)).modelVariables}
    known = {}
    for name in KNOWN:
        v = variables[name]
        known[name] = (float(v.start), "1" if not v.unit else v.unit, float(v.min), float(v.max), v.description or "")
    names = frozenset([*(n for n, v in variables.items() if v.causality == "parameter"), *aliases(MODEL)])
    return known, names


_PRESETS = {1: "enfield_lh05.csv", 2: "festo_mpye5_m5_010b.csv"}


@dataclass(frozen=True)
class Plant:
    """Validated plant data and what follows from it (SI units); per-side tuples are (side A, side B)."""

    values: dict[str, float]
    table: ValveTable
    A1: float  # m2, piston area on the cap side (chamber A, index 1 in the paper)
    A2: float  # m2, annulus on the rod side (chamber B, index 2)
    A_rod: float  # m2
    line_length: tuple[float, float]  # m
    line_diameter: tuple[float, float]  # m
    A_t: tuple[float, float]  # m2, line cross-sections
    V_L: tuple[float, float]  # m3, line volumes
    RT: float  # J/kg
    M: float  # kg, mass ahead of the load cell (eq. 4)
    B: float  # N s/m, damping ahead of the load cell (eq. 4)
    geometry: CylinderGeometry  # the plant's own geometry function (models/cylinder.c)

    def __getitem__(self, key: str) -> float:
        return self.values[key]

    def chamber_volumes(self, x: float) -> tuple[float, float]:
        """Cylinder chamber volumes V_p1, V_p2 (m3) at piston position x (m), clipped to the stroke."""
        return self.geometry.volumes(x)

    def valve_force_limits(self) -> tuple[float, float]:
        """Range of the valve force F_V = P_v1 A1 - P_v2 A2 (N) the supply and exhaust can produce."""
        ps, pa = self.values["p_supply"], self.values["p_atm"]
        return pa * self.A1 - ps * self.A2, ps * self.A1 - pa * self.A2

    def quantities(self) -> dict[str, float]:
        """The plant as the native controllers take it (controllers/native/controller.h ctrl_plant_set)."""
        v = self.values
        q = {k: v[k] for k in ("line_a_length", "line_b_length", "line_a_diameter", "line_b_diameter", "p_supply",
                               "p_atm", "T_air", "air_viscosity", "cylinder_bore", "cylinder_rod_diameter",
                               "cylinder_stroke", "cylinder_dead_volume_a", "cylinder_dead_volume_b")}
        q["moving_mass"], q["damping"] = self.M, self.B
        return q

    def ports(self) -> tuple[Port, ...]:
        """The plant data as declared block parameters (with value)."""
        ports = [Port(n, u, d, self[n]) for n, (_v, u, _l, _h, d) in plant_declaration()[0].items()]
        ports.append(Port("valve_table", "", "valve calibration CSV", str(self.table.path)))
        return tuple(ports)


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"plant parameter {name} = {value!r} must be a number")
    return float(value)


def plant_from_dict(plant: Mapping[str, Any] | None, narrowed: Mapping[str, tuple[float, float, str]] | None = None
                    ) -> Plant:
    """Validate ``plant`` ({name: SI value}) and derive the geometry.

    ``valve_table`` may name a CSV file (path) and ``valve_preset`` the FMU preset (1 LH-05, 2 MPYE); default:
    the LH-05 table the FMU uses by default.  ``narrowed`` {name: (low, high, reason)} tightens a range where a
    controller needs it (a per-side name, or ``line_length`` for both sides).  Raises ValueError naming the
    parameter, its value and its range (and the reason of a narrowed range).
    """
    given = dict(plant or {})
    narrowed = dict(narrowed or {})
    declared, fmu_parameters = plant_declaration()
    table = aliases(MODEL)
    # which alias a target's value came from, for the messages (line_length = -1, not line_a_length = -1)
    source = {t: a for a in table if a in given for t in table[a].targets if t not in given}
    plant = expand(MODEL, given)
    values: dict[str, float] = {}
    for name, (default, unit, lo, hi, _desc) in declared.items():
        given_as = source.get(name, name)
        x = _number(given_as, plant.pop(name, default))
        reason = ""
        for key in (name, f"line_{name[7:]}" if name.startswith("line_") else None):
            if key in narrowed:
                lo, hi, reason = narrowed[key]
        if not (math.isfinite(x) and lo <= x <= hi):
            raise ValueError(f"plant parameter {given_as} = {x!r} {unit} is outside the valid range [{lo}, {hi}] "
                             f"{unit}{reason}")
        values[name] = x
    table_path = plant.pop("valve_table", None)
    preset = plant.pop("valve_preset", None)
    if table_path is None:
        if preset is None:
            table_path = DEFAULT_TABLE_PATH
        elif preset in _PRESETS:
            table_path = VALVE_DIR / _PRESETS[preset]
        else:
            raise ValueError(f"plant parameter valve_preset = {preset!r} is outside the valid range "
                             f"{sorted(_PRESETS)} (0, a custom table, needs valve_table = a CSV path)")
    for k in list(plant):
        if k in fmu_parameters:  # the plant's, not the controller's knowledge: one dict may serve both
            plant.pop(k)
    if plant:
        raise ValueError(f"unknown plant parameter(s) {sorted(plant)}; known: {sorted([*declared, *table])}")
    if values["cylinder_rod_diameter"] >= values["cylinder_bore"]:
        raise ValueError(f"plant parameter cylinder_rod_diameter = {values['cylinder_rod_diameter']!r} m is "
                         f"outside the valid range [0, cylinder_bore = {values['cylinder_bore']!r} m)")
    if values["p_supply"] <= values["p_atm"]:
        raise ValueError(f"plant parameter p_supply = {values['p_supply']!r} Pa is outside the valid range "
                         f"(p_atm = {values['p_atm']!r} Pa, 2e6 Pa]")
    M = values["cylinder_piston_mass"] + values["env_mass"]
    if M <= 0:
        raise ValueError(f"plant parameter cylinder_piston_mass + env_mass = {M!r} kg is outside the valid range "
                         f"(0, 1100] kg")
    geometry = CylinderGeometry(values["cylinder_bore"], values["cylinder_rod_diameter"], values["cylinder_stroke"],
                                values["cylinder_dead_volume_a"], values["cylinder_dead_volume_b"])
    length = (values["line_a_length"], values["line_b_length"])
    diameter = (values["line_a_diameter"], values["line_b_diameter"])
    A_t = tuple(0.25 * math.pi * d * d for d in diameter)
    return Plant(values=values, table=ValveTable(Path(table_path), values["valve_laminar_ratio"]),
                 A1=geometry.area_a, A2=geometry.area_b, A_rod=geometry.area_rod, line_length=length,
                 line_diameter=diameter, A_t=A_t, V_L=(A_t[0] * length[0], A_t[1] * length[1]),
                 RT=GAS_CONSTANT * values["T_air"], M=M, B=values["cylinder_viscous"] + values["env_damping"],
                 geometry=geometry)


def check_sample_time(sample_time: Any) -> float:
    """The controller period (s) as a float in [1e-5, 0.01]; ValueError naming it otherwise."""
    if not (isinstance(sample_time, (int, float)) and not isinstance(sample_time, bool)
            and math.isfinite(sample_time) and 1e-5 <= sample_time <= 0.01):
        raise ValueError(f"sample_time = {sample_time!r} s is outside the valid range [1e-05, 0.01] s")
    return float(sample_time)


@dataclass(frozen=True)
class GainSpec:
    """One gain or option of a controller: what a scenario's ``controller.gains`` table and a tuner may set.

    ``lo_open``: the range is (lo, hi]; ``integer``: an integer (a choice or a count); ``hi`` is already the
    resolved upper end (the Nyquist frequency for a cut-off)."""

    name: str
    unit: str
    lo: float
    hi: float
    lo_open: bool = False
    integer: bool = False
    description: str = ""

    def range_text(self) -> str:
        return f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}]" if self.integer else \
            f"{'(' if self.lo_open else '['}{self.lo}, {self.hi}]"


def check_gain(gains: Mapping[str, Any], spec: GainSpec) -> float:
    """gains[spec.name] as a float within the spec's range; ValueError naming the gain, its value and its range."""
    name, unit = spec.name, f" {spec.unit}" if spec.unit and spec.unit != "1" else ""
    if name not in gains:
        raise ValueError(f"gain {name} is missing (valid range {spec.range_text()}{unit})")
    value = gains[name]
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
    if ok:
        value = float(value)
        ok = (value > spec.lo if spec.lo_open else value >= spec.lo) and value <= spec.hi
        ok = ok and (not spec.integer or value == int(value))
    if not ok:
        kind = "integers " if spec.integer else ""
        raise ValueError(f"gain {name} = {value!r}{unit} is outside the valid range {kind}{spec.range_text()}{unit}")
    return int(value) if spec.integer else value
