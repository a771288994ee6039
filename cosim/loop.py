"""The closed loop of a scenario, wired from the plant's contract (block names: :mod:`cosim.signals`)::

    ref (reference of the tracked output) ────────┐
                                                  v
    plant (FMU) ── measured outputs ──> sensor ──> ctrl ── command inputs ──> plant
         └── truth and tracked outputs ──> trace / metrics
    load ── disturbance inputs ──> plant          (a contract with disturbance inputs: the robot)

A controller that owns its task (the robot's) reads no reference: then there is no ``ref`` block.

* ``ref``: the contract's reference signal (actuator: ``F_ref``, N) from the scenario's ``[reference]``; for a
  controller with the input ``<reference>_preview`` (option ``preview_s`` > 0), also that signal ``preview_s``
  seconds ahead (``F_ref_preview``, :mod:`cosim.reference`).
* ``sensor``: one channel per measured output the controller reads (and per ``[sensors.X]`` table): Gaussian
  noise then quantization, seeded (:class:`cosim.sensors.Sensors`).
* ``ctrl``: the controller (``controller.kind``, :mod:`cosim.controller_factory`), stepped every ``step`` s.  Its
  inputs are references and measured outputs, by name; among its outputs are the contract's command inputs.
* ``plant``: the FMU (:class:`cosim.fmu_block.FMUBlock`), doStep = ``step``; its outputs are the recorded ones,
  the sensor channels, the tracked and the truth outputs.  With ``plant.kind = "rig"`` it is the rig adapter FMU
  (:mod:`cosim.rig`): the same contract, answered by the rig, a missed measurement held (Discard), the adapter's
  own outputs (deadline slack, overruns, lost frames, sample age, ...) recorded.

On a rig the disturbance inputs are the physical world's, not the master's: whatever loads the robot's end effector
(a weight, a spring, a hand) acts on the rig itself, so the rig adapter has no disturbance inputs
(fmus/rig_adapter/config.h) and the loop of a rig has no ``load`` block.  The rule: a rig scenario runs with the
rig's own load, and a ``[disturbance]`` that asks the master for a load (``magnitude`` > 0) is refused under that
key, since a rig cannot apply a force it is not given (:func:`_rig_disturbance`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .blocks import Block
from .checking import ScenarioError
from .controller_factory import ControllerFactory
from .fmu_block import FMUBlock
from .fmu_description import plant_variables
from .master import Master
from .reference import PREVIEW_SUFFIX, Reference, build_reference
from .disturbance import PlanarLoad
from .scenario import Scenario, task_keys_of
from .sensors import Sensors
from .signals import CONTROLLER_BLOCK, DISTURBANCE_BLOCK, PLANT_BLOCK, REFERENCE_BLOCK, SENSOR_BLOCK

__all__ = ["Loop", "PlantMismatch", "build_controller", "build_loop"]


class PlantMismatch(ValueError):
    """A plant block handed to :func:`build_loop` cannot serve this scenario (another FMU, step or ports)."""


@dataclass
class Loop:
    """The blocks of a scenario's loop and the master that steps them (call :meth:`terminate` when done)."""

    master: Master
    plant: FMUBlock
    controller: Block
    sensors: Sensors
    reference: Reference | None
    gains: dict[str, Any]
    owns_plant: bool = True

    def terminate(self) -> None:
        """Terminate the blocks; a plant handed to :func:`build_loop` is left to its owner."""
        for name, block in self.master.blocks.items():
            if block is not self.plant or self.owns_plant:
                block.terminate()


def _controller_gains(block: Block, given: Mapping[str, Any] | None) -> dict[str, Any]:
    """The gains the controller block runs with (its ``gains`` dict; stand-ins: the given ones), JSON-ready."""
    d = dict(getattr(block, "gains", None) or given or {})
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.floating, np.integer)):
            v = v.item()
        if isinstance(v, (int, float, str, bool)):
            out[k] = v
    return out


def build_controller(sc: Scenario, factory: ControllerFactory) -> Block:
    extra = {"task": dict(sc.task)} if task_keys_of(sc.contract, sc.controller_kind) else {}
    try:
        ctrl = factory(sc.controller_kind, sc.controller_plant_dict(),
                       None if sc.gains is None else dict(sc.gains), sc.step, **extra)
    except ScenarioError as e:
        if e.source is None:
            raise ScenarioError(e.key, e.problem, sc.source_of(e.key)) from None
        raise
    missing = [n for n in sc.contract.commands if n not in ctrl.output_names]
    if missing:
        raise ScenarioError("controller", f"the {sc.controller_kind} controller does not output the command(s) "
                                          f"{missing} of the {sc.plant_name} contract (its outputs: "
                                          f"{list(ctrl.output_names)})", sc.source_of("controller.kind"))
    if getattr(ctrl, "sample_time", None) is None:
        ctrl.sample_time = sc.step
    return ctrl


def _channels(sc: Scenario, ctrl: Block) -> list[str]:
    """The sensor channels: the measured outputs the controller reads, then the other ``[sensors.X]``."""
    contract = sc.contract
    channels: list[str] = []
    previews = {r + PREVIEW_SUFFIX for r in contract.references}
    for name in ctrl.input_names:
        if name in contract.references or name in previews:
            continue
        if name not in contract.measured:
            what = (f"a {contract.variable(name).role} output" if name in contract.outputs
                    else "not a variable")
            raise ScenarioError("controller", f"controller input {name!r} is {what} of the {sc.plant_name} "
                                              f"contract; a controller reads the references {list(contract.references)}"
                                              f" and the measured outputs {list(contract.measured)}",
                                sc.source_of("controller.kind"))
        channels.append(name)
    return channels + [n for n in sc.sensors if n not in channels]


def _rig_disturbance(sc: Scenario) -> None:
    """Refuse a rig scenario whose [disturbance] asks for a load: the rig adapter has no disturbance input."""
    magnitude = (sc.disturbance or {}).get("magnitude", 0.0)
    if magnitude > 0:
        raise ScenarioError("disturbance.magnitude", f"{magnitude:g} N asks for a load on the rig, but a rig's "
                                                     f"disturbance inputs {list(sc.contract.disturbances)} are the "
                                                     f"physical world's (its own load), not the master's: set "
                                                     f"disturbance.magnitude = 0 or leave [disturbance] out, and load "
                                                     f"the rig itself", sc.source_of("disturbance.magnitude"))


def _preview_s(sc: Scenario, ctrl: Block) -> float:
    """How far ahead (s) a controller with a preview input reads the reference: its attribute ``preview_s``."""
    ahead = getattr(ctrl, "preview_s", None)
    if not isinstance(ahead, (int, float)) or not ahead > 0:
        raise ScenarioError("controller", f"the controller reads a reference preview but says no preview_s > 0 s "
                                          f"(it has {ahead!r})", sc.source_of("controller.kind"))
    return float(ahead)


def build_loop(sc: Scenario, controller_factory: ControllerFactory, log_callback=None,
               plant: FMUBlock | None = None, keep_plant: bool = False) -> Loop:
    """The loop of a scenario, blocks added and connected (the caller terminates it).

    ``plant``: an FMUBlock of the same FMU to reuse (a sweep worker: no new unpacking and loading); it takes the
    scenario's parameters at the master's next reset and must have the ports the loop needs (else
    :class:`PlantMismatch`).  ``keep_plant``: the plant the loop creates is not terminated with the loop either
    (the caller keeps ``loop.plant`` for the next scenario and terminates it).

    Raises:
        ScenarioError: the controller's inputs or outputs do not fit the contract, unknown gains, controller
            constructor errors (under the scenario key they are about).
        FMULoadError: the plant FMU cannot be loaded or instantiated.
        FMUError: the plant FMU fails to initialize (bad parameter combination).
    """
    contract = sc.contract
    ctrl = build_controller(sc, controller_factory)
    channels = _channels(sc, ctrl)
    kinds = {n: v.kind for n, v in plant_variables(sc.plant_fmu).items()}
    real_rec = [n for n in sc.record_plant if kinds[n] == "Real"]
    other_rec = [n for n in sc.record_plant if kinds[n] != "Real"]
    outs: list[str] = []
    for n in [*real_rec, *channels, *contract.tracked, *contract.truth]:
        if n not in outs:
            outs.append(n)
    created = plant is None
    owns_plant = created and not keep_plant
    disturbances = () if sc.rig is not None else contract.disturbances  # a rig's load is its own
    plant_inputs = [*contract.commands, *disturbances]
    if sc.rig is not None:  # the rig at plant.address, through the adapter; its own outputs are recorded too
        if not created:
            raise ValueError("a rig's plant block cannot be reused: it is a session with the rig")
        _rig_disturbance(sc)
        owns_plant = True  # nor kept: the session ends with the loop
        adapter = plant_variables(sc.rig.adapter)
        own = [n for n, v in adapter.items() if v.causality == "output" and n not in contract.outputs]
        outs += [n for n in own if adapter[n].kind == "Real"]
        other_rec += [n for n in own if adapter[n].kind != "Real"]
        plant = FMUBlock(PLANT_BLOCK, sc.rig.adapter, parameters=sc.rig.fmu_parameters(sc.step),
                         inputs=list(contract.commands), outputs=outs, step_size=sc.step, log_callback=log_callback,
                         on_discard="hold")
    elif created:
        plant = FMUBlock(PLANT_BLOCK, sc.plant_fmu, parameters=sc.fmu_parameters(), inputs=plant_inputs,
                         outputs=outs, step_size=sc.step, log_callback=log_callback)
    else:
        if Path(plant.fmu_path).resolve() != Path(sc.plant_fmu).resolve() or list(plant.output_names) != outs \
                or set(plant.input_names) != set(plant_inputs) or plant.step_size != sc.step:
            raise PlantMismatch(f"the plant block {plant!r} cannot be reused for this scenario (FMU {sc.plant_fmu}, "
                                f"step {sc.step} s, outputs {outs})")
        plant.set_parameters(sc.fmu_parameters())
    units = {p.name: p.unit for p in plant.outputs}
    sensors = Sensors(channels, sc.sensors, sc.sensor_seed, units)
    ref = None
    if contract.references:
        (reference_name,) = contract.references
        previewed = reference_name + PREVIEW_SUFFIX in ctrl.input_names
        ref = build_reference(sc.reference, reference_name, contract.reference_unit(reference_name),
                              preview_s=_preview_s(sc, ctrl) if previewed else 0.0)
    load = PlanarLoad.from_spec(sc.disturbance, disturbances) if disturbances else None

    ref_outputs = {p.name for p in ref.outputs} if ref is not None else set()
    m = Master()
    try:
        if ref is not None:
            m.add(ref, REFERENCE_BLOCK)
        if load is not None:
            m.add(load, DISTURBANCE_BLOCK)
        m.add(sensors, SENSOR_BLOCK)
        m.add(ctrl, CONTROLLER_BLOCK)
        m.add(plant, PLANT_BLOCK)
        for n in disturbances:
            m.connect(f"{DISTURBANCE_BLOCK}.{n}", f"{PLANT_BLOCK}.{n}")
        for n in channels:
            m.connect(f"{PLANT_BLOCK}.{n}", f"{SENSOR_BLOCK}.{n}")
        for name in ctrl.input_names:
            src = REFERENCE_BLOCK if name in ref_outputs else SENSOR_BLOCK
            m.connect(f"{src}.{name}", f"{CONTROLLER_BLOCK}.{name}")
        for n in contract.commands:
            m.connect(f"{CONTROLLER_BLOCK}.{n}", f"{PLANT_BLOCK}.{n}")
        if other_rec:
            m.record([f"{PLANT_BLOCK}.{n}" for n in other_rec])
        if sc.record_controller:
            m.record([f"{CONTROLLER_BLOCK}.{n}" for n in sc.record_controller])
    except BaseException:
        if created:
            plant.terminate()
        raise
    return Loop(m, plant, ctrl, sensors, ref, _controller_gains(ctrl, sc.gains), owns_plant)
