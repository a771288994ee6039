"""``plant.kind = "rig"``: the scenario's plant is a rig (or the rig emulator), reached through the rig adapter FMU.

::

    [plant]
    fmu = "fmus/build/actuator.fmu"        # the rig's model: its contract wires the loop, and plant.parameters
                                           #   describe the rig (the controller's model, the emulator's plant)
    kind = "rig"                           # "fmu" (default: simulate plant.fmu) | "rig"
    address = "127.0.0.1:50000"            # host:port of the rig's I/O server (required with kind = "rig")
    [plant.rig]                            # optional: parameters of the rig adapter FMU, checked against it
    fmu = "fmus/build/rig_adapter.fmu"     #   the adapter; it must implement plant.fmu's contract (default: the
                                           #   contract's, rig_adapter.fmu or rig_adapter_<plant>.fmu, RIG_ADAPTERS)
    receive_timeout = 5e-4                 #   s (default: half the step); max_missed, safe_command likewise

The adapter's ``rig_host``, ``rig_port`` and ``period`` come from ``plant.address`` and ``step``. So
``--set plant.kind=rig --set plant.address=127.0.0.1:PORT`` runs any scenario of the contract against the rig at
that address, with the same controller; a rig run is paced in real time (``realtime``, :mod:`cosim.realtime`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .checking import Checker, ScenarioError, close_matches, source_of
from .contracts import Contract, ContractError, contract_for_fmu
from .fmu_description import plant_variables, settable_parameters
from .schema import REPO, resolve_path

__all__ = ["PLANT_KINDS", "RIG_ADAPTERS", "RigPlant", "parse_address", "check_rig", "rig_counters", "rig_summary",
           "format_rig_summary"]

PLANT_KINDS = ("fmu", "rig")
RIG_ADAPTERS = {"actuator": "fmus/build/rig_adapter.fmu", "robot2dof": "fmus/build/rig_adapter_robot2dof.fmu"}
"""The rig adapter FMU of each contract a rig serves (one source, fmus/rig_adapter/; the Makefile's rig section)."""
RIG_KEYS = ("kind", "address", "rig")
"""The keys of [plant] this module reads."""
SET_BY = {"rig_host": "plant.address", "rig_port": "plant.address", "period": "step"}
"""Adapter parameters the scenario sets from its own keys."""

_ADDRESS = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.\-]+):(\d{1,5})$")


def parse_address(text: str) -> tuple[str, int]:
    """``"host:port"`` (``"[::1]:port"`` for IPv6) -> (host, port); ValueError says what is wrong."""
    m = _ADDRESS.match(text.strip())
    if not m:
        raise ValueError(f"{text!r} is not host:port (e.g. 127.0.0.1:50000)")
    port = int(m.group(2))
    if not 1 <= port <= 65535:
        raise ValueError(f"port {port} is outside the allowed range [1, 65535]")
    return m.group(1).strip("[]"), port


@dataclass(frozen=True)
class RigPlant:
    """A validated rig plant: the adapter FMU, the rig's address and the adapter's parameters given."""

    adapter: Path
    host: str
    port: int
    parameters: dict[str, Any] = field(default_factory=dict)
    plant: str = "actuator"
    """The contract the adapter implements."""

    def fmu_parameters(self, step: float) -> dict[str, Any]:
        """Every parameter set on the adapter FMU for a scenario of communication step ``step`` (s)."""
        return {"rig_host": self.host, "rig_port": self.port, "period": step, "receive_timeout": step / 2,
                **self.parameters}

    def to_dict(self) -> dict[str, Any]:
        """The [plant] keys of this rig, as written in a scenario."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        rig: dict[str, Any] = dict(self.parameters)
        try:
            adapter = str(self.adapter.resolve().relative_to(REPO))
        except ValueError:
            adapter = str(self.adapter)
        if adapter != RIG_ADAPTERS.get(self.plant):
            rig["fmu"] = adapter
        out: dict[str, Any] = {"kind": "rig", "address": f"{host}:{self.port}"}
        if rig:
            out["rig"] = rig
        return out


def check_rig(c: Checker, plant: Mapping[str, Any], contract: Contract) -> RigPlant | None:
    """The rig of a [plant] table with ``kind = "rig"`` (None for ``kind = "fmu"``), every key checked."""
    kind = c.string(plant, "kind", "plant", "fmu", choices=PLANT_KINDS)
    if kind == "fmu":
        for key in ("address", "rig"):
            if key in plant:
                raise c.error(f"plant.{key}", 'is for plant.kind = "rig" (the plant here is plant.fmu, simulated)')
        return None
    if "address" not in plant:  # required because of plant.kind: blamed where plant.kind was written
        raise ScenarioError("plant.address", 'required for plant.kind = "rig" (the rig\'s host:port, e.g. '
                                             '127.0.0.1:50000)', source_of("plant.kind", c.overridden, c.source))
    address = c.string(plant, "address", "plant")  # its own error (not a string) is not wrapped again below
    try:
        host, port = parse_address(address)
    except ValueError as e:
        raise c.error("plant.address", str(e)) from None
    table = c.table(plant, "rig", "plant")
    default = RIG_ADAPTERS.get(contract.plant)
    if default is None and "fmu" not in table:
        raise c.error("plant.kind", f"no rig adapter is built for the {contract.plant} contract (there are adapters "
                                    f"for {', '.join(RIG_ADAPTERS)}); name one in plant.rig.fmu")
    adapter = resolve_path(c.string(table, "fmu", "plant.rig", default))
    if not adapter.is_file():
        raise c.error("plant.rig.fmu", f"file not found: {adapter} (build it with `make fmus`)")
    try:
        serves = contract_for_fmu(adapter).plant
    except (ContractError, OSError, ValueError) as e:
        raise c.error("plant.rig.fmu", str(e)) from None
    if serves != contract.plant:
        raise c.error("plant.rig.fmu", f"{adapter.name} implements the {serves} contract, plant.fmu the "
                                       f"{contract.plant} contract")
    settable = settable_parameters(plant_variables(adapter))
    parameters = {}
    for k, v in table.items():
        if k == "fmu":
            continue
        full = f"plant.rig.{k}"
        if k in SET_BY:
            raise c.error(full, f"is set from {SET_BY[k]}")
        if k not in settable:
            raise c.error(full, f"the rig adapter ({adapter.name}) has no parameter {k!r}"
                                f"{close_matches(k, [n for n in settable if n not in SET_BY])}")
        parameters[k] = c.plant_value(settable[k], v, full)
    return RigPlant(adapter, host, port, parameters, contract.plant)


COUNTERS = ("overruns", "lost_frames", "late_frames", "rejected_frames", "sensor_dropouts")
"""The rig adapter's Integer outputs, counted over the session."""


def rig_counters(plant) -> dict[str, Any]:
    """The rig adapter block's counters now (read before it is terminated), and the steps the master held on
    Discard."""
    out: dict[str, Any] = {"held_steps": plant.discards}
    try:
        out.update({k: int(v) for k, v in plant.variables(list(COUNTERS)).items()})
    except Exception as e:  # an instance in the error state may refuse: the trace's columns still tell
        out["counters_unavailable"] = str(e)
    return out


def rig_summary(counters: Mapping[str, Any], trace) -> dict[str, Any]:
    """A rig run in numbers (metrics.json "rig"): ``counters`` (:func:`rig_counters`) and the percentiles of the
    recorded deadline slack (p50, p01: 99 % of the steps had at least this; min), round trip and sample age (p50,
    p99, max), s."""
    out = dict(counters)
    for name, low in (("deadline_slack", True), ("round_trip", False), ("last_sample_age", False)):
        column = f"plant.{name}"
        if column not in trace or len(trace) < 2:
            continue
        v = trace[column].to_numpy()[1:]  # row 0 is the initial output, before any exchange
        v = v[np.isfinite(v)]
        if len(v):
            edge = ("p01", np.percentile(v, 1), "min", v.min()) if low else ("p99", np.percentile(v, 99), "max", v.max())
            out[name] = {"p50": float(np.percentile(v, 50)), edge[0]: float(edge[1]), edge[2]: float(edge[3])}
    return out


def format_rig_summary(realtime: Mapping[str, Any] | None, rig: Mapping[str, Any] | None) -> str:
    """The real-time pacing and the rig's counters of a run (metrics.json "realtime" and "rig") as text."""
    lines = []
    if realtime:
        lines.append(f"real time (factor {realtime['real_time_factor']:g}): {realtime['steps']} steps, "
                     f"{realtime['overruns']} overruns (largest lag {realtime['max_lag'] * 1e3:.3g} ms)"
                     + (f", slack p50 {realtime['slack_p50'] * 1e3:.3g} ms, p01 {realtime['slack_p01'] * 1e3:.3g} ms"
                        if "slack_p50" in realtime else ""))
    if rig:
        counts = ", ".join(f"{k.replace('_', ' ')} {rig[k]}" for k in COUNTERS if k in rig)
        lines.append(f"rig: {counts}; {rig['held_steps']} steps held on a missed measurement")
        if "round_trip" in rig:
            rt = rig["round_trip"]
            lines.append(f"rig round trip p50 {rt['p50'] * 1e6:.0f} us, p99 {rt['p99'] * 1e6:.0f} us, "
                         f"max {rt['max'] * 1e6:.0f} us")
    return "\n".join(lines)
