"""The closed loop's block names and which trace columns mean what, derived from the plant's contract.

A scenario's loop (:mod:`cosim.loop`) has four blocks, and the trace columns are ``block.signal``:

* ``ref``    -- the reference of the contract's tracked output (actuator: ``ref.F_ref``);
* ``sensor`` -- the measured outputs as the controller sees them (``sensor.F_load``);
* ``ctrl``   -- the controller: the contract's command inputs among its outputs (``ctrl.u``), estimates of plant
  outputs named ``<output>_est`` (``ctrl.p_chamber_a_est``), and, for a cascaded controller, an inner (virtual)
  input ``<name>`` with its desired value ``<name>d`` (``ctrl.F_V``, ``ctrl.F_Vd``);
* ``plant``  -- the plant FMU (``plant.F_load``, ``plant.p_chamber_a``).

:func:`trace_signals` turns a contract into those column names (metrics, plots and golden traces read them), so no
plant variable is written out here.  Quantity names come from the unit (:data:`QUANTITIES`): the tracked output
of the actuator is in N, so its metrics are ``mse_force`` etc.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from .contracts import Contract

__all__ = ["REFERENCE_BLOCK", "SENSOR_BLOCK", "CONTROLLER_BLOCK", "PLANT_BLOCK", "DISTURBANCE_BLOCK",
           "ESTIMATE_SUFFIX", "QUANTITIES",
           "TraceSignals", "trace_signals", "quantity"]

REFERENCE_BLOCK, SENSOR_BLOCK, CONTROLLER_BLOCK, PLANT_BLOCK = "ref", "sensor", "ctrl", "plant"
DISTURBANCE_BLOCK = "load"
"""The block that drives a plant's disturbance inputs (``load.F_ex``)."""
ESTIMATE_SUFFIX = "_est"
DESIRED_SUFFIX = "d"

QUANTITIES = {"N": "force", "Pa": "pressure", "m": "position", "m/s": "velocity", "rad": "angle",
              "rad/s": "angular_velocity", "N.m": "torque", "kg/s": "mass_flow", "K": "temperature", "kg": "mass",
              "1": "command", "": "signal"}
"""Unit -> the quantity's name in metric names and plot titles."""


def quantity(unit: str) -> str:
    return QUANTITIES.get(unit, unit.replace("/", "_per_").replace(".", "_") or "signal")


@dataclass(frozen=True)
class TraceSignals:
    """The trace columns of a scenario's loop by meaning (columns a run lacks are simply absent from its trace).

    Attributes:
        reference, tracked: the reference and the tracked plant output ("ref.F_ref", "plant.F_load"); None for a
            contract that tracks no output (its controllers own their task: the robot).
        tracked_unit, tracked_quantity: its unit and quantity name ("N", "force").
        commands: the controller outputs that drive the plant's command inputs ("ctrl.u").
        command_range: (min, max) over the command inputs' ranges in the contract, None where not given.
        position: the one measured output in m, if there is exactly one ("plant.x_piston"), else None.
        estimates: (output, estimate column, plant column) for every measured or truth output.
        measured: the plant columns of the measured outputs; truth: of the truth outputs.
        pressure_groups: (label, plant columns) of the outputs in Pa, grouped by the suffix after their last "_"
            ("a": plant.p_valve_a, plant.p_chamber_a).
        displaced: (disturbance column, plant column it displaces) per disturbance input
            (("load.F_ex", "plant.x_c"), ...).
    """

    reference: str | None
    tracked: str | None
    tracked_unit: str
    tracked_quantity: str
    commands: tuple[str, ...]
    command_range: tuple[float | None, float | None]
    position: str | None
    estimates: tuple[tuple[str, str, str], ...]
    measured: tuple[str, ...]
    truth: tuple[str, ...]
    pressure_groups: tuple[tuple[str, tuple[str, ...]], ...]
    displaced: tuple[tuple[str, str], ...] = ()

    @staticmethod
    def virtual(columns: Iterable[str]) -> tuple[str, str] | None:
        """(desired, actual) columns of a controller's inner input: ``ctrl.<name>d`` and ``ctrl.<name>``."""
        cols = set(columns)
        prefix = CONTROLLER_BLOCK + "."
        for c in sorted(cols):
            if c.startswith(prefix) and c + DESIRED_SUFFIX in cols:
                return c + DESIRED_SUFFIX, c
        return None

    def golden(self, columns: Iterable[str]) -> list[str]:
        """The signals of a trace a golden trace keeps: the reference, the measured and truth outputs, the
        commands, the estimates and a cascaded controller's inner input."""
        cols = list(columns)
        keep = [self.reference, *self.measured, *self.truth, *self.commands, *(e for _, e, _ in self.estimates),
                *(self.virtual(cols) or ()), *(d for d, _ in self.displaced)]
        return [c for c in dict.fromkeys(keep) if c in cols]


def _range(variables) -> tuple[float | None, float | None]:
    lows, highs = [v.min for v in variables], [v.max for v in variables]
    return (None if None in lows or not lows else min(lows)), (None if None in highs or not highs else max(highs))


def trace_signals(contract: Contract) -> TraceSignals:
    """The columns of a loop on a plant with this contract (see the module docstring)."""
    if contract.tracked:
        (tracked, ref), = contract.tracked.items()
        unit = contract.variable(tracked).unit
    else:
        tracked = ref = None
        unit = ""
    plant = f"{PLANT_BLOCK}."
    positions = [v.name for v in contract.variables if v.role == "measured" and v.unit == "m"]
    observed = [v for v in contract.variables if v.role in ("measured", "truth")]
    groups: dict[str, list[str]] = {}
    for v in observed:
        if v.unit == "Pa":
            groups.setdefault(v.name.rsplit("_", 1)[-1], []).append(plant + v.name)
    return TraceSignals(
        reference=ref and f"{REFERENCE_BLOCK}.{ref}", tracked=tracked and plant + tracked, tracked_unit=unit,
        tracked_quantity=quantity(unit),
        commands=tuple(f"{CONTROLLER_BLOCK}.{n}" for n in contract.commands),
        command_range=_range([contract.variable(n) for n in contract.commands]),
        position=plant + positions[0] if len(positions) == 1 else None,
        estimates=tuple((v.name, f"{CONTROLLER_BLOCK}.{v.name}{ESTIMATE_SUFFIX}", plant + v.name) for v in observed),
        measured=tuple(plant + n for n in contract.measured), truth=tuple(plant + n for n in contract.truth),
        pressure_groups=tuple((k, tuple(v)) for k, v in groups.items()),
        displaced=tuple((f"{DISTURBANCE_BLOCK}.{d}", plant + o) for d, o in contract.displaced.items()))
