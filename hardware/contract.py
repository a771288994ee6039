"""The rig's channels from a plant contract (``fmus/contracts/<plant>.csv``, read by :mod:`cosim.contracts`).

The protocol carries the contract's *command* inputs from the adapter to the rig, and its *measured* and *truth*
outputs back, in the order of the contract file (``PROTOCOL.md``, "Channels"); *diagnostic* outputs are model
internals that a rig does not measure.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cosim.contracts import load_contract

__all__ = ["REPO", "MEASUREMENT_ROLES", "RigChannels", "rig_channels"]

REPO = Path(__file__).resolve().parents[1]
MEASUREMENT_ROLES = ("measured", "truth")


@dataclass(frozen=True)
class RigChannels:
    """Channel names in protocol order, with their units.

    Attributes:
        plant: the contract's name (``actuator``).
        command: the command channels (adapter -> rig).
        measure: the measurement channels (rig -> adapter).
        units: unit of every variable of the contract, SI.
    """

    plant: str
    command: tuple[str, ...]
    measure: tuple[str, ...]
    units: dict[str, str]


def rig_channels(plant: str = "actuator") -> RigChannels:
    """The rig channels of the contract ``plant``.

    Raises:
        ValueError: the contract cannot be read, or has no command or no measured/truth output.
    """
    contract = load_contract(plant)
    measure = tuple(v.name for v in contract.variables if v.causality == "output" and v.role in MEASUREMENT_ROLES)
    if not contract.commands or not measure:
        raise ValueError(f"{contract.source}: a rig needs at least one command and one measured or truth output")
    return RigChannels(contract.plant, contract.commands, measure, {v.name: v.unit for v in contract.variables})
