"""The one interface shared by every block of a co-simulation, and generic blocks.

A block maps input signals to output signals at discrete times.  Every
Python block (controllers, references, wrappers around FMUs) subclasses
:class:`Block` and declares:

``inputs``, ``outputs``
    tuples of :class:`Port` (name, unit, description).  Signals are plain
    floats in SI units.
``parameters``
    tuple of :class:`Port` whose ``value`` is set; descriptive metadata for
    reports (a block keeps its working copy of a parameter wherever it likes).
``sample_time``
    period in s at which the block is stepped, or ``None`` to be stepped at
    every communication step of the master.  Between two calls the master
    holds the outputs (zero-order hold).
``direct_feedthrough``
    ``True`` (default): ``step(t, u)`` returns the outputs *at t*, computed
    from the inputs at ``t``.
    ``False``: the outputs at ``t`` do not depend on the inputs at ``t``.
    Then ``step(t, u)`` returns the outputs valid at the *next* sample time
    ``t + sample_time`` and :meth:`Block.initial_outputs` gives the outputs
    at the start time (after :meth:`Block.reset`).  Such a block (a unit
    delay, a co-simulation FMU) breaks algebraic loops.

Blocks hold no global state; everything lives on the instance.
"""

from __future__ import annotations

import bisect
import csv
import math
from dataclasses import dataclass
from os import PathLike
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

__all__ = [
    "Port",
    "Block",
    "check_outputs",
    "Constant",
    "Gain",
    "UnitDelay",
    "Function",
    "Step",
    "Sine",
    "Chirp",
    "TableReference",
    "read_table",
]


@dataclass(frozen=True)
class Port:
    """A named signal (or, with ``value``, a parameter) of a block.

    Attributes:
        name: signal name, unique among the block's inputs or outputs.
        unit: unit string, SI by convention (``"Pa"``, ``"m3/s"``; ``""`` if
            dimensionless or unknown).
        description: free text.
        value: the parameter's value; ``None`` for a signal port.
    """

    name: str
    unit: str = ""
    description: str = ""
    value: Any = None


def _as_ports(items: Iterable[str | Port], what: str) -> tuple[Port, ...]:
    """Turn a sequence of names or Ports into a tuple of Ports, checking names are unique."""
    if isinstance(items, (str, Port)):
        items = (items,)
    ports = tuple(p if isinstance(p, Port) else Port(str(p)) for p in items)
    names = [p.name for p in ports]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"duplicate {what} name(s): {', '.join(dup)}")
    return ports


class Block:
    """Base class of every Python block.

    Subclasses override :meth:`step` (and :meth:`reset` when they have state,
    :meth:`initial_outputs` when ``direct_feedthrough`` is False).  The class
    attributes below are defaults; a subclass may set them per instance.
    """

    inputs: tuple[Port, ...] = ()
    outputs: tuple[Port, ...] = ()
    parameters: tuple[Port, ...] = ()
    sample_time: float | None = None
    """Period in s, an integer multiple of the master's step; None: every step."""
    direct_feedthrough: bool = True

    # -- the contract ------------------------------------------------------
    def reset(self) -> None:
        """Return to the initial state (called by the master before a run)."""

    def step(self, t: float, inputs: dict[str, float]) -> dict[str, float]:
        """Advance the block at time ``t`` (s) with the input values ``inputs``.

        Returns exactly the declared outputs: the values at ``t`` for a
        direct-feedthrough block, at ``t + sample_time`` otherwise.
        """
        raise NotImplementedError(f"{type(self).__name__}.step() is not implemented")

    def initial_outputs(self) -> dict[str, float]:
        """Outputs at the start time, for a block with ``direct_feedthrough=False``."""
        raise NotImplementedError(
            f"{type(self).__name__} has direct_feedthrough=False and must implement initial_outputs()"
        )

    def terminate(self) -> None:
        """Release resources (files, shared libraries).  No-op by default."""

    # -- recording of internal variables -----------------------------------
    def variables(self, names: Sequence[str]) -> dict[str, float]:
        """Values of internal variables for recording; by default the attributes of that name."""
        out = {}
        for n in names:
            try:
                out[n] = getattr(self, n)
            except AttributeError:
                raise KeyError(f"{type(self).__name__} has no variable {n!r} to record") from None
        return out

    def variable_units(self, names: Sequence[str]) -> dict[str, str]:
        """Units of the variables returned by :meth:`variables` (``""`` when unknown)."""
        return {n: "" for n in names}

    # -- helpers -------------------------------------------------------------
    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.outputs)

    def parameter_values(self) -> dict[str, Any]:
        """The declared parameters as ``{name: value}``."""
        return {p.name: p.value for p in self.parameters}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(inputs={self.input_names}, outputs={self.output_names})"


def check_outputs(block: Block, name: str, outputs: Any) -> dict[str, float]:
    """Check that ``outputs`` (returned by ``block``, called ``name``) holds exactly the declared outputs.

    Returns ``outputs``; raises TypeError/ValueError naming the block and the
    missing or extra signals.
    """
    if not isinstance(outputs, Mapping):
        raise TypeError(
            f"block {name!r} ({type(block).__name__}) returned {type(outputs).__name__}, "
            f"expected a dict of outputs {list(block.output_names)}"
        )
    declared = block.output_names
    if outputs.keys() != set(declared):
        missing = [n for n in declared if n not in outputs]
        extra = [n for n in outputs if n not in declared]
        parts = []
        if missing:
            parts.append(f"missing output(s) {missing}")
        if extra:
            parts.append(f"undeclared output(s) {extra}")
        raise ValueError(f"block {name!r} ({type(block).__name__}) returned " + " and ".join(parts))
    return outputs  # type: ignore[return-value]


# ---------------------------------------------------------------------------
# Generic blocks
# ---------------------------------------------------------------------------


class Constant(Block):
    """Output ``y`` = ``value`` at all times."""

    def __init__(self, value: float, unit: str = "", sample_time: float | None = None):
        self.value = float(value)
        self.outputs = (Port("y", unit),)
        self.parameters = (Port("value", unit, "constant output", self.value),)
        self.sample_time = sample_time

    def step(self, t, inputs):
        return {"y": self.value}


class Gain(Block):
    """``y = k * u``."""

    def __init__(self, k: float, unit_in: str = "", unit_out: str = "", sample_time: float | None = None):
        self.k = float(k)
        self.inputs = (Port("u", unit_in),)
        self.outputs = (Port("y", unit_out),)
        self.parameters = (Port("k", "", "gain", self.k),)
        self.sample_time = sample_time

    def step(self, t, inputs):
        return {"y": self.k * inputs["u"]}


class UnitDelay(Block):
    """``y(t_k) = u(t_{k-1})``, ``y(t_0) = initial``: one sample of delay.

    ``direct_feedthrough`` is False, so a loop through a UnitDelay is not an
    algebraic loop.  ``step(t, u)`` stores ``u`` and returns it as the output
    valid at ``t + sample_time``.
    """

    direct_feedthrough = False

    def __init__(self, initial: float = 0.0, unit: str = "", sample_time: float | None = None):
        self.initial = float(initial)
        self.inputs = (Port("u", unit),)
        self.outputs = (Port("y", unit),)
        self.parameters = (Port("initial", unit, "output at the start time", self.initial),)
        self.sample_time = sample_time

    def initial_outputs(self):
        return {"y": self.initial}

    def step(self, t, inputs):
        return {"y": inputs["u"]}


class Function(Block):
    """Wrap a plain stateless function ``f(**inputs)``.

    ``f`` receives the inputs as keyword arguments and returns a float (one
    output), a sequence in the order of ``outputs``, or a dict.

    Example: ``Function(lambda a, b: a - b, inputs=["a", "b"], outputs=["e"])``.
    """

    def __init__(
        self,
        f: Callable[..., Any],
        inputs: Sequence[str | Port],
        outputs: Sequence[str | Port],
        sample_time: float | None = None,
    ):
        if not callable(f):
            raise TypeError(f"Function: f must be callable, got {type(f).__name__}")
        self.f = f
        self.inputs = _as_ports(inputs, "input")
        self.outputs = _as_ports(outputs, "output")
        if not self.outputs:
            raise ValueError("Function: at least one output is required")
        self.sample_time = sample_time
        self._names = self.output_names

    def step(self, t, inputs):
        r = self.f(**inputs)
        if isinstance(r, Mapping):
            return dict(r)
        if len(self._names) == 1 and not isinstance(r, (tuple, list, np.ndarray)):
            return {self._names[0]: r}
        r = list(r)
        if len(r) != len(self._names):
            raise ValueError(
                f"Function {getattr(self.f, '__name__', self.f)!r} returned {len(r)} values "
                f"for {len(self._names)} outputs {list(self._names)}"
            )
        return dict(zip(self._names, r))

    def __repr__(self) -> str:
        return f"Function({getattr(self.f, '__name__', self.f)}, inputs={self.input_names}, outputs={self.output_names})"


# -- reference generators (no inputs, one output "y") -------------------------


class Step(Block):
    """``y = initial`` for ``t < time``, ``final`` for ``t >= time`` (time in s).

    A communication point within 1e-12 relative of ``time`` counts as reached,
    so ``k*h`` rounding never delays the step by one sample.
    """

    def __init__(self, time: float = 0.0, initial: float = 0.0, final: float = 1.0,
                 unit: str = "", sample_time: float | None = None):
        self.time, self.initial, self.final = float(time), float(initial), float(final)
        self._t_switch = self.time - 1e-12 * max(1.0, abs(self.time))
        self.outputs = (Port("y", unit),)
        self.parameters = (
            Port("time", "s", "step time", self.time),
            Port("initial", unit, "value before the step", self.initial),
            Port("final", unit, "value from the step on", self.final),
        )
        self.sample_time = sample_time

    def value(self, t: float) -> float:
        return self.final if t >= self._t_switch else self.initial

    def step(self, t, inputs):
        return {"y": self.value(t)}


class Sine(Block):
    """``y = offset + amplitude * sin(2*pi*frequency_hz*t + phase_deg*pi/180)``."""

    def __init__(self, amplitude: float = 1.0, frequency_hz: float = 1.0, offset: float = 0.0,
                 phase_deg: float = 0.0, unit: str = "", sample_time: float | None = None):
        self.amplitude, self.frequency_hz = float(amplitude), float(frequency_hz)
        self.offset, self.phase_deg = float(offset), float(phase_deg)
        self.outputs = (Port("y", unit),)
        self.parameters = (
            Port("amplitude", unit, "", self.amplitude),
            Port("frequency_hz", "Hz", "", self.frequency_hz),
            Port("offset", unit, "", self.offset),
            Port("phase_deg", "deg", "phase at t = 0", self.phase_deg),
        )
        self.sample_time = sample_time

    def value(self, t: float) -> float:
        w = 2.0 * math.pi * self.frequency_hz
        return self.offset + self.amplitude * math.sin(w * t + math.radians(self.phase_deg))

    def step(self, t, inputs):
        return {"y": self.value(t)}


class Chirp(Block):
    """Linear frequency sweep from ``f0_hz`` at t = 0 to ``f1_hz`` at t = ``duration`` (s).

    ``y = offset + amplitude * sin(phi(t))`` with
    ``phi(t) = 2*pi*(f0*t + (f1 - f0)*t**2 / (2*duration))`` for 0 <= t <= duration;
    after ``duration`` the sine goes on at ``f1_hz`` with continuous phase;
    for t < 0, ``y = offset``.
    """

    def __init__(self, amplitude: float = 1.0, f0_hz: float = 0.1, f1_hz: float = 10.0,
                 duration: float = 10.0, offset: float = 0.0, unit: str = "",
                 sample_time: float | None = None):
        if not duration > 0:
            raise ValueError(f"Chirp: duration must be > 0 s, got {duration}")
        self.amplitude, self.f0_hz, self.f1_hz = float(amplitude), float(f0_hz), float(f1_hz)
        self.duration, self.offset = float(duration), float(offset)
        self.outputs = (Port("y", unit),)
        self.parameters = (
            Port("amplitude", unit, "", self.amplitude),
            Port("f0_hz", "Hz", "frequency at t = 0", self.f0_hz),
            Port("f1_hz", "Hz", "frequency at t = duration", self.f1_hz),
            Port("duration", "s", "sweep duration", self.duration),
            Port("offset", unit, "", self.offset),
        )
        self.sample_time = sample_time

    def phase(self, t: float) -> float:
        """Phase in rad at time t (s)."""
        f0, f1, d = self.f0_hz, self.f1_hz, self.duration
        if t <= d:
            cycles = f0 * t + (f1 - f0) * t * t / (2.0 * d)
        else:
            cycles = f0 * d + (f1 - f0) * d / 2.0 + f1 * (t - d)
        return 2.0 * math.pi * cycles

    def value(self, t: float) -> float:
        if t < 0:
            return self.offset
        return self.offset + self.amplitude * math.sin(self.phase(t))

    def step(self, t, inputs):
        return {"y": self.value(t)}


class TableReference(Block):
    """Piecewise-linear reference through ``(times[i], values[i])``, held constant outside.

    ``times`` (s) must be strictly increasing.
    """

    def __init__(self, times: Sequence[float], values: Sequence[float], unit: str = "",
                 sample_time: float | None = None):
        self.times = np.asarray(times, dtype=float).ravel()
        self.values = np.asarray(values, dtype=float).ravel()
        if self.times.size == 0 or self.times.shape != self.values.shape:
            raise ValueError(
                f"TableReference: times and values must be non-empty and of equal length, "
                f"got {self.times.size} and {self.values.size}"
            )
        if not np.all(np.isfinite(self.times)) or np.any(np.diff(self.times) <= 0):
            raise ValueError("TableReference: times must be finite and strictly increasing")
        self.outputs = (Port("y", unit),)
        self.sample_time = sample_time
        self._t = self.times.tolist()
        self._v = self.values.tolist()

    @classmethod
    def from_csv(cls, path: str | PathLike, time_column: str = "time", value_column: str = "value",
                 unit: str = "", sample_time: float | None = None) -> "TableReference":
        """Load from a CSV file with a header row naming ``time_column`` (s) and ``value_column``.

        Every cell of the two columns must be a finite number and the times strictly increasing: ValueError names
        the file, the row (1 = the first after the header), its line in the file and the column otherwise
        (:func:`read_table`).
        """
        times, values = read_table(path, (time_column, value_column))
        return cls(times, values, unit=unit, sample_time=sample_time)

    def value(self, t: float) -> float:
        ts, vs = self._t, self._v
        if t <= ts[0]:
            return vs[0]
        if t >= ts[-1]:
            return vs[-1]
        i = bisect.bisect_right(ts, t)  # ts[i-1] <= t < ts[i]
        t0, t1 = ts[i - 1], ts[i]
        return vs[i - 1] + (vs[i] - vs[i - 1]) * (t - t0) / (t1 - t0)

    def step(self, t, inputs):
        return {"y": self.value(t)}


def read_table(path: str | PathLike, columns: Sequence[str]) -> tuple[np.ndarray, ...]:
    """The named columns of a CSV file with a header row, as float arrays; every cell a finite number, and the
    first column (the abscissa: time) strictly increasing.

    Raises ValueError naming the file, the row and line, and the column of the first cell that is empty, not a
    number, NaN or infinite, or not above the one before it in the first column; and for a missing column or an
    unreadable file.
    """
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = list(enumerate(csv.reader(f), start=1))
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot read the table: {e}") from None
    lines = [(n, row) for n, row in lines if any(cell.strip() for cell in row)]
    if not lines:
        raise ValueError(f"{path}: empty file, expected a header row naming {list(columns)}")
    header = [c.strip() for c in lines[0][1]]
    missing = [c for c in columns if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}; columns are {header}")
    index = [header.index(c) for c in columns]
    out = [np.empty(len(lines) - 1) for _ in columns]
    for r, (n, row) in enumerate(lines[1:]):
        for j, (c, i) in enumerate(zip(columns, index)):
            text = row[i].strip() if i < len(row) else ""
            where = f"{path}: row {r + 1} (line {n}), column {c!r}"
            try:
                x = float(text)
            except ValueError:
                raise ValueError(f"{where}: {text!r} is not a number") from None
            if not math.isfinite(x):
                raise ValueError(f"{where}: {text} is not a finite number (NaN and infinity are refused)")
            if j == 0 and r > 0 and not x > out[0][r - 1]:
                raise ValueError(f"{where}: {text} is not above the row before ({out[0][r - 1]:g}); the {c!r} "
                                 "column must be strictly increasing")
            out[j][r] = x
    return tuple(out)
