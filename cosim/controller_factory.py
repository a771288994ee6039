"""The controller of a scenario: the class registered for (plant, kind) (:mod:`cosim.registry`), with the tuning
rule's gains updated by the scenario's; a controller's error becomes a ScenarioError under the key it is about."""

from __future__ import annotations

import re
from typing import Any, Callable, Mapping

from . import registry
from .blocks import Block
from .checking import ScenarioError, close_matches

__all__ = ["ControllerFactory", "make_controller"]

ControllerFactory = Callable[..., Block]
"""``factory(kind, plant, gains, sample_time) -> Block`` for one plant; gains None: the tuning rule's. For a
controller that owns its task (class attribute ``task_keys``), also ``task=`` (the scenario's task keys)."""


def make_controller(plant_name: str, kind: str, plant: Mapping[str, Any], gains: Mapping[str, Any] | None,
                    sample_time: float, task: Mapping[str, Any] | None = None) -> Block:
    """The registered controller ``kind`` of plant ``plant_name``: the tuning rule's gains, updated with ``gains``.

    Unknown gain names (not among the tuning rule's) raise ScenarioError naming ``controller.gains.NAME``; the
    controller's own ValueError names the gain, the plant parameter or the sample time (the scenario's ``step``).
    """
    try:
        cls = registry.controller_class(plant_name, kind)
    except registry.ControllerNotFound as e:
        raise ScenarioError("controller.kind", str(e)) from None
    try:
        defaults = cls.default_gains(dict(plant), sample_time)
    except ValueError as e:
        raise _controller_error(cls.__name__, e, given_gains=gains or {}) from None
    merged = dict(defaults)
    for k, v in (gains or {}).items():
        if k not in defaults:
            raise ScenarioError(f"controller.gains.{k}", f"unknown gain of {kind}{close_matches(k, defaults)}")
        merged[k] = v
    extra = {} if task is None else {"task": dict(task)}
    try:
        return cls(dict(plant), merged, sample_time=sample_time, **extra)
    except (ValueError, TypeError, KeyError) as e:
        raise _controller_error(cls.__name__, e, given_gains=gains or {}) from None


def _controller_error(clsname: str, e: Exception, given_gains: Mapping[str, Any]) -> ScenarioError:
    """The controller's own message, under the scenario key it is about when it names one."""
    text = str(e)
    m = re.match(r"\s*gain (\w+)", text)
    if m:
        src = "" if m.group(1) in given_gains else " (from the tuning rule)"
        return ScenarioError(f"controller.gains.{m.group(1)}", f"{clsname}: {text}{src}")
    m = re.match(r"\s*task (\w+)", text)
    if m:
        return ScenarioError(f"controller.{m.group(1)}", f"{clsname}: {text}")
    m = re.match(r"\s*plant parameter (\w+)", text)
    if m:
        return ScenarioError(f"plant.parameters.{m.group(1)}", f"{clsname}: {text}")
    if re.match(r"\s*sample_time\b", text):
        return ScenarioError("step", f"{clsname}: {text} (the controller runs at the scenario's step)")
    return ScenarioError("controller", f"{clsname}: {type(e).__name__}: {text}")
