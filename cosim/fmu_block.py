"""An FMI 2.0 co-simulation FMU as a :class:`cosim.blocks.Block`, through fmpy's low-level API.

Step semantics (``direct_feedthrough = False``)
-----------------------------------------------
* ``reset()`` (re)initializes the FMU at t = 0: parameters are set, then
  setupExperiment / enter- / exitInitializationMode; ``initial_outputs()``
  are the outputs read right after initialization (the values at t = 0).
* ``step(t, inputs)`` sets all inputs (one setReal), calls
  ``doStep(t, step_size)`` and returns the outputs read (one getReal) at the
  end of that step, i.e. the values at ``t + step_size``.
* So the outputs the master shows at ``t_k`` were computed by the doStep that
  ended at ``t_k``, with the inputs held over ``[t_k - step_size, t_k)``; the
  inputs at ``t_k`` only influence outputs from ``t_k + step_size`` on.  That
  one-step lag is why an FMU breaks algebraic loops.

``sample_time`` equals ``step_size``; the master requires it to be an integer
multiple of its communication step.
"""

from __future__ import annotations

import collections
import difflib
import logging
import os
import shutil
import weakref
from os import PathLike
from typing import Callable, Mapping, Sequence

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Boolean,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)

from .blocks import Block, Port

__all__ = ["FMUBlock", "FMUError"]

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
_LEVEL = [logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL, logging.INFO]
_CTYPE = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}
_log = logging.getLogger("cosim.fmu")

LogCallback = Callable[[str, int, str, str], None]
"""``log_callback(instance_name, status, category, message)``; status 0..5 = OK..Pending."""


class FMUError(RuntimeError):
    """An FMI call returned Discard, Error or Fatal.

    Attributes:
        time: communication point (s) of the failing call.
        log: the last messages the FMU logged, as ``"[Status] category: message"``.
    """

    def __init__(self, message: str, time: float, log: Sequence[str] = ()):
        self.time = time
        self.log = list(log)
        text = f"{message} (t = {time:.9g} s)"
        if self.log:
            text += "; last FMU messages:\n  " + "\n  ".join(self.log)
        super().__init__(text)


def logging_callbacks(on_log) -> fmi2CallbackFunctions:
    """fmi2CallbackFunctions whose logger calls ``on_log(env, instance_name, status, category, message)``
    (bytes). Keep a reference while the FMU lives.

    The message is the logger's format string with '%%' undone: this project's FMUs pass the whole text that way.
    An FMU that passes variadic arguments shows its raw format. fmpy's native logger proxy, which formats them, is
    not used: it keeps one global target, so with several FMUs every message reached the last one's callback and,
    once that callback was freed, crashed the process."""

    def logger(env, instance_name, status, category, message):
        on_log(env, instance_name, status, category, (message or b"").replace(b"%%", b"%"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    return callbacks


def _unit(v) -> str:
    if v.unit:
        return v.unit
    if v.declaredType is not None and v.declaredType.unit:
        return v.declaredType.unit
    return ""


class FMUBlock(Block):
    """A co-simulation FMU (FMI 2.0) as a non-feedthrough block.

    Args:
        name: instance name (used in log messages and errors).
        fmu_path: path of the .fmu file.
        parameters: start values set before initialization, ``{name: value}``;
            Real, Integer and Boolean variables.
        inputs: Real input variables (default: every Real causality="input" variable).
        outputs: Real variables returned by ``step`` (default: every Real causality="output"
            variable); any Real variable may be listed.
        step_size: doStep size in s; also the block's ``sample_time``.
        tolerance: passed to setupExperiment (None: FMU's default).
        log_callback: receives the FMU's log messages (see :data:`LogCallback`);
            default: the ``cosim.fmu`` Python logger at the matching level.
        debug_logging: the loggingOn flag of fmi2Instantiate.

    Raises:
        ValueError: unknown or unsuitable variable names (with close matches),
            an FMU without co-simulation.
    """

    direct_feedthrough = False

    def __init__(
        self,
        name: str,
        fmu_path: str | PathLike,
        parameters: Mapping[str, float | int | bool] | None = None,
        inputs: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
        step_size: float = 1e-3,
        tolerance: float | None = None,
        log_callback: LogCallback | None = None,
        debug_logging: bool = False,
    ):
        self.name = name
        self.fmu_path = os.fspath(fmu_path)
        if not step_size > 0:
            raise ValueError(f"FMU {name!r}: step_size must be > 0 s, got {step_size!r}")
        self.step_size = self.sample_time = float(step_size)
        self.tolerance = tolerance
        self._log_callback = log_callback
        self._messages: collections.deque[str] = collections.deque(maxlen=20)

        md = fmpy.read_model_description(self.fmu_path)
        if md.coSimulation is None:
            raise ValueError(f"FMU {name!r} ({self.fmu_path}) does not support co-simulation")
        self.model_description = md
        self._vars = {v.name: v for v in md.modelVariables}

        if inputs is None:
            inputs = [v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
        if outputs is None:
            outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        in_vars = [self._var(n, "input") for n in inputs]
        out_vars = [self._var(n, "output") for n in outputs]
        for v in in_vars:
            if v.causality != "input":
                raise ValueError(f"FMU {name!r}: {v.name!r} has causality {v.causality!r}, not 'input'")
        for v in in_vars + out_vars:
            if v.type != "Real":
                raise ValueError(f"FMU {name!r}: {v.name!r} is {v.type}; inputs and outputs must be Real")
        self.inputs = tuple(Port(v.name, _unit(v), v.description or "") for v in in_vars)
        self.outputs = tuple(Port(v.name, _unit(v), v.description or "") for v in out_vars)

        # parameters grouped by type, value references resolved once
        self._params: dict[str, tuple[list[int], list]] = {"Real": ([], []), "Integer": ([], []), "Boolean": ([], [])}
        plist = []
        for pname, value in (parameters or {}).items():
            v = self._var(pname, "parameter")
            if v.variability == "constant" or not (
                v.causality in ("parameter", "input") or v.initial in ("exact", "approx")
            ):
                raise ValueError(f"FMU {name!r}: {pname!r} (causality {v.causality!r}, "
                                 f"variability {v.variability!r}) cannot be set before initialization")
            if v.type not in self._params:
                raise ValueError(f"FMU {name!r}: parameter {pname!r} is {v.type}; only Real, Integer, Boolean")
            if v.type == "Integer":
                if isinstance(value, bool) or int(value) != value:
                    raise ValueError(f"FMU {name!r}: Integer parameter {pname!r} got non-integer {value!r}")
                value = int(value)
            elif v.type == "Boolean":
                value = bool(value)
            else:
                value = float(value)
            self._params[v.type][0].append(v.valueReference)
            self._params[v.type][1].append(value)
            plist.append(Port(pname, _unit(v), v.description or "", value))
        self.parameters = tuple(plist)

        # pre-built ctypes arrays: one setReal / getReal per step
        self._in_names = [p.name for p in self.inputs]
        self._out_names = [p.name for p in self.outputs]
        self._nin, self._nout = len(in_vars), len(out_vars)
        self._in_vr = (fmi2ValueReference * self._nin)(*[v.valueReference for v in in_vars])
        self._in_val = (fmi2Real * self._nin)()
        self._out_vr = (fmi2ValueReference * self._nout)(*[v.valueReference for v in out_vars])
        self._out_val = (fmi2Real * self._nout)()
        self._var_cache: dict[tuple[str, ...], list] = {}

        self._fmu: FMU2Slave | None = None
        self._initialized = False
        self._unzipdir = fmpy.extract(self.fmu_path)
        # safety net if terminate() is never called: remove the extracted files
        self._cleanup = weakref.finalize(self, shutil.rmtree, self._unzipdir, True)
        try:
            self._callbacks = logging_callbacks(self._on_log)
            self._fmu = FMU2Slave(
                guid=md.guid,
                unzipDirectory=self._unzipdir,
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=name,
            )
            self._fmu.instantiate(callbacks=self._callbacks, loggingOn=debug_logging)
            self._comp = self._fmu.component
            # raw ctypes functions (argtypes set by fmpy) for the per-step calls
            self._set_real = self._fmu._functions["fmi2SetReal"]
            self._get_real = self._fmu._functions["fmi2GetReal"]
            self._do_step = self._fmu._functions["fmi2DoStep"]
            self.reset()
        except BaseException:
            self.terminate()
            raise

    # -- helpers -------------------------------------------------------------
    def _var(self, vname: str, role: str):
        try:
            return self._vars[vname]
        except KeyError:
            close = difflib.get_close_matches(vname, self._vars, n=5)
            hint = f"; close matches: {close}" if close else ""
            raise ValueError(f"FMU {self.name!r} ({os.path.basename(self.fmu_path)}) has no variable "
                             f"{vname!r} (requested as {role}){hint}") from None

    def _on_log(self, env, instance_name, status, category, message) -> None:
        try:
            inst = instance_name.decode("utf-8", "replace") if instance_name else self.name
            cat = category.decode("utf-8", "replace") if category else ""
            msg = message.decode("utf-8", "replace") if message else ""
            label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
            self._messages.append(f"[{label}] {cat}: {msg}")
            if self._log_callback is not None:
                self._log_callback(inst, status, cat, msg)
            else:
                level = _LEVEL[status] if 0 <= status < len(_LEVEL) else logging.ERROR
                _log.log(level, "%s [%s] %s", inst, cat, msg)
        except Exception:  # never let an exception cross the C boundary
            _log.exception("FMU %s: error in log callback", self.name)

    def _fail(self, function: str, status: int, t: float) -> FMUError:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else "illegal status"
        return FMUError(f"FMU {self.name!r}: {function} returned {status} ({label})", t, self._messages)

    @property
    def log_messages(self) -> list[str]:
        """The last messages logged by the FMU (at most 20)."""
        return list(self._messages)

    @property
    def unzip_directory(self) -> str | None:
        """Where the FMU is extracted (None after terminate())."""
        return None if self._unzipdir is None else os.fspath(self._unzipdir)

    # -- Block contract --------------------------------------------------------
    def reset(self) -> None:
        """(Re)initialize at t = 0 with the constructor's parameters."""
        if self._fmu is None:
            raise RuntimeError(f"FMU {self.name!r} has been terminated")
        fmu = self._fmu
        try:
            if self._initialized:
                fmu.reset()
                self._initialized = False
            for typ, (vrs, vals) in self._params.items():
                if vrs:
                    getattr(fmu, "set" + typ)(vrs, vals)
            fmu.setupExperiment(tolerance=self.tolerance, startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            self._initialized = True
            if self._nout:
                fmu.fmi2GetReal(self._comp, self._out_vr, self._nout, self._out_val)
        except FMICallException as e:
            raise self._fail(e.function, e.status, 0.0) from None
        self._initial = dict(zip(self._out_names, self._out_val))

    def initial_outputs(self) -> dict[str, float]:
        """Outputs at t = 0, after initialization."""
        return dict(self._initial)

    def step(self, t: float, inputs: dict[str, float]) -> dict[str, float]:
        """Set ``inputs``, doStep(t, step_size); return the outputs at ``t + step_size``."""
        if self._fmu is None:
            raise RuntimeError(f"FMU {self.name!r} has been terminated")
        comp = self._comp
        if self._nin:
            self._in_val[:] = [inputs[n] for n in self._in_names]
            s = self._set_real(comp, self._in_vr, self._nin, self._in_val)
            if s > 1:
                raise self._fail("fmi2SetReal", s, t)
        s = self._do_step(comp, t, self.step_size, 1)
        if s > 1:
            raise self._fail("fmi2DoStep", s, t)
        if self._nout:
            s = self._get_real(comp, self._out_vr, self._nout, self._out_val)
            if s > 1:
                raise self._fail("fmi2GetReal", s, t)
        return dict(zip(self._out_names, self._out_val))

    def variables(self, names: Sequence[str]) -> dict[str, float]:
        """Current values of any variables (Real, Integer, Boolean) of the FMU, by name."""
        key = tuple(names)
        groups = self._var_cache.get(key)
        if groups is None:
            by_type: dict[str, tuple[list[str], list[int]]] = {}
            for n in key:
                v = self._var(n, "recorded variable")
                if v.type not in _CTYPE:
                    raise ValueError(f"FMU {self.name!r}: cannot record {n!r} of type {v.type}")
                by_type.setdefault(v.type, ([], []))
                by_type[v.type][0].append(n)
                by_type[v.type][1].append(v.valueReference)
            groups = []
            for typ, (ns, vrs) in by_type.items():
                fname = "fmi2Get" + typ
                groups.append((fname, self._fmu._functions[fname], ns, len(vrs),
                               (fmi2ValueReference * len(vrs))(*vrs), (_CTYPE[typ] * len(vrs))(),
                               typ == "Boolean"))
            self._var_cache[key] = groups
        out: dict[str, float] = {}
        for fname, get, ns, n, vr, val, is_bool in groups:
            s = get(self._comp, vr, n, val)
            if s > 1:
                raise self._fail(fname, s, float("nan"))
            out.update(zip(ns, map(bool, val) if is_bool else val))
        return out

    def variable_units(self, names: Sequence[str]) -> dict[str, str]:
        return {n: _unit(self._var(n, "recorded variable")) for n in names}

    def terminate(self) -> None:
        """Terminate and free the instance, unload the library, remove the extracted files."""
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            try:
                if self._initialized and fmu.component is not None:
                    try:
                        fmu.terminate()
                    except FMICallException:
                        pass
                if fmu.component is not None:
                    fmu.freeInstance()
                else:
                    fmu.freeLibrary()
            finally:
                self._initialized = False
        if self._unzipdir is not None:
            self._cleanup()  # rmtree, once
            self._unzipdir = None

    def __enter__(self) -> "FMUBlock":
        return self

    def __exit__(self, *exc) -> None:
        self.terminate()

    def __repr__(self) -> str:
        return (f"FMUBlock({self.name!r}, {os.path.basename(self.fmu_path)!r}, "
                f"inputs={self._in_names}, outputs={self._out_names}, step_size={self.step_size})")
