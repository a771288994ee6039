"""One co-simulation FMU instance, FMI 2.0 or 3.0, through fmpy's public API (``FMU2Slave`` / ``FMU3Slave``).

A backend knows the calls of its FMI version; :class:`cosim.fmu_block.FMUBlock` uses only the methods below, so
it is FMI-version-free.  Every fmpy call checks the status and raises ``fmpy.fmi1.FMICallException`` (with the
function's name and status) above Warning.  Values are grouped by *kind* (``Real``, ``Integer``, ``Boolean``, see
:mod:`cosim.fmu_description`); the backend maps a kind and the variable's own type to the FMI function.

Life cycle (both versions): ``Backend(...)`` loads and instantiates; ``set_parameters`` in the Instantiated state
(FMI 3.0: structural parameters inside Configuration Mode); ``initialize`` enters and leaves Initialization Mode
(FMI 2.0: setupExperiment first; FMI 3.0 CS without event mode: the instance is then in Step Mode); ``stepper``
returns the per-step function; ``reset`` returns to Instantiated; ``terminate`` and ``free``.
"""

from __future__ import annotations

import os
from ctypes import byref, c_bool, c_double, c_int, c_size_t, c_void_p
from typing import Callable, Sequence

import fmpy
from fmpy import fmi2, fmi3
from fmpy.fmi1 import FMICallException


__all__ = ["OnLog", "Stepper", "StepRefused", "backend_class", "Fmi2Backend", "Fmi3Backend", "logging_callbacks"]

OnLog = Callable[[int, str, str], None]
"""``on_log(status, category, message)``: a message logged by the FMU (status 0..5 = OK..Pending)."""

Stepper = Callable[[float, float, Sequence[float]], Sequence[float]]
"""``step(t, h, inputs) -> outputs``: set the Real inputs, doStep(t, h), read the Real outputs."""


def logging_callbacks(on_log):
    """fmi2CallbackFunctions whose logger calls ``on_log(env, instance_name, status, category, message)``
    (bytes). Keep a reference while the FMU lives.

    The message is the logger's format string with '%%' undone: this project's FMUs pass the whole text that way.
    An FMU that passes variadic arguments shows its raw format. fmpy's native logger proxy, which formats them, is
    not used: it keeps one global target, so with several FMUs every message reached the last one's callback and,
    once that callback was freed, crashed the process."""
    def logger(env, instance_name, status, category, message):
        on_log(env, instance_name, status, category, (message or b"").replace(b"%%", b"%"))

    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
    return callbacks


def _raw(fmu, name: str):
    """The FMI function ``name`` of fmpy's loaded library without its Python wrapper and argument conversion: the
    per-step calls pass ready-made ctypes arguments and check the status themselves (a third of the plant's step
    went into fmpy's wrappers)."""
    function = type(getattr(fmu.dll, name))((name, fmu.dll))
    function.restype = c_int
    return function


def _check(name: str, status: int) -> None:
    """fmpy's rule: a status above Warning raises FMICallException."""
    if status > 1:
        raise FMICallException(function=name, status=status)


def _text(b) -> str:
    return b.decode("utf-8", "replace") if b else ""


def _load(cls, md, unzipdir, instance_name: str):
    """fmpy's slave object; the working directory is restored even when loading fails (fmpy changes it)."""
    cwd = os.getcwd()
    try:
        return cls(guid=md.guid, unzipDirectory=os.fspath(unzipdir), modelIdentifier=md.coSimulation.modelIdentifier,
                   instanceName=instance_name)
    finally:
        os.chdir(cwd)


class _Backend:
    """What both FMI versions share: value arrays, setters and getters by group key, reset, terminate, free."""

    slave_class: type  # fmpy's FMU2Slave | FMU3Slave
    vr_type: type  # the ctypes type of a value reference
    prefix = ""  # "fmi2" | "fmi3"
    pass_count = False  # FMI 3.0 setters and getters take nValues after the values

    def __init__(self, fmu):
        self._fmu = fmu
        self._comp = None

    @classmethod
    def load(cls, md, unzipdir, instance_name: str):
        """Load the shared library (fmpy raises when it cannot); instantiate with :meth:`instantiate`."""
        return cls(_load(cls.slave_class, md, unzipdir, instance_name))

    def _arrays(self, key: str, vrs: Sequence[int], values=None):
        n = len(vrs)
        return (self.vr_type * n)(*vrs), (self.value_type(key) * n)(*(values or ())), n

    def _set(self, key: str, vrs, values) -> None:
        vr, val, n = self._arrays(key, vrs, values)
        getattr(self._fmu, f"{self.prefix}Set{key}")(self._comp, vr, n, val, *((n,) if self.pass_count else ()))

    def getter(self, kind: str, key: str, vrs: Sequence[int]) -> Callable[[], list]:
        """A function reading the current values of ``vrs`` (all of one group key)."""
        vr, val, n = self._arrays(key, vrs)
        get, comp = getattr(self._fmu, f"{self.prefix}Get{key}"), self._comp
        extra = (n,) if self.pass_count else ()
        convert = bool if kind == "Boolean" else None

        def read() -> list:
            get(comp, vr, n, val, *extra)
            return list(map(convert, val)) if convert else list(val)
        return read

    def reset(self) -> None:
        self._fmu.reset()

    def terminate(self) -> None:
        self._fmu.terminate()

    def free(self) -> None:
        """Free the instance (if there is one) and unload the library; once."""
        fmu, self._fmu = self._fmu, None
        if fmu is None:
            return
        if self._comp:
            fmu.freeInstance()
        else:
            fmu.freeLibrary()


class Fmi2Backend(_Backend):
    """FMI 2.0 Co-Simulation (fmpy.fmi2.FMU2Slave)."""

    fmi_version = "2.0"
    platform_dir = fmpy.platform
    instantiate_function = "fmi2Instantiate"
    prefix = "fmi2"

    slave_class = fmi2.FMU2Slave

    @staticmethod
    def group_key(kind: str, fmi_type: str) -> str:
        """Values are set and read in groups of one kind (Real, Integer, Boolean)."""
        return kind

    vr_type = fmi2.fmi2ValueReference

    @staticmethod
    def value_type(key: str):
        return {"Real": fmi2.fmi2Real, "Integer": fmi2.fmi2Integer, "Boolean": fmi2.fmi2Boolean,
                "String": fmi2.fmi2String}[key]

    def instantiate(self, on_log: OnLog, debug_logging: bool = False) -> None:
        """Create the instance; fmpy raises when the FMU returns NULL (the reason is in the FMU's log)."""
        self._callbacks = logging_callbacks(
            lambda env, inst, status, cat, msg: on_log(status, _text(cat), _text(msg)))
        self._fmu.instantiate(callbacks=self._callbacks, loggingOn=debug_logging)
        self._comp = self._fmu.component

    def set_parameters(self, groups: dict[tuple[str, str], tuple[list[int], list]]) -> None:
        """``groups[(kind, causality)] = (value references, values)``, set before initialization."""
        for (kind, _causality), (vrs, values) in groups.items():
            if vrs:
                self._set(kind, vrs, values)

    def initialize(self, tolerance: float | None, start_time: float) -> None:
        self._fmu.setupExperiment(tolerance=tolerance, startTime=start_time)
        self._fmu.enterInitializationMode()
        self._fmu.exitInitializationMode()

    def stepper(self, in_vrs: Sequence[int], out_vrs: Sequence[int],
                on_discard: Callable[[], None] | None = None) -> Stepper:
        """``step(t, h, input values) -> output values``; a Discard of doStep raises, or with ``on_discard`` is
        reported to it and the outputs the FMU holds are read."""
        vin, xin, nin = self._arrays("Real", in_vrs)
        vout, xout, nout = self._arrays("Real", out_vrs)
        comp, n_in, n_out, true = c_void_p(self._comp), c_size_t(nin), c_size_t(nout), c_int(1)
        set_real, do_step, get_real = (_raw(self._fmu, f) for f in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"))
        check_step = _step_check("fmi2DoStep", on_discard)
        outputs = memoryview(xout).cast("B").cast("d") if nout else ()

        def step(t, h, values):
            if nin:
                xin[:] = values
                _check("fmi2SetReal", set_real(comp, vin, n_in, xin))
            check_step(do_step(comp, c_double(t), c_double(h), true))
            if nout:
                _check("fmi2GetReal", get_real(comp, vout, n_out, xout))
            return outputs
        return step


class Fmi3Backend(_Backend):
    """FMI 3.0 Co-Simulation (fmpy.fmi3.FMU3Slave), without event mode and early return."""

    fmi_version = "3.0"
    platform_dir = fmpy.platform_tuple
    instantiate_function = "fmi3InstantiateCoSimulation"
    prefix = "fmi3"
    pass_count = True

    slave_class = fmi3.FMU3Slave

    @staticmethod
    def group_key(kind: str, fmi_type: str) -> str:
        """Values are set and read in groups of one FMI 3.0 type (Float64, Int32, UInt64, ...)."""
        return fmi_type

    vr_type = fmi3.fmi3ValueReference

    @staticmethod
    def value_type(key: str):
        return getattr(fmi3, "fmi3" + key)

    def instantiate(self, on_log: OnLog, debug_logging: bool = False) -> None:
        self._fmu.instantiate(loggingOn=debug_logging,
                              logMessage=lambda env, status, cat, msg: on_log(status, _text(cat), _text(msg)))
        self._comp = self._fmu.component

    def set_parameters(self, groups: dict[tuple[str, str], tuple[list[int], list]]) -> None:
        """``groups[(type, causality)] = (value references, values)``, set before initialization; structural
        parameters first, inside Configuration Mode."""
        structural = [(k, v) for k, v in groups.items() if k[1] == "structuralParameter" and v[0]]
        if structural:
            self._fmu.enterConfigurationMode()
            for (fmi_type, _), (vrs, values) in structural:
                self._set(fmi_type, vrs, values)
            self._fmu.exitConfigurationMode()
        for (fmi_type, causality), (vrs, values) in groups.items():
            if causality != "structuralParameter" and vrs:
                self._set(fmi_type, vrs, values)

    def initialize(self, tolerance: float | None, start_time: float) -> None:
        self._fmu.enterInitializationMode(tolerance=tolerance, startTime=start_time)
        self._fmu.exitInitializationMode()

    def stepper(self, in_vrs: Sequence[int], out_vrs: Sequence[int],
                on_discard: Callable[[], None] | None = None) -> Stepper:
        vin, xin, nin = self._arrays("Float64", in_vrs)
        vout, xout, nout = self._arrays("Float64", out_vrs)
        comp, n_in, n_out, true = c_void_p(self._comp), c_size_t(nin), c_size_t(nout), c_bool(True)
        set_f64, do_step, get_f64 = (_raw(self._fmu, f) for f in ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64"))
        check_step = _step_check("fmi3DoStep", on_discard)
        event, terminate, early, last = fmi3.fmi3Boolean(), fmi3.fmi3Boolean(), fmi3.fmi3Boolean(), fmi3.fmi3Float64()
        refs = (byref(event), byref(terminate), byref(early), byref(last))
        outputs = memoryview(xout).cast("B").cast("d") if nout else ()

        def step(t, h, values):
            if nin:
                xin[:] = values
                _check("fmi3SetFloat64", set_f64(comp, vin, n_in, xin, n_in))
            check_step(do_step(comp, c_double(t), c_double(h), true, *refs))
            if terminate.value:
                raise StepRefused("fmi3DoStep returned terminateSimulation = true")
            if nout:
                _check("fmi3GetFloat64", get_f64(comp, vout, n_out, xout, n_out))
            return outputs
        return step


def _step_check(name: str, on_discard: Callable[[], None] | None) -> Callable[[int], None]:
    """The doStep status check: :func:`_check`, except that with ``on_discard`` a Discard calls it instead of
    raising."""
    def check(status: int) -> None:
        if status == 2 and on_discard is not None:  # fmi2Discard = fmi3Discard = 2
            on_discard()
        elif status > 1:
            raise FMICallException(function=name, status=status)
    return check


class StepRefused(RuntimeError):
    """The FMU ended the simulation without an error status (FMI 3.0 ``terminateSimulation``)."""


def backend_class(md) -> type:
    """The backend for a model description (fmpy's ``fmiVersion``)."""
    version = str(md.fmiVersion)
    if version.startswith("2."):
        return Fmi2Backend
    if version.startswith("3."):
        return Fmi3Backend
    raise ValueError(f"FMI version {version} is not supported (2.0 and 3.0 are)")
