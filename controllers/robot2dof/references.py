"""The robot controllers' task (Herzig et al. 2018, sections 5-8): :class:`RobotReference` gives every reference
signal the controllers read (controllers.robot2dof.block.REFERENCE): the end-effector position with its first three
derivatives (section 5 asks for a C^3 reference), the pneumatic stiffness references with their rates (C^1) and the
closed-loop stiffness and damping. Closed forms throughout, no numerical differentiation. :func:`task_reference`
builds it from a scenario's ``[controller]`` task keys (TASK_KEYS). The load on the end effector is the scenario's
``[disturbance]`` (cosim.disturbance.PlanarLoad).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from cosim.blocks import Block, Port

from .ports import REFERENCE

__all__ = ["position_reference", "smoothed_steps", "RobotReference", "TASK_KEYS", "task_reference"]


def position_reference(spec: Mapping[str, Any]):
    """f(t) -> ((x, y), (vx, vy), (ax, ay), (jx, jy)) in m, m/s, m/s2, m/s3 for a position spec:

    * ``{"type": "constant", "x": .., "y": ..}``
    * ``{"type": "wave", "x0", "rate", "y0", "amplitude", "wavenumber"}``: section 7.1,
      x = x0 + rate t, y = y0 + amplitude sin(wavenumber x) (paper: 0.3 m, 0.004 m/s, -0.03 m, 0.025 m, 500 1/m)
    * ``{"type": "circle", "x0", "y0", "radius", "period"}``: section 8.1,
      x = x0 + radius cos(2 pi t/period), y = y0 + radius sin(2 pi t/period)
    """
    kind = spec.get("type")
    if kind == "constant":
        x, y = float(spec["x"]), float(spec["y"])
        return lambda t: ((x, y), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    if kind == "wave":
        x0, rate, y0 = float(spec["x0"]), float(spec["rate"]), float(spec["y0"])
        A, k = float(spec["amplitude"]), float(spec["wavenumber"])

        def wave(t):
            x = x0 + rate * t
            w = k * rate  # rad/s of the phase k x
            s, c = math.sin(k * x), math.cos(k * x)
            return ((x, y0 + A * s), (rate, A * w * c), (0.0, -A * w * w * s), (0.0, -A * w ** 3 * c))

        return wave
    if kind == "circle":
        x0, y0, R, T = float(spec["x0"]), float(spec["y0"]), float(spec["radius"]), float(spec["period"])
        if not T > 0:
            raise ValueError(f"reference.period = {T!r} s must be > 0")
        w = 2.0 * math.pi / T

        def circle(t):
            c, s = math.cos(w * t), math.sin(w * t)
            return ((x0 + R * c, y0 + R * s), (-R * w * s, R * w * c), (-R * w * w * c, -R * w * w * s),
                    (R * w ** 3 * s, -R * w ** 3 * c))

        return circle
    raise ValueError(f"reference type {kind!r} is not one of 'constant', 'wave', 'circle'")


def smoothed_steps(initial: float, steps: Sequence[Sequence[float]] = (), width: float = 0.0):
    """f(t) -> (value, rate): ``initial`` plus steps [(time, new value), ...], each blended by
    (1 + tanh((t - time)/width))/2 (C^1 as section 5 asks of the stiffness references; width 0: sharp steps,
    rate 0)."""
    levels, value = [], float(initial)
    for time, new in steps:
        levels.append((float(time), float(new) - value))
        value = float(new)

    def f(t):
        v, rate = float(initial), 0.0
        for time, jump in levels:
            if width > 0:
                th = math.tanh((t - time) / width)
                v += 0.5 * jump * (1.0 + th)
                rate += 0.5 * jump * (1.0 - th * th) / width
            elif t >= time:
                v += jump
        return v, rate

    return f


class RobotReference(Block):
    """All reference signals of the robot's controllers (ports of controllers.robot2dof.block.REFERENCE).

    Args:
        position: a position spec of :func:`position_reference`.
        stiffness_pneu: (K_pneu1, K_pneu2) in N/m, each a number or a :func:`smoothed_steps` spec
            {"initial", "steps", "width"}.
        stiffness_cl: (K_clx, K_cly) in N/m, each a number or a steps spec (width 0 by default).
        damping_cl: (B_cl1, B_cl2) in N s/m, likewise.
    """

    outputs = REFERENCE

    def __init__(self, position: Mapping[str, Any], stiffness_pneu: Sequence = (6000.0, 3000.0),
                 stiffness_cl: Sequence = (1500.0, 1500.0), damping_cl: Sequence = (250.0, 500.0)):
        self._position = position_reference(position)
        sched = lambda s: smoothed_steps(s, ()) if isinstance(s, (int, float)) else smoothed_steps(  # noqa: E731
            s["initial"], s.get("steps", ()), float(s.get("width", 0.0)))
        self._kp = [sched(s) for s in stiffness_pneu]
        self._kc = [sched(s) for s in stiffness_cl]
        self._bc = [sched(s) for s in damping_cl]
        self.parameters = (Port("position", "", "position reference", dict(position)),)
        self.sample_time = None
        self._names = self.output_names
        self._constant = self._constant_outputs = None
        steady = position.get("type") == "constant" and all(
            isinstance(s, (int, float)) for s in (*stiffness_pneu, *stiffness_cl, *damping_cl))
        if steady:  # nothing depends on time: computed once
            self._constant = self.values(0.0)
            self._constant_outputs = dict(zip(self._names, self._constant))

    def values(self, t: float) -> list[float]:
        if self._constant is not None:
            return self._constant
        (x, y), (vx, vy), (ax, ay), (jx, jy) = self._position(t)
        k1, dk1 = self._kp[0](t)
        k2, dk2 = self._kp[1](t)
        return [x, y, vx, vy, ax, ay, jx, jy, k1, k2, dk1, dk2, self._kc[0](t)[0], self._kc[1](t)[0],
                self._bc[0](t)[0], self._bc[1](t)[0]]

    def step(self, t, inputs):
        if self._constant_outputs is not None:
            return dict(self._constant_outputs)
        return dict(zip(self._names, self.values(t)))


TASK_KEYS = {
    "stiffness": 1500.0,  # N/m, K_clx = K_cly, or [K_clx, K_cly] (section 7.2's first)
    "damping": [250.0, 500.0],  # N s/m, [B_cl1, B_cl2] (section 7.2), or one number for both joints
    "stiffness_pneu": [6000.0, 3000.0],  # N/m, [K*_pneu1, K*_pneu2] (section 7.2), each a number or steps
    "position": {"type": "constant", "x": 0.35, "y": -0.005},  # m, the reference of section 7.2
}
"""The task keys of a robot controller in a scenario's [controller] table, with their defaults."""


def _pair(task: Mapping[str, Any], key: str, unit: str, positive: bool = True) -> tuple:
    value = task.get(key, TASK_KEYS[key])
    values = list(value) if isinstance(value, (list, tuple)) else [value, value]
    if len(values) != 2:
        raise ValueError(f"task {key} = {value!r} {unit}: expected a number or two of them")
    for x in values:
        if isinstance(x, dict):
            continue  # a steps table, checked by smoothed_steps
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not (math.isfinite(x) and (x > 0 or not positive)):
            raise ValueError(f"task {key} = {value!r} {unit} must be {'positive ' if positive else ''}numbers")
    return tuple(float(x) if not isinstance(x, dict) else x for x in values)


def task_reference(task: Mapping[str, Any] | None) -> RobotReference:
    """The RobotReference of a task ({key of TASK_KEYS: value}, missing keys at their defaults); ValueError
    naming the key ("task stiffness = ...")."""
    task = dict(task or {})
    unknown = sorted(set(task) - set(TASK_KEYS))
    if unknown:
        raise ValueError(f"task {unknown[0]} is not a task key; known: {sorted(TASK_KEYS)}")
    position = task.get("position", TASK_KEYS["position"])
    if not isinstance(position, Mapping):
        raise ValueError(f"task position = {position!r}: expected a table with type = 'constant' | 'wave' | 'circle'")
    try:
        position_reference(position)
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"task position = {dict(position)!r}: {e}") from None
    return RobotReference(position, _pair(task, "stiffness_pneu", "N/m"), _pair(task, "stiffness", "N/m"),
                          _pair(task, "damping", "N.s/m"))
