"""A controller with option ``preview_s > 0`` reads ``F_ref_preview``, the reference ``preview_s`` seconds ahead
(a planned trajectory is known in advance; the feed-forward then leads by the line's transport delay).

:func:`with_preview` wires that input from the reference itself: it wraps the controller in a Block whose inputs
are the controller's others and which evaluates ``reference.value(t + preview_s)`` (any object with a
``value(t)`` method in N, e.g. cosim.blocks.Sine, Step, TableReference or cosim.run.ForceReference).  A
controller without preview is returned as it is."""

from __future__ import annotations

from typing import Protocol

from cosim.blocks import Block

from .native_lib import PREVIEW_INPUT

__all__ = ["with_preview", "Previewed"]


class Reference(Protocol):
    def value(self, t: float) -> float: ...


class Previewed(Block):
    """``controller`` with its input F_ref_preview = reference.value(t + controller.preview_s)."""

    def __init__(self, controller: Block, reference: Reference):
        self.controller, self.reference = controller, reference
        self.preview_s = float(controller.preview_s)
        self.inputs = tuple(p for p in controller.inputs if p.name != PREVIEW_INPUT)
        for attr in ("outputs", "parameters", "sample_time", "direct_feedthrough", "gains"):
            setattr(self, attr, getattr(controller, attr))
        self._value, self._step = reference.value, controller.step

    def reset(self) -> None:
        self.controller.reset()

    def step(self, t: float, inputs: dict[str, float]) -> dict[str, float]:
        return self._step(t, {**inputs, PREVIEW_INPUT: self._value(t + self.preview_s)})

    def variables(self, names):
        return self.controller.variables(names)

    def variable_units(self, names):
        return self.controller.variable_units(names)

    def terminate(self) -> None:
        self.controller.terminate()


def with_preview(controller: Block, reference: Reference) -> Block:
    """``controller`` with its preview input served from ``reference``; unchanged when it has no such input."""
    if PREVIEW_INPUT not in getattr(controller, "input_names", ()):
        return controller
    return Previewed(controller, reference)
