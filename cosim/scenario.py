"""Scenarios: a closed-loop experiment on a plant FMU, described in a TOML file (schema: :mod:`cosim.schema`).

:func:`load_scenario` reads a file (UTF-8 TOML), applies ``--set`` overrides (:mod:`cosim.overrides`) and validates
it (:func:`scenario_from_dict`) against the plant FMU's model description, the plant's contract
(:mod:`cosim.contracts`) and the controllers registered for that plant (:mod:`cosim.registry`).  Every problem
raises :class:`ScenarioError` naming the key.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

from . import registry
from .blocks import read_table
from .checking import Checker, ScenarioError, close_matches, describe, source_of
from .disturbance import DISTURBANCE_KEYS
from .contracts import Contract, ContractError, contract_for_fmu, load_contract
from .fmu_description import PlantVariable, plant_variables, settable_parameters
from .overrides import apply_overrides, parse_override
from .realtime import realtime_setting
from .rig import RigPlant, check_rig
from .schema import (CONTROLLER_KEYS, PLANT_KEYS, RECORD_KEYS, REFERENCE_KEYS, REPO, SENSOR_KEYS, TOP_KEYS,
                     resolve_path)
from .spring_environment import feasibility_warnings
from .toml_writer import dumps_toml

__all__ = ["ScenarioError", "Scenario", "REPO", "load_scenario", "scenario_from_dict", "parse_override",
           "apply_overrides", "plant_variables", "dumps_toml"]


@dataclass
class Scenario:
    """A validated scenario; build and run it with :func:`cosim.run.run_scenario`."""

    name: str
    duration: float
    step: float
    window: tuple[float, float]
    plant_fmu: Path
    plant_parameters: dict[str, Any]
    controller_kind: str
    reference: dict[str, Any] | None
    """The [reference] table; None for a controller that owns its task (``task``)."""
    plant_name: str
    """The plant's contract (fmus/contracts/<plant_name>.csv)."""
    description: str = ""
    gains: dict[str, Any] | None = None
    controller_model: dict[str, Any] = field(default_factory=dict)
    sensor_seed: int = 0
    sensors: dict[str, dict[str, float]] = field(default_factory=dict)
    record_plant: list[str] | None = None
    """Plant variables recorded; None: every output of the contract."""
    record_controller: list[str] = field(default_factory=list)
    record_every: int = 1
    task: dict[str, Any] = field(default_factory=dict)
    """The controller's own task keys of [controller] (a controller with task_keys: the robot's)."""
    disturbance: dict[str, Any] | None = None
    """The [disturbance] table (cosim.disturbance) of a plant with disturbance inputs, defaults filled in."""
    source: str | None = None
    overridden: frozenset[str] = frozenset()
    """Dotted keys set by ``--set`` (error messages say where a key came from)."""
    rig: RigPlant | None = None
    """``plant.kind = "rig"``: the rig and its adapter FMU (:mod:`cosim.rig`); None: plant_fmu is simulated."""
    realtime: float | None = None
    """Real-time factor of the run's pacing (:mod:`cosim.realtime`); None: as fast as it goes."""
    warnings: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.record_plant is None:
            self.record_plant = list(self.contract.outputs)

    # -- derived ---------------------------------------------------------------
    @property
    def contract(self) -> Contract:
        return load_contract(self.plant_name)

    def source_of(self, key: str) -> str | None:
        """Where ``key`` came from: "--set" or the scenario file."""
        return source_of(key, self.overridden, self.source)

    def plant_defaults(self) -> dict[str, Any]:
        """Every settable parameter of the plant FMU at its start value."""
        return {n: v.start for n, v in settable_parameters(plant_variables(self.plant_fmu)).items()}

    def fmu_parameters(self) -> dict[str, Any]:
        """The parameters set on the FMU: the scenario's, parameter aliases replaced by their targets."""
        return self.contract.expand_parameters(self.plant_parameters)

    def plant_dict(self) -> dict[str, Any]:
        """The plant's full parameter set as simulated: FMU defaults + the scenario's (aliases expanded), and each
        alias with its value when given, or when all its targets have the same value (``line_length``)."""
        d = self.plant_defaults()
        d.update(self.fmu_parameters())
        for name, alias in self.contract.aliases.items():
            values = {repr(d.get(t)): d.get(t) for t in alias.targets}
            if name in self.plant_parameters:
                d[name] = self.plant_parameters[name]
            elif len(values) == 1 and None not in values.values():
                d[name] = next(iter(values.values()))
        return d

    def controller_plant_dict(self) -> dict[str, Any]:
        """The parameter dict handed to the controller: the scenario's plant parameters as written (the FMU
        defaults are the controllers' defaults too), with ``controller.model`` on top."""
        d = dict(self.plant_parameters)
        d.update(self.controller_model)
        return d

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a TOML-able dict (paths relative to the repository where possible)."""
        def rel(p: Path) -> str:
            try:
                return str(Path(p).resolve().relative_to(REPO))
            except ValueError:
                return str(p)

        ref = dict(self.reference or {})
        if ref.get("type") == "csv":
            ref["path"] = rel(ref["path"])
        ctrl: dict[str, Any] = {"kind": self.controller_kind, **self.task}
        if self.gains is not None:
            ctrl["gains"] = dict(self.gains)
        if self.controller_model:
            ctrl["model"] = dict(self.controller_model)
        sensors: dict[str, Any] = {"seed": self.sensor_seed}
        sensors.update({k: dict(v) for k, v in self.sensors.items()})
        out = {
            "name": self.name,
            "description": self.description,
            "duration": self.duration,
            "step": self.step,
            "window": list(self.window),
            "plant": {"fmu": rel(self.plant_fmu), "parameters": dict(self.plant_parameters),
                      **(self.rig.to_dict() if self.rig else {})},
            "controller": ctrl,
            "reference": ref,
            "disturbance": dict(self.disturbance or {}),
            "sensors": sensors,
            "record": {"plant": list(self.record_plant), "controller": list(self.record_controller),
                       "every": self.record_every},
            **({} if self.realtime == (1.0 if self.rig else None) else  # written where it is not the default
               {"realtime": False if self.realtime is None else self.realtime}),
        }
        return {k: v for k, v in out.items() if k not in ("reference", "disturbance") or v}

    def to_toml(self) -> str:
        return dumps_toml(self.to_dict())


# ---------------------------------------------------------------------------
# Validation, one function per table
# ---------------------------------------------------------------------------

def _times(c: Checker, data: Mapping[str, Any]) -> tuple[float, float, tuple[float, float]]:
    step = c.number(data, "step", "", 1e-3, gt=0.0)
    duration = c.number(data, "duration", "", gt=0.0)
    n = round(duration / step)
    if abs(n * step - duration) > 1e-9 * max(duration, step):
        raise c.error("duration", f"{duration!r} s is not an integer multiple of step = {step!r} s")
    if "window" not in data:
        return step, duration, (0.0, duration)
    w = data["window"]
    if (not isinstance(w, list) or len(w) != 2
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in w)):
        raise c.error("window", f"expected [t0, t1] (two numbers, s), got {describe(w)}")
    t0, t1 = float(w[0]), float(w[1])
    if not (0.0 <= t0 < t1 <= duration + 1e-12):
        raise c.error("window", f"[{t0:g}, {t1:g}] s must satisfy 0 <= t0 < t1 <= duration = {duration:g} s")
    return step, duration, (t0, min(t1, duration))


def _parameters(c: Checker, table: Mapping[str, Any], path: str, fmu: Path,
                settable: Mapping[str, PlantVariable], contract: Contract,
                variables: Mapping[str, PlantVariable]) -> dict[str, Any]:
    """Parameter values, each checked against its variable (an alias: against every target)."""
    out = {}
    for k, v in table.items():
        full = f"{path}.{k}"
        if k in contract.aliases:
            targets = contract.aliases[k].targets
            lacking = [t for t in targets if t not in settable]
            if lacking:
                raise c.error(full, f"the alias {k!r} of the {contract.plant} contract sets {lacking}, which the "
                                    f"plant FMU ({fmu.name}) does not have as settable parameters")
            for t in targets:
                out[k] = c.plant_value(settable[t], v, full)
        elif k in settable:
            out[k] = c.plant_value(settable[k], v, full)
        elif k in variables:
            raise c.error(full, f"{k!r} is a {variables[k].causality} of the FMU, not a settable parameter")
        else:
            raise c.error(full, f"the plant FMU ({fmu.name}) has no parameter {k!r}"
                                f"{close_matches(k, [*settable, *contract.aliases])}")
    return out


def _plant(c: Checker, data: Mapping[str, Any]):
    plant = c.table(data, "plant", "", required=True)
    c.keys(plant, PLANT_KEYS, "plant")
    fmu = resolve_path(c.string(plant, "fmu", "plant"))
    if not fmu.is_file():
        hint = " (build the FMUs with `make fmus`)" if "fmus/build" in fmu.as_posix() else ""
        raise c.error("plant.fmu", f"file not found: {fmu}{hint}")
    try:
        variables = plant_variables(fmu)
        contract = contract_for_fmu(fmu)
    except ContractError as e:
        raise c.error("plant.fmu", str(e)) from None
    except Exception as e:  # not an FMU
        raise c.error("plant.fmu", f"cannot read the FMU's model description: {e}") from None
    problems = contract.check_fmu(variables)
    if problems:
        raise c.error("plant.fmu", f"{fmu.name} does not implement the {contract.plant} contract "
                                   f"({contract.source}): {'; '.join(problems)}")
    if len(contract.references) > 1 or not contract.commands:
        raise c.error("plant.fmu", f"the {contract.plant} contract has {len(contract.commands)} command input(s) "
                                   f"and tracks {len(contract.references)} output(s): a scenario drives a plant "
                                   "with a command and at most one tracked output")
    settable = settable_parameters(variables)
    params = _parameters(c, c.table(plant, "parameters", "plant"), "plant.parameters", fmu, settable, contract,
                         variables)
    return fmu, variables, contract, settable, params, check_rig(c, plant, contract)


def _controller(c: Checker, data: Mapping[str, Any], fmu: Path, contract: Contract, settable, variables):
    ctrl = c.table(data, "controller", "", required=True)
    kind = c.string(ctrl, "kind", "controller", choices=registry.kinds(contract.plant))
    task_keys = task_keys_of(contract, kind)
    c.keys(ctrl, (*CONTROLLER_KEYS, *task_keys), "controller")
    if not task_keys and not contract.references:
        raise c.error("controller.kind", f"the {contract.plant} contract tracks no output, so its controller must "
                                         f"own its task (task_keys); {kind!r} does not")
    task = {k: ctrl[k] for k in task_keys if k in ctrl}
    gains = None
    if "gains" in ctrl:
        gains = {}
        for k, v in c.table(ctrl, "gains", "controller").items():
            if isinstance(v, bool) or not isinstance(v, (int, float, str, list)):
                raise c.error(f"controller.gains.{k}", f"expected a number, got {describe(v)}")
            if isinstance(v, (int, float)) and not math.isfinite(v):
                raise c.error(f"controller.gains.{k}", f"must be finite, got {v!r}")
            gains[k] = float(v) if isinstance(v, int) else v
    model = _parameters(c, c.table(ctrl, "model", "controller"), "controller.model", fmu, settable, contract,
                        variables)
    return kind, gains, model, task


def _disturbance(c: Checker, data: Mapping[str, Any], contract: Contract, duration: float) -> dict | None:
    """The [disturbance] table with its defaults, for a contract with (two) disturbance inputs; None without."""
    if not contract.disturbances:
        if "disturbance" in data:
            raise c.error("disturbance", f"the {contract.plant} contract has no disturbance input")
        return None
    if len(contract.disturbances) != 2:
        raise c.error("plant.fmu", f"a [disturbance] is a planar force on two inputs; the {contract.plant} contract "
                                   f"has {len(contract.disturbances)}: {list(contract.disturbances)}")
    raw = c.table(data, "disturbance", "")
    c.keys(raw, tuple(DISTURBANCE_KEYS), "disturbance")
    out = {"magnitude": c.number(raw, "magnitude", "disturbance", DISTURBANCE_KEYS["magnitude"], ge=0.0),
           "direction_deg": c.number(raw, "direction_deg", "disturbance", DISTURBANCE_KEYS["direction_deg"]),
           "time": c.number(raw, "time", "disturbance", DISTURBANCE_KEYS["time"], ge=0.0)}
    if out["time"] >= duration:
        raise c.error("disturbance.time", f"{out['time']:g} s is not before the end of the run "
                                          f"(duration = {duration:g} s)")
    until = raw.get("until", DISTURBANCE_KEYS["until"])
    out["until"] = until if until == math.inf else c.number(raw, "until", "disturbance", gt=out["time"])
    return out


def _reference(c: Checker, data: Mapping[str, Any], duration: float, step: float) -> dict[str, Any]:
    raw = c.table(data, "reference", "", required=True)
    rtype = c.string(raw, "type", "reference", choices=tuple(REFERENCE_KEYS))
    what = f"a {rtype} reference"
    c.keys(raw, ("type", *REFERENCE_KEYS[rtype]), "reference", what=what)
    ref: dict[str, Any] = {"type": rtype}
    nyquist = 0.5 / step
    if rtype == "step":
        ref["final"] = c.number(raw, "final", "reference", what=what)
        ref["initial"] = c.number(raw, "initial", "reference", 0.0)
        ref["time"] = c.number(raw, "time", "reference", 0.0, ge=0.0)
        if ref["time"] >= duration:
            raise c.error("reference.time", f"step at {ref['time']:g} s is not before the end of the run "
                                            f"(duration = {duration:g} s)")
    elif rtype == "sine":
        ref["amplitude"] = c.number(raw, "amplitude", "reference", what=what)
        ref["frequency_hz"] = c.number(raw, "frequency_hz", "reference", gt=0.0, what=what)
        ref["offset"] = c.number(raw, "offset", "reference", 0.0)
        ref["phase_deg"] = c.number(raw, "phase_deg", "reference", 0.0)
        if ref["frequency_hz"] > nyquist:
            raise c.error("reference.frequency_hz", f"{ref['frequency_hz']:g} Hz is above the Nyquist frequency "
                                                    f"{nyquist:g} Hz of step = {step:g} s")
    elif rtype == "chirp":
        ref["amplitude"] = c.number(raw, "amplitude", "reference", what=what)
        ref["f0_hz"] = c.number(raw, "f0_hz", "reference", gt=0.0, what=what)
        ref["f1_hz"] = c.number(raw, "f1_hz", "reference", gt=0.0, what=what)
        ref["offset"] = c.number(raw, "offset", "reference", 0.0)
        ref["duration"] = c.number(raw, "duration", "reference", duration, gt=0.0)
        for k in ("f0_hz", "f1_hz"):
            if ref[k] > nyquist:
                raise c.error(f"reference.{k}", f"{ref[k]:g} Hz is above the Nyquist frequency {nyquist:g} Hz")
    else:  # csv
        p = resolve_path(c.string(raw, "path", "reference", what=what))
        ref["path"] = p
        ref["time_column"] = c.string(raw, "time_column", "reference", "time")
        ref["value_column"] = c.string(raw, "value_column", "reference", "value")
        if not p.is_file():
            raise c.error("reference.path", f"file not found: {p}")
        try:
            read_table(p, (ref["time_column"], ref["value_column"]))
        except ValueError as e:
            raise c.error("reference.path", str(e)) from None
    return ref


def _sensors(c: Checker, data: Mapping[str, Any], outputs: list[str]):
    raw = c.table(data, "sensors", "")
    seed = c.number(raw, "seed", "sensors", 0, integer=True, ge=0)
    sensors = {}
    for k, v in raw.items():
        if k == "seed":
            continue
        full = f"sensors.{k}"
        if k not in outputs:
            raise c.error(full, f"not a Real output of the plant FMU{close_matches(k, ['seed', *outputs])}")
        if not isinstance(v, dict):
            raise c.error(full, f"expected a table with {' and/or '.join(SENSOR_KEYS)}, got {describe(v)}")
        c.keys(v, SENSOR_KEYS, full)
        sensors[k] = {"noise_std": c.number(v, "noise_std", full, 0.0, ge=0.0),
                      "quantization": c.number(v, "quantization", full, 0.0, ge=0.0)}
    return seed, sensors


def _record(c: Checker, data: Mapping[str, Any], variables: Mapping[str, PlantVariable], contract: Contract,
            outputs: list[str]):
    rec = c.table(data, "record", "")
    c.keys(rec, RECORD_KEYS, "record")
    plant = c.string_list(rec, "plant", "record", contract.outputs)
    for k in plant:
        if k not in variables or variables[k].kind not in ("Real", "Integer", "Boolean"):
            raise c.error("record.plant", f"the plant FMU has no variable {k!r}{close_matches(k, outputs)}")
    controller = c.string_list(rec, "controller", "record", ())
    every = c.number(rec, "every", "record", 1, integer=True, ge=1)
    return plant, controller, every


def scenario_from_dict(data: Mapping[str, Any], source: str | None = None, overridden: Iterable[str] = (),
                       default_name: str = "scenario") -> Scenario:
    """Validate a raw scenario dict (as parsed from TOML, overrides applied)."""
    c = Checker(source, set(overridden))
    data = dict(data)
    c.keys(data, TOP_KEYS, "")
    name = c.string(data, "name", "", default_name)
    description = c.string(data, "description", "", "")
    step, duration, window = _times(c, data)
    fmu, variables, contract, settable, parameters, rig = _plant(c, data)
    kind, gains, model, task = _controller(c, data, fmu, contract, settable, variables)
    if contract.references:
        reference = _reference(c, data, duration, step)
    elif "reference" in data:
        raise c.error("reference", f"the {contract.plant} contract tracks no output: the {kind} controller takes "
                                   f"its task from [controller] ({', '.join(task_keys_of(contract, kind))})")
    else:
        reference = None
    disturbance = _disturbance(c, data, contract, duration)
    outputs = [n for n, v in variables.items() if v.kind == "Real" and v.causality in ("output", "local")]
    seed, sensors = _sensors(c, data, outputs)
    record_plant, record_controller, every = _record(c, data, variables, contract, outputs)
    sc = Scenario(name=name, description=description, duration=duration, step=step, window=window,
                  plant_fmu=fmu, plant_parameters=parameters, controller_kind=kind, reference=reference,
                  plant_name=contract.plant, gains=gains, controller_model=model, sensor_seed=seed,
                  sensors=sensors, record_plant=record_plant, record_controller=record_controller,
                  record_every=every, task=task, disturbance=disturbance, source=source,
                  overridden=frozenset(c.overridden), rig=rig,
                  realtime=realtime_setting(c, data, default=rig is not None))
    if reference is not None:
        sc.warnings.extend(feasibility_warnings(sc.reference, sc.plant_dict()))
    return sc


def task_keys_of(contract: Contract, kind: str) -> tuple[str, ...]:
    return tuple(getattr(registry.controller_class(contract.plant, kind), "task_keys", ()))


def load_scenario(path: str | os.PathLike, overrides=()) -> Scenario:
    """Read (UTF-8 TOML), override (``"key=value"`` strings or (key, value) pairs) and validate a scenario file."""
    path = Path(path)
    source = str(path)
    try:
        raw_bytes = path.read_bytes()
    except OSError as e:
        raise ScenarioError("", f"cannot read the scenario: {e.strerror}", source) from None
    try:
        text = raw_bytes.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError("", f"not UTF-8 text (byte 0x{raw_bytes[e.start]:02x} at offset {e.start}); a scenario "
                                "is a TOML file, and TOML is UTF-8", source) from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError("", f"invalid TOML: {e}", source) from None
    data, touched = apply_overrides(raw, list(overrides))
    return scenario_from_dict(data, source, touched, default_name=path.stem)
