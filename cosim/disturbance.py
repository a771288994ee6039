"""The disturbance block of a scenario: a planar force on a plant's two disturbance inputs (contract role
``disturbance``, in contract order: the force's x and y components), e.g. a load on the 2-DOF robot's end effector.

Schema (``[disturbance]`` of a scenario whose contract has disturbance inputs)::

    magnitude     = 50.0   # N, >= 0 (default 0: no load)
    direction_deg = 90.0   # deg, from +x counter-clockwise (up = 90, left = 180) (default 90)
    time          = 1.0    # s, applied from (default 0), < duration
    until         = inf    # s, removed at (default: never), > time
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from .blocks import Block, Port

__all__ = ["DISTURBANCE_KEYS", "PlanarLoad"]

DISTURBANCE_KEYS = {"magnitude": 0.0, "direction_deg": 90.0, "time": 0.0, "until": math.inf}
"""key -> default of the ``[disturbance]`` table."""


class PlanarLoad(Block):
    """``magnitude`` (N) along ``direction_deg`` (from +x, counter-clockwise) from ``time`` until ``until`` (s), zero
    otherwise, as the outputs ``names`` = (x component, y component)."""

    def __init__(self, magnitude: float = 0.0, direction_deg: float = 90.0, time: float = 0.0,
                 until: float = math.inf, names: Sequence[str] = ("F_ex", "F_ey"), unit: str = "N"):
        a = math.radians(direction_deg)
        self.force = (magnitude * math.cos(a), magnitude * math.sin(a))
        self.time, self.until = float(time), float(until)
        self.outputs = tuple(Port(n, unit, f"disturbance, {c} component") for n, c in zip(names, "xy"))
        self.parameters = (Port("magnitude", unit, "", magnitude), Port("direction_deg", "deg", "", direction_deg),
                           Port("time", "s", "applied from", self.time), Port("until", "s", "removed at", self.until))
        self._names = tuple(names)
        self._on = dict(zip(self._names, self.force))
        self._off = dict.fromkeys(self._names, 0.0)

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any], names: Sequence[str], unit: str = "N") -> "PlanarLoad":
        """From a validated ``[disturbance]`` table."""
        return cls(spec["magnitude"], spec["direction_deg"], spec["time"], spec["until"], names, unit)

    def step(self, t, inputs):
        on = self.time - 1e-12 <= t < self.until - 1e-12
        return dict(self._on if on else self._off)
