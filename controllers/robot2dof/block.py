"""The co-simulation block both robot controllers share: ports, validation and one C call per sample.

Inputs are the robot2dof contract's measured outputs (piston positions and velocities, four chamber pressures) and
the reference signals of :class:`controllers.robot2dof.references.RobotReference` -- or, when the controller is
given its reference (``reference=``, an object with ``values(t)`` in the order of REFERENCE), the measured outputs
only: the controller then evaluates its task itself, which saves the master 16 signals a sample (about a fifth of
the loop's instructions, callgrind) and leaves it only contract outputs to read. Outputs: the four valve commands
and the quantities a person wants to see next to them; everything else the C step computes
(controllers/robot2dof/control.h RobotOutputs) can be recorded through :meth:`variables`.
"""

from __future__ import annotations

import ctypes
import math
import operator
import struct as packing
from typing import Any, Mapping

from cosim.blocks import Block, Port

from .ports import MEASURED, OUTPUTS, REFERENCE

from .native import library, struct
from .plant import robot_model
from .references import TASK_KEYS, task_reference
from .tuning import default_gains

__all__ = ["MEASURED", "REFERENCE", "OUTPUTS", "RobotController", "check_gains"]

# the RobotOutputs fields behind OUTPUTS: its first doubles (control.h)
_OUT_FIELDS = ("u", "stiffness", "joint_ref")


def check_gains(gains: Mapping[str, Any], spec: Mapping[str, tuple[float, float, str]]) -> dict[str, Any]:
    """``gains`` checked against ``spec`` ({name: (low, high, unit)}: low < value <= high, or a list of such
    numbers for a name whose low is given as a tuple). ValueError names the gain, its value and its range."""
    unknown = sorted(set(gains) - set(spec))
    if unknown:
        raise ValueError(f"gain {unknown[0]} is not a gain of this controller; known: {sorted(spec)}")
    out = {}
    for name, (lo, hi, unit) in spec.items():
        if name not in gains:
            raise ValueError(f"gain {name} is missing (valid range ({lo}, {hi}] {unit})")
        value = gains[name]
        values = value if isinstance(value, (list, tuple)) else [value]
        for x in values:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not (math.isfinite(x) and lo <= x <= hi):
                raise ValueError(f"gain {name} = {value!r} {unit} is outside the valid range [{lo}, {hi}] {unit}")
        out[name] = [float(x) for x in value] if isinstance(value, (list, tuple)) else float(value)
    return out


class RobotController(Block):
    """Base of the robot's controllers: a C law ``<kind>_step`` on RobotModel/RobotInputs/RobotOutputs.

    Subclasses set ``_c_kind`` ("backstepping" | "impedance"), ``_gain_struct``, ``_state_struct`` and implement
    :meth:`_fill_gains`."""

    plant = "robot2dof"
    inputs = MEASURED + REFERENCE
    outputs = OUTPUTS
    _c_kind = ""
    _gain_struct = _state_struct = ""

    task_keys = tuple(TASK_KEYS)
    """Keys of a scenario's [controller] table that set the task (controllers.robot2dof.references)."""

    @classmethod
    def default_gains(cls, plant: Mapping[str, Any] | None = None, sample_time: float = 1e-3) -> dict:
        return default_gains(cls._c_kind, plant, sample_time)

    def __init__(self, plant: Mapping[str, Any] | None = None, gains: Mapping[str, Any] | None = None,
                 sample_time: float = 1e-3, reference=None, task: Mapping[str, Any] | None = None):
        """``gains``: over the kind's defaults (:meth:`default_gains`, controllers.robot2dof.tuning)."""
        gains = {**self.default_gains(plant, sample_time), **(gains or {})}
        if not (isinstance(sample_time, (int, float)) and math.isfinite(sample_time) and 1e-5 <= sample_time <= 0.01):
            raise ValueError(f"sample_time = {sample_time!r} s is outside the valid range [1e-05, 0.01] s")
        self.sample_time = float(sample_time)
        self.gains = check_gains(gains, self.GAINS)
        self.model, self.plant_values = robot_model(plant, self.gains["polytropic_exponent"])
        lib = library()
        self._c_gains = struct(self._gain_struct)()
        self._fill_gains(self._c_gains, self.gains)
        self._state = struct(self._state_struct)()
        self._in = struct("RobotInputs")()
        self._out = struct("RobotOutputs")()
        if task is not None:
            if reference is not None:
                raise ValueError("give the controller a reference or a task, not both")
            reference = task_reference(task)
        self.reference = reference
        if reference is not None:
            self.inputs = MEASURED
        # one packed copy in and one unpack out per sample (the inputs are RobotInputs' doubles in order, the
        # outputs its leading fields)
        if ctypes.sizeof(self._in) != 8 * (len(MEASURED) + len(REFERENCE)):
            raise RuntimeError(f"RobotInputs has {ctypes.sizeof(self._in) // 8} doubles, the block "
                               f"{len(MEASURED) + len(REFERENCE)} measured and reference signals")
        if [n for n, _ in self._out._fields_[:len(_OUT_FIELDS)]] != list(_OUT_FIELDS):
            raise RuntimeError(f"RobotOutputs must start with {_OUT_FIELDS}")
        self._in_bytes, self._out_bytes = memoryview(self._in).cast("B"), memoryview(self._out).cast("B")
        self._gather_inputs = operator.itemgetter(*self.input_names)
        self._pack = packing.Struct(f"{len(MEASURED) + len(REFERENCE)}d").pack_into
        self._unpack = packing.Struct(f"{len(self.outputs)}d").unpack_from
        self._output_names = self.output_names
        # the per-sample call: a function object of its own without argtypes, called with arguments built once
        # (ctypes' argtypes conversion cost ~14k instructions a call, the law itself ~6k; callgrind)
        self._step = lib[f"{self._c_kind}_step"]
        self._step.restype = ctypes.c_int
        self._args = (ctypes.byref(self.model), ctypes.byref(self._c_gains), ctypes.byref(self._state),
                      ctypes.byref(self._in), ctypes.c_double(self.sample_time), ctypes.byref(self._out))
        self.parameters = tuple(Port(k, "", "gain", v) for k, v in self.gains.items()) + (
            Port("sample_time", "s", "controller period", self.sample_time),)
        self.reset()

    def _fill_gains(self, c_gains, gains: dict) -> None:
        raise NotImplementedError

    def reset(self) -> None:
        ctypes.memset(ctypes.byref(self._state), 0, ctypes.sizeof(self._state))
        ctypes.memset(ctypes.byref(self._out), 0, ctypes.sizeof(self._out))

    def step(self, t: float, inputs: dict[str, float]) -> dict[str, float]:
        if self.reference is None:
            self._pack(self._in, 0, *self._gather_inputs(inputs))
        else:
            self._pack(self._in, 0, *self._gather_inputs(inputs), *self.reference.values(t))
        status = self._step(*self._args)
        if status:
            what = "measured pose (y1, y2)" if status == 1 else "reference (x_cd, y_cd)"
            raise ValueError(f"{type(self).__name__} at t = {t:.6g} s: the {what} is outside the linkage's "
                             f"reachable range: y = {list(self._in.y)}, reference = {list(self._in.position)}")
        return dict(zip(self._output_names, self._unpack(self._out_bytes)))

    # -- recording --------------------------------------------------------------
    def variables(self, names):
        """Any RobotOutputs field as ``field[k]`` (``error[2]`` is z3, ``joint_gain[0]`` is C1), or an attribute."""
        out = {}
        for n in names:
            field, _, index = n.partition("[")
            if index and hasattr(self._out, field):
                out[n] = getattr(self._out, field)[int(index.rstrip("]"))]
            else:
                out[n] = getattr(self, n)
        return out
