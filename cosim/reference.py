"""The reference block of a scenario: a generator of :mod:`cosim.blocks` under the name of the contract's reference."""

from __future__ import annotations

from typing import Any, Mapping

from .blocks import Block, Chirp, Port, Sine, Step, TableReference

__all__ = ["PREVIEW_SUFFIX", "Reference", "build_reference"]

PREVIEW_SUFFIX = "_preview"
"""A controller input named ``<reference><PREVIEW_SUFFIX>`` (actuator: ``F_ref_preview``) reads the reference
``preview_s`` seconds ahead (the controller's attribute ``preview_s``): a planned trajectory is known in advance."""


class Reference(Block):
    """A reference generator (Step, Sine, Chirp, TableReference) with one output named ``name`` (in ``unit``) and,
    with ``preview_s`` > 0, a second one ``<name>_preview``: the same signal ``preview_s`` seconds ahead."""

    def __init__(self, generator: Block, name: str, unit: str, preview_s: float = 0.0):
        self.generator = generator
        self.name = name
        self.preview_s = float(preview_s)
        self.outputs = (Port(name, unit, "reference"),)
        if self.preview_s > 0:
            self.outputs += (Port(name + PREVIEW_SUFFIX, unit, f"the reference {self.preview_s:g} s ahead"),)
        self.parameters = generator.parameters
        self.sample_time = None

    def value(self, t: float) -> float:
        return self.generator.value(t)

    def step(self, t, inputs):
        out = {self.name: self.generator.value(t)}
        if self.preview_s > 0:
            out[self.name + PREVIEW_SUFFIX] = self.generator.value(t + self.preview_s)
        return out


def build_reference(spec: Mapping[str, Any], name: str, unit: str, preview_s: float = 0.0) -> Reference:
    """The reference block of a scenario's (validated) ``reference`` table, output ``name`` in ``unit`` (and its
    preview ``preview_s`` s ahead, when > 0)."""
    t = spec["type"]
    if t == "step":
        g = Step(time=spec["time"], initial=spec["initial"], final=spec["final"], unit=unit)
    elif t == "sine":
        g = Sine(amplitude=spec["amplitude"], frequency_hz=spec["frequency_hz"], offset=spec["offset"],
                 phase_deg=spec.get("phase_deg", 0.0), unit=unit)
    elif t == "chirp":
        g = Chirp(amplitude=spec["amplitude"], f0_hz=spec["f0_hz"], f1_hz=spec["f1_hz"],
                  duration=spec["duration"], offset=spec["offset"], unit=unit)
    elif t == "csv":
        g = TableReference.from_csv(spec["path"], spec.get("time_column", "time"),
                                    spec.get("value_column", "value"), unit=unit)
    else:
        raise ValueError(f"unknown reference type {t!r}")
    return Reference(g, name, unit, preview_s)
