"""A co-simulation FMU (FMI 2.0 or 3.0) as a :class:`cosim.blocks.Block`, through fmpy's public API.

Step semantics (``direct_feedthrough = False``)
-----------------------------------------------
* ``reset()`` (re)initializes the FMU at t = 0: parameters are set, then the FMU is initialized (FMI 2.0:
  setupExperiment / enter- / exitInitializationMode; FMI 3.0: enter- / exitInitializationMode, structural
  parameters first in Configuration Mode); ``initial_outputs()`` are the outputs read right after
  initialization (the values at t = 0).
* ``step(t, inputs)`` sets all inputs (one set call), calls ``doStep(t, step_size)`` and returns the outputs
  read (one get call) at the end of that step, i.e. the values at ``t + step_size``.
* So the outputs the master shows at ``t_k`` were computed by the doStep that ended at ``t_k``, with the inputs
  held over ``[t_k - step_size, t_k)``; the inputs at ``t_k`` only influence outputs from ``t_k + step_size`` on.
  That one-step lag is why an FMU breaks algebraic loops.

``sample_time`` equals ``step_size``; the master requires it to be an integer multiple of its communication step.
The FMI version comes from the model description (:mod:`cosim.fmi_backends`).

An FMU that cannot be used at all -- no binary for this platform, a truncated or foreign binary (checked before it
is loaded, see :mod:`cosim.binary_check`), a library that does not load, an instance the FMU refuses to create
(e.g. a GUID that does not match the binary) -- raises :class:`FMULoadError`, one line naming the FMU file, the
cause and the FMU's own log message.  The unpacked files live in the temporary directory (:mod:`cosim.extraction`).
"""

from __future__ import annotations

import collections
import difflib
import logging
import os
from os import PathLike
from typing import Callable, Mapping, Sequence

import fmpy
from fmpy.fmi1 import FMICallException

from .binary_check import BinaryError, check_shared_library, probe_load
from .blocks import Block, Port
from .extraction import Extraction
from .fmi_backends import StepRefused, backend_class
from .fmi_backends import logging_callbacks  # noqa: F401  (cosim.linear imports it from here)
from .fmu_description import kind_of, unit_of

__all__ = ["FMUBlock", "FMUError", "FMULoadError"]

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
_LEVEL = [logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL, logging.INFO]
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


class FMULoadError(RuntimeError):
    """The FMU cannot be used at all (see the module docstring); a one-line message.

    Attributes:
        fmu_path: the .fmu file.
        log: the messages the FMU logged, if it got that far.
    """

    def __init__(self, fmu_path: str, cause: str, log: Sequence[str] = ()):
        self.fmu_path, self.cause, self.log = fmu_path, cause, list(log)
        super().__init__(f"FMU {fmu_path}: {cause}")


def _convert(kind: str, value, what: str):
    if kind == "Integer":
        if isinstance(value, bool) or int(value) != value:
            raise ValueError(f"Integer parameter {what} got non-integer {value!r}")
        return int(value)
    if kind == "Boolean":
        return bool(value)
    if kind == "String":
        if not isinstance(value, str):
            raise ValueError(f"String parameter {what} got {type(value).__name__} {value!r}")
        return value.encode("utf-8")
    return float(value)


class FMUBlock(Block):
    """A co-simulation FMU (FMI 2.0 or 3.0) as a non-feedthrough block.

    Args:
        name: instance name (used in log messages and errors).
        fmu_path: path of the .fmu file.
        parameters: start values set before initialization, ``{name: value}``; Real, Integer, Boolean and
            String variables (any FMI 3.0 float / integer type).
        inputs: Real input variables (default: every Real causality="input" variable).
        outputs: Real variables returned by ``step`` (default: every Real causality="output" variable); any
            Real variable may be listed.
        step_size: doStep size in s; also the block's ``sample_time``.
        tolerance: passed to the FMU's initialization (None: FMU's default).
        log_callback: receives the FMU's log messages (see :data:`LogCallback`); default: the ``cosim.fmu``
            Python logger at the matching level.
        debug_logging: the loggingOn flag of the instantiate call.
        on_discard: what a doStep that returns Discard does: ``"raise"`` (FMUError, the default) or ``"hold"``
            (the step counts in :attr:`discards` and returns the outputs the FMU holds; for the rig adapter, whose
            Discard is a measurement that missed its deadline and which goes on at the next step).

    Raises:
        ValueError: unknown or unsuitable variable names (with close matches), an FMU without co-simulation.
        FMULoadError: the FMU cannot be loaded or instantiated.
        FMUError: the FMU rejects its parameters at initialization.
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
        on_discard: str = "raise",
    ):
        self.name = name
        self.fmu_path = os.fspath(fmu_path)
        if not step_size > 0:
            raise ValueError(f"FMU {name!r}: step_size must be > 0 s, got {step_size!r}")
        self.step_size = self.sample_time = float(step_size)
        self.tolerance = tolerance
        self._log_callback = log_callback
        self._debug_logging = debug_logging
        if on_discard not in ("raise", "hold"):
            raise ValueError(f"FMU {name!r}: on_discard must be 'raise' or 'hold', got {on_discard!r}")
        self.discards = 0
        """doSteps that returned Discard and were held (on_discard="hold")."""
        self._messages: collections.deque[str] = collections.deque(maxlen=20)

        try:
            md = fmpy.read_model_description(self.fmu_path)
        except Exception as e:
            raise FMULoadError(self.fmu_path, f"cannot read the model description: {e}") from None
        if md.coSimulation is None:
            raise ValueError(f"FMU {name!r} ({self.fmu_path}) does not support co-simulation")
        self.model_description = md
        self._backend_class = backend_class(md)
        self._vars = {v.name: v for v in md.modelVariables}

        if inputs is None:
            inputs = [v.name for v in md.modelVariables if v.causality == "input" and kind_of(v.type) == "Real"]
        if outputs is None:
            outputs = [v.name for v in md.modelVariables if v.causality == "output" and kind_of(v.type) == "Real"]
        in_vars = [self._var(n, "input") for n in inputs]
        out_vars = [self._var(n, "output") for n in outputs]
        for v in in_vars:
            if v.causality != "input":
                raise ValueError(f"FMU {name!r}: {v.name!r} has causality {v.causality!r}, not 'input'")
        for v in in_vars + out_vars:
            if v.type not in ("Real", "Float64"):
                raise ValueError(f"FMU {name!r}: {v.name!r} is {v.type}; inputs and outputs must be Real (Float64)")
        self.inputs = tuple(Port(v.name, unit_of(v), v.description or "") for v in in_vars)
        self.outputs = tuple(Port(v.name, unit_of(v), v.description or "") for v in out_vars)
        self._in_names = [p.name for p in self.inputs]
        self._out_names = [p.name for p in self.outputs]
        self._in_vrs = [v.valueReference for v in in_vars]
        self._out_vrs = [v.valueReference for v in out_vars]
        self.set_parameters(parameters or {})
        self._var_cache: dict[tuple[str, ...], list] = {}

        self._backend = None
        self._initialized = False
        self._files = Extraction(self.fmu_path)
        try:
            self._backend = self._load()
            self._step = self._backend.stepper(self._in_vrs, self._out_vrs,
                                               self._count_discard if on_discard == "hold" else None)
            self._read_outputs = self._backend.getter("Real", self._group("Real", "Float64"), self._out_vrs)
            self.reset()
        except BaseException:
            self.terminate()
            raise

    # -- loading -----------------------------------------------------------------
    def _load(self):
        """The instantiated backend; FMULoadError with the cause when the binary or the instance fails."""
        md, cls = self.model_description, self._backend_class
        ident = md.coSimulation.modelIdentifier
        rel = f"binaries/{cls.platform_dir}/{ident}{fmpy.sharedLibraryExtension}"
        library = self._files.path / rel
        if not library.is_file():
            have = sorted(p.name for p in (self._files.path / "binaries").glob("*") if p.is_dir())
            raise FMULoadError(self.fmu_path, f"no binary for this platform: {rel} is missing (binaries in the FMU: "
                                              f"{', '.join(have) if have else 'none'})")
        try:
            check_shared_library(library)
            probe_load(library)
        except BinaryError as e:
            raise FMULoadError(self.fmu_path, f"{rel} {e} (rebuild or replace the FMU)") from None
        try:
            backend = cls.load(md, self._files.path, self.name)
        except Exception as e:
            raise FMULoadError(self.fmu_path, f"cannot load {rel}: {e}") from None
        try:
            backend.instantiate(self._on_log, self._debug_logging)
        except Exception:
            backend.free()
            said = "; ".join(m.split(": ", 1)[-1] for m in self._messages) or "the FMU logged no message"
            raise FMULoadError(self.fmu_path, f"{cls.instantiate_function} failed: {said}", self._messages) from None
        return backend

    # -- parameters ----------------------------------------------------------------
    def _group(self, kind: str, fmi_type: str) -> str:
        return self._backend_class.group_key(kind, fmi_type)

    def set_parameters(self, parameters: Mapping[str, float | int | bool]) -> None:
        """Replace the parameters set at the next :meth:`reset` (a long-lived instance reused for another case)."""
        groups: dict[tuple[str, str], tuple[list[int], list]] = {}
        ports = []
        for pname, value in parameters.items():
            v = self._var(pname, "parameter")
            if v.variability == "constant" or not (
                v.causality in ("parameter", "structuralParameter", "input") or v.initial in ("exact", "approx")
            ):
                raise ValueError(f"FMU {self.name!r}: {pname!r} (causality {v.causality!r}, "
                                 f"variability {v.variability!r}) cannot be set before initialization")
            kind = kind_of(v.type)
            if kind not in ("Real", "Integer", "Boolean", "String"):
                raise ValueError(f"FMU {self.name!r}: parameter {pname!r} is {v.type}; only Real, Integer, "
                                 "Boolean, String")
            try:
                value = _convert(kind, value, repr(pname))
            except ValueError as e:
                raise ValueError(f"FMU {self.name!r}: {e}") from None
            vrs, values = groups.setdefault((self._group(kind, v.type), v.causality), ([], []))
            vrs.append(v.valueReference)
            values.append(value)
            ports.append(Port(pname, unit_of(v), v.description or "", value))
        self._params = groups
        self.parameters = tuple(ports)

    def _count_discard(self) -> None:
        self.discards += 1

    # -- helpers -------------------------------------------------------------
    def _var(self, vname: str, role: str):
        try:
            return self._vars[vname]
        except KeyError:
            close = difflib.get_close_matches(vname, self._vars, n=5)
            hint = f"; close matches: {close}" if close else ""
            raise ValueError(f"FMU {self.name!r} ({os.path.basename(self.fmu_path)}) has no variable "
                             f"{vname!r} (requested as {role}){hint}") from None

    def _on_log(self, status: int, category: str, message: str) -> None:
        try:
            label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
            self._messages.append(f"[{label}] {category}: {message}")
            if self._log_callback is not None:
                self._log_callback(self.name, status, category, message)
            else:
                level = _LEVEL[status] if 0 <= status < len(_LEVEL) else logging.ERROR
                _log.log(level, "%s [%s] %s", self.name, category, message)
        except Exception:  # never let an exception cross the C boundary
            _log.exception("FMU %s: error in log callback", self.name)

    def _fail(self, function: str, status: int, t: float) -> FMUError:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else "illegal status"
        return FMUError(f"FMU {self.name!r}: {function} returned {status} ({label})", t, self._messages)

    @property
    def fmi_version(self) -> str:
        """"2.0" or "3.0"."""
        return self._backend_class.fmi_version

    @property
    def log_messages(self) -> list[str]:
        """The last messages logged by the FMU (at most 20)."""
        return list(self._messages)

    @property
    def unzip_directory(self) -> str | None:
        """Where the FMU is extracted (None after terminate())."""
        return None if self._files is None else os.fspath(self._files.path)

    # -- Block contract --------------------------------------------------------
    def reset(self) -> None:
        """(Re)initialize at t = 0 with the current parameters."""
        if self._backend is None:
            raise RuntimeError(f"FMU {self.name!r} has been terminated")
        b = self._backend
        try:
            if self._initialized:
                b.reset()
                self._initialized = False
            b.set_parameters(self._params)
            b.initialize(self.tolerance, 0.0)
            self._initialized = True
            values = self._read_outputs() if self._out_vrs else []
        except FMICallException as e:
            raise self._fail(e.function, e.status, 0.0) from None
        self._initial = dict(zip(self._out_names, values))

    def initial_outputs(self) -> dict[str, float]:
        """Outputs at t = 0, after initialization."""
        return dict(self._initial)

    def step(self, t: float, inputs: dict[str, float]) -> dict[str, float]:
        """Set ``inputs``, doStep(t, step_size); return the outputs at ``t + step_size``."""
        if self._backend is None:
            raise RuntimeError(f"FMU {self.name!r} has been terminated")
        try:
            out = self._step(t, self.step_size, [inputs[n] for n in self._in_names])
        except FMICallException as e:
            raise self._fail(e.function, e.status, t) from None
        except StepRefused as e:
            raise FMUError(f"FMU {self.name!r}: {e}", t, self._messages) from None
        return dict(zip(self._out_names, out))

    def variables(self, names: Sequence[str]) -> dict[str, float]:
        """Current values of any variables (Real, Integer, Boolean) of the FMU, by name."""
        key = tuple(names)
        groups = self._var_cache.get(key)
        if groups is None:
            by_group: dict[tuple[str, str], tuple[list[str], list[int]]] = {}
            for n in key:
                v = self._var(n, "recorded variable")
                kind = kind_of(v.type)
                if kind not in ("Real", "Integer", "Boolean"):
                    raise ValueError(f"FMU {self.name!r}: cannot record {n!r} of type {v.type}")
                ns, vrs = by_group.setdefault((kind, self._group(kind, v.type)), ([], []))
                ns.append(n)
                vrs.append(v.valueReference)
            groups = [(ns, self._backend.getter(kind, g, vrs)) for (kind, g), (ns, vrs) in by_group.items()]
            self._var_cache[key] = groups
        out: dict[str, float] = {}
        try:
            for ns, read in groups:
                out.update(zip(ns, read()))
        except FMICallException as e:
            raise self._fail(e.function, e.status, float("nan")) from None
        return out

    def variable_units(self, names: Sequence[str]) -> dict[str, str]:
        return {n: unit_of(self._var(n, "recorded variable")) for n in names}

    def terminate(self) -> None:
        """Terminate and free the instance, unload the library, remove the extracted files."""
        backend, self._backend = self._backend, None
        if backend is not None:
            try:
                if self._initialized:
                    try:
                        backend.terminate()
                    except FMICallException:
                        pass
            finally:
                self._initialized = False
                backend.free()
        files, self._files = getattr(self, "_files", None), None
        if files is not None:
            files.close()

    def __enter__(self) -> "FMUBlock":
        return self

    def __exit__(self, *exc) -> None:
        self.terminate()

    def __repr__(self) -> str:
        return (f"FMUBlock({self.name!r}, {os.path.basename(self.fmu_path)!r}, FMI {self.fmi_version}, "
                f"inputs={self._in_names}, outputs={self._out_names}, step_size={self.step_size})")
