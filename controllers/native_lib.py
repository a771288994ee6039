"""The controllers' compiled step (fmus/build/libcontrollers.so, built from controllers/native/*.c by `make fmus`).

Each force controller's per-sample work (filters, observer, control law, valve inversion) is C code calling the
plant library's own valve, line-friction and cylinder-geometry functions (models/*.c).  This module binds it
through ctypes without mirroring any of its structs: a controller is found by kind (``ctrl_find``), its ports and
parameters are read from its C class table (names, units, ranges, descriptions), its struct is an opaque buffer
set by name (``ctrl_set``), and a sample is one call, ``ctrl_step(class, state, inputs, outputs)``, on
preallocated arrays.  The only struct passed in is the valve table, models/valve.h's ValveTable
(controllers.clib.CValveTable).

:class:`NativeController` is the Block around one C controller; the classes of controllers.smc and
controllers.mss are its subclasses.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any, Mapping, Sequence

from cosim.blocks import Block, Port

from .common import (ACTUATOR_INPUTS, SHARED_OPTIONS_OFF, GainSpec, Plant, check_gain, check_sample_time,
                     plant_from_dict)

__all__ = ["LIBRARY_PATH", "library", "NativeClass", "NativeController", "native_plant", "command_for_rate"]

LIBRARY_PATH = Path(__file__).resolve().parents[1] / "fmus" / "build" / "libcontrollers.so"

_LIB: ctypes.CDLL | None = None

INPUTS, OUTPUTS, PARAMETERS, VARIABLES = range(4)
PREVIEW_INPUT = "F_ref_preview"
"""The input a controller declares when its option preview_s > 0: the reference preview_s ahead (N)."""
_LO_OPEN, _INTEGER, _NYQUIST = 1, 2, 4


def library() -> ctypes.CDLL:
    """libcontrollers.so (loaded once) with its prototypes; FileNotFoundError telling to run ``make fmus``."""
    global _LIB
    if _LIB is None:
        if not LIBRARY_PATH.is_file():
            raise FileNotFoundError(f"{LIBRARY_PATH} not found: the controllers' compiled step lives there. "
                                    f"Build it with `make fmus` in {LIBRARY_PATH.parents[2]}")
        lib = ctypes.CDLL(str(LIBRARY_PATH))
        vp, d, i, s, pd = ctypes.c_void_p, ctypes.c_double, ctypes.c_int, ctypes.c_char_p, ctypes.POINTER(ctypes.c_double)
        for name, res, args in (
                ("ctrl_find", vp, [s]), ("ctrl_size", ctypes.c_size_t, [vp]), ("ctrl_count", i, [vp, i]),
                ("ctrl_name", s, [vp, i, i]), ("ctrl_unit", s, [vp, i, i]), ("ctrl_description", s, [vp, i, i]),
                ("ctrl_range", None, [vp, i, pd, pd, ctypes.POINTER(i)]), ("ctrl_class_description", s, [vp]),
                ("ctrl_init", None, [vp, vp]), ("ctrl_set", i, [vp, vp, s, d]), ("ctrl_get", i, [vp, vp, s, pd]),
                ("ctrl_set_table", None, [vp, vp, vp]), ("ctrl_prepare", i, [vp, vp, s, ctypes.c_size_t]),
                ("ctrl_reset", None, [vp, vp]), ("ctrl_step", None, [vp, vp, vp, vp]),
                ("ctrl_plant_size", ctypes.c_size_t, []), ("ctrl_plant_set", i, [vp, s, d]),
                ("ctrl_plant_get", i, [vp, s, pd]), ("ctrl_plant_set_table", None, [vp, vp]),
                ("ctrl_plant_prepare", None, [vp]), ("ctrl_plant_volumes", None, [vp, d, pd, pd]),
                ("ctrl_derivative_size", ctypes.c_size_t, []), ("ctrl_derivative_init", None, [vp, d, d]),
                ("ctrl_derivative_reset", None, [vp]), ("ctrl_derivative_update", d, [vp, d]),
                ("ctrl_command_for_rate", d, [vp, d, d, d, d, d, d, i, pd, pd]),
                ("ctrl_standard_estimator_size", ctypes.c_size_t, []),
                ("ctrl_standard_estimator_init", None, [vp, vp]), ("ctrl_standard_estimator_reset", None, [vp]),
                ("ctrl_standard_estimator_advance", None, [vp, d, d, d, d, d, pd, pd]),
                ("ctrl_standard_volumes", None, [vp, d, pd, pd]),
                ("ctrl_line_observer_size", ctypes.c_size_t, []), ("ctrl_line_observer_init", None, [vp, vp, i, i]),
                ("ctrl_line_observer_reset", None, [vp]), ("ctrl_line_observer_advance", None, [vp, d, d, d, d]),
                ("ctrl_line_observer_pressures", None, [vp, d, pd, pd]),
                ("ctrl_line_observer_friction", d, [vp, i, d, d]), ("ctrl_line_volumes", None, [vp, d, pd, pd])):
            f = getattr(lib, name)
            f.restype, f.argtypes = res, args
        _LIB = lib
    return _LIB


def native_plant(plant: Plant) -> ctypes.Array:
    """A CtrlPlant (controllers/native/controller.h) filled from ``plant``, prepared; an opaque buffer that the
    estimators of the native library take (keep it alive as long as they are used)."""
    lib = library()
    buf = ctypes.create_string_buffer(lib.ctrl_plant_size())
    for name, value in plant.quantities().items():
        if lib.ctrl_plant_set(buf, name.encode(), value):
            raise KeyError(f"libcontrollers.so does not know the plant quantity {name!r}")
    lib.ctrl_plant_set_table(buf, ctypes.byref(plant.table.c_table))
    lib.ctrl_plant_prepare(buf)
    return buf


class NativeClass:
    """One C controller class (``kind``): its ports and parameters as the C table declares them."""

    def __init__(self, kind: str):
        lib = library()
        self.handle = lib.ctrl_find(kind.encode())
        if not self.handle:
            raise LookupError(f"libcontrollers.so has no controller {kind!r} (rebuild it with `make fmus`)")
        self.kind = kind
        self.size = lib.ctrl_size(self.handle)
        self.description = lib.ctrl_class_description(self.handle).decode()

        def ports(which):
            return tuple(Port(lib.ctrl_name(self.handle, which, k).decode(),
                              lib.ctrl_unit(self.handle, which, k).decode(),
                              lib.ctrl_description(self.handle, which, k).decode())
                         for k in range(lib.ctrl_count(self.handle, which)))

        self.inputs, self.outputs = ports(INPUTS), ports(OUTPUTS)
        self.parameters, self.variables = ports(PARAMETERS), ports(VARIABLES)
        if tuple(p.name for p in self.inputs) != (*ACTUATOR_INPUTS, PREVIEW_INPUT):
            raise RuntimeError(f"libcontrollers.so {kind}: inputs {[p.name for p in self.inputs]} are not "
                               f"{[*ACTUATOR_INPUTS, PREVIEW_INPUT]} (a stale build? run `make fmus`)")
        self._ranges = []
        for k in range(len(self.parameters)):
            lo, hi, flags = ctypes.c_double(), ctypes.c_double(), ctypes.c_int()
            lib.ctrl_range(self.handle, k, ctypes.byref(lo), ctypes.byref(hi), ctypes.byref(flags))
            self._ranges.append((lo.value, hi.value, flags.value))

    def gain_specs(self, sample_time: float) -> tuple[GainSpec, ...]:
        """The parameters as GainSpec, the Nyquist frequency resolved for ``sample_time`` (s)."""
        specs = []
        for port, (lo, hi, flags) in zip(self.parameters, self._ranges):
            specs.append(GainSpec(port.name, port.unit, lo, 0.5 / sample_time if flags & _NYQUIST else hi,
                                  bool(flags & _LO_OPEN), bool(flags & _INTEGER), port.description))
        return tuple(specs)


_CLASSES: dict[str, NativeClass] = {}


def native_class(kind: str) -> NativeClass:
    if kind not in _CLASSES:
        _CLASSES[kind] = NativeClass(kind)
    return _CLASSES[kind]


class NativeController(Block):
    """A force controller whose step is compiled C (controllers/native/), as a cosim Block.

    Subclasses set ``kind`` (the C class), ``plant`` (the plant contract, "actuator"), ``description``, and
    implement ``default_gains(plant, sample_time)`` (a classmethod) and, when the plant data need a narrower
    range than the FMU's, ``NARROWED`` ({name: (low, high, reason)}).

    Args:
        plant: physical parameters, SI, named as the FMU's (controllers.common.KNOWN; defaults from the FMU;
            ``line_length`` sets both lines unless ``line_a_length`` / ``line_b_length`` are given).
        gains: gains and options by name (:meth:`gain_specs`); missing ones take ``default_gains``; an unknown
            name is an error.
        sample_time: controller period, s (1e-5 ... 0.01).
    """

    plant = "actuator"
    kind = ""
    description = ""
    NARROWED: Mapping[str, tuple[float, float, str]] = {}
    PAPER_OPTIONS: Mapping[str, float] = SHARED_OPTIONS_OFF
    """The values of the options added to the paper's laws that switch them off (the laws as published, with
    the documented corrections of the module docstrings): what tests/data/controllers_reference* was recorded
    with (controllers/native/shaping.h)."""

    @classmethod
    def paper_options(cls) -> dict:
        return dict(cls.PAPER_OPTIONS)

    @classmethod
    def gain_specs(cls, sample_time: float = 1e-3) -> tuple[GainSpec, ...]:
        """Every gain and option: name, unit, valid range, description (what a tuner may set)."""
        return native_class(cls.kind).gain_specs(check_sample_time(sample_time))

    @classmethod
    def default_gains(cls, plant: Mapping[str, Any] | None, sample_time: float) -> dict:
        raise NotImplementedError

    def __init__(self, plant: Mapping[str, Any] | None = None, gains: Mapping[str, Any] | None = None,
                 sample_time: float = 1e-3):
        native = native_class(self.kind)
        self.sample_time = check_sample_time(sample_time)
        self.plant_data = plant_from_dict(plant, self.NARROWED)
        specs = native.gain_specs(self.sample_time)
        given = dict(gains or {})
        unknown = sorted(set(given) - {s.name for s in specs})
        if unknown:
            raise ValueError(f"unknown gain(s) {unknown} of {self.kind}; known: {[s.name for s in specs]}")
        merged = self.resolve_gains(dict(type(self).default_gains(plant, self.sample_time), **given))
        self.gains = {s.name: check_gain(merged, s) for s in specs}
        self.preview_s = float(self.gains.get("preview_s", 0.0))
        self.inputs = native.inputs if self.preview_s > 0 else native.inputs[:len(ACTUATOR_INPUTS)]
        self.outputs = native.outputs
        self.parameters = self.plant_data.ports() + tuple(
            Port(p.name, p.unit, p.description, self.gains[p.name]) for p in native.parameters) + (
            Port("sample_time", "s", "controller period", self.sample_time),)

        lib = self._lib = library()
        self._class = native.handle
        self._state = ctypes.create_string_buffer(native.size)
        lib.ctrl_init(self._class, self._state)
        for name, value in [*self.plant_data.quantities().items(), *self.gains.items(),
                            ("sample_time", self.sample_time)]:
            if lib.ctrl_set(self._class, self._state, name.encode(), float(value)):
                raise KeyError(f"libcontrollers.so {self.kind} does not know {name!r} (a stale build? run `make fmus`)")
        lib.ctrl_set_table(self._class, self._state, ctypes.byref(self.plant_data.table.c_table))
        message = ctypes.create_string_buffer(256)
        if lib.ctrl_prepare(self._class, self._state, message, 256):
            raise ValueError(f"{self.kind}: {message.value.decode()}")
        self._input_names = tuple(p.name for p in self.inputs)
        self._output_names = tuple(p.name for p in self.outputs)
        self._in = (ctypes.c_double * len(native.inputs))()
        self._out = (ctypes.c_double * len(self.outputs))()
        # the one call per sample: a prototype-free copy of ctrl_step on ready-made pointers (ctypes converts
        # nothing then; about half the cost of a call through argtypes)
        self._step = type(lib.ctrl_step)(("ctrl_step", lib))
        self._step.restype = None
        self._step_args = tuple(ctypes.c_void_p(a) for a in (
            self._class, ctypes.addressof(self._state), ctypes.addressof(self._in), ctypes.addressof(self._out)))
        self._in_view = memoryview(self._in).cast("B").cast("d")  # element access without ctypes' conversions
        self._out_view = memoryview(self._out).cast("B").cast("d")
        self._value = ctypes.c_double()
        self._native_variables = {p.name: p.unit for p in (*native.variables, *native.parameters)}

    def resolve_gains(self, gains: dict) -> dict:
        """Gains whose value depends on the plant data (``self.plant_data``), resolved; default: as they are."""
        return gains

    def reset(self) -> None:
        self._lib.ctrl_reset(self._class, self._state)

    def step(self, t: float, inputs: dict[str, float]) -> dict[str, float]:
        buf = self._in_view
        buf[0] = inputs["F_ref"]
        buf[1] = inputs["p_valve_a"]
        buf[2] = inputs["p_valve_b"]
        buf[3] = inputs["x_piston"]
        buf[4] = inputs["F_load"]
        buf[5] = inputs["F_ref_preview"] if self.preview_s > 0 else buf[0]
        self._step(*self._step_args)
        return dict(zip(self._output_names, self._out_view))

    def get(self, name: str) -> float:
        """A parameter, internal variable (e.g. ``e1``, ``w1``, ``G``) or plant quantity of the C struct."""
        if self._lib.ctrl_get(self._class, self._state, name.encode(), ctypes.byref(self._value)):
            raise KeyError(f"{type(self).__name__} has no variable {name!r} to record")
        return self._value.value

    def variables(self, names: Sequence[str]) -> dict[str, float]:
        return {n: self.get(n) for n in names}

    def variable_units(self, names: Sequence[str]) -> dict[str, str]:
        return {n: self._native_variables.get(n, "") for n in names}


def command_for_rate(plant: Plant, rate: float, w_a: float, w_b: float, p_a: float, p_b: float,
                     u_prev: float = 0.0, leak: bool = True) -> tuple[float, float, float]:
    """The controllers' valve inversion (controllers/native/valve_inverse.h): the command u in [-1, 1] whose
    port flows give ``w_a mdot_a - w_b mdot_b = rate`` (N/s) at port pressures p_a, p_b (Pa) with the plant's
    supply, exhaust and table; returns (u, signed conductance asked for in m3/(s Pa), psi_T)."""
    lib = library()
    C, psi_T = ctypes.c_double(), ctypes.c_double()
    u = lib.ctrl_command_for_rate(native_plant(plant), rate, w_a, w_b, p_a, p_b, u_prev, int(bool(leak)),
                                  ctypes.byref(C), ctypes.byref(psi_T))
    return u, C.value, psi_T.value
