"""The actuator assembled from its component FMUs: which components, and how their ports are wired.

One description of the wiring for everything that assembles the actuator from parts: the co-simulation of our own
master (:func:`add_components`, used by tests/test_assembly.py) and the SSP package (:mod:`cosim.ssp`). The chain is
valve -> line -> chamber <-> cylinder on each side (A, B): the valve's mass flow drives the line's inlet, which
answers with its inlet pressure; the line's outlet flow fills the chamber, which answers with its pressure; the
cylinder takes both chamber pressures and gives each chamber its volume and volume rate.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping

from fmpy import read_model_description

__all__ = ["COMPONENTS", "COMMAND", "connections", "component_parameters", "add_components"]

COMPONENTS: tuple[tuple[str, str], ...] = (("valve", "valve"), ("line_a", "line"), ("line_b", "line"),
                                           ("chamber_a", "chamber"), ("chamber_b", "chamber"),
                                           ("cylinder", "cylinder"))
"""(instance name, component FMU) in signal-flow order."""

COMMAND = "valve.u"
"""The assembly's one free input: the valve command (1, -1..1)."""


def connections() -> list[tuple[str, str]]:
    """("instance.output", "instance.input") pairs; every input of every component but the command is fed."""
    out = []
    for side in "ab":
        out += [(f"valve.port_{side}.m_flow", f"line_{side}.port_a.m_flow"),
                (f"line_{side}.port_a.p", f"valve.port_{side}.p"),
                (f"line_{side}.port_b.m_flow", f"chamber_{side}.port.m_flow"),
                (f"chamber_{side}.port.p", f"line_{side}.port_b.p"),
                (f"chamber_{side}.port.p", f"cylinder.port_{side}.p"),
                (f"cylinder.chamber_{side}.V", f"chamber_{side}.V"),
                (f"cylinder.chamber_{side}.der_V", f"chamber_{side}.der_V")]
    return out


def component_parameters(fmu: str | Path, parameters: Mapping[str, object]) -> dict[str, object]:
    """The entries of ``parameters`` (the component FMUs' own names, e.g. ``line_length``) that ``fmu`` declares."""
    declared = {v.name for v in read_model_description(str(fmu)).modelVariables}
    return {k: v for k, v in parameters.items() if k in declared}


def add_components(master, fmu_path: Callable[[str], str | Path], step: float,
                   parameters: Mapping[str, object] | None = None) -> None:
    """Add the components (FMUBlocks named as in :data:`COMPONENTS`) to ``master`` and wire them; the caller
    connects :data:`COMMAND`. ``fmu_path(model)`` gives the FMU file of a component, ``parameters`` go to every
    component that declares them, ``step`` (s) is the FMUs' communication step."""
    from .fmu_block import FMUBlock

    for name, model in COMPONENTS:
        path = fmu_path(model)
        master.add(FMUBlock(name, path, parameters=component_parameters(path, parameters or {}), step_size=step),
                   name)
    for src, dst in connections():
        master.connect(src, dst)
