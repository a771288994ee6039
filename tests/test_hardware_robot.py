"""The 2-DOF robot on a rig: its rig adapter FMU (rig_adapter_robot2dof, the same source as the actuator's, built
for the robot2dof contract) and a robot scenario with ``plant.kind = rig`` against the emulated rig (the robot2dof
FMU behind the rig server). A rig's load is the physical world's: the adapter has no disturbance inputs, and a
scenario that asks the master for a load is refused."""

from __future__ import annotations

import re

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import BUILD, ROOT
from cosim.checking import ScenarioError
from cosim.contracts import contract_for_fmu, load_contract
from cosim.fmu_description import plant_variables
from cosim.run import run_scenario
from cosim.scenario import load_scenario
from fmi_calls import needed_libraries
from hardware.client import contract_hash
from hardware.contract import rig_channels
from hardware.emulator import Emulator

SCENARIO = ROOT / "scenarios" / "herzig_disturbance.toml"
NAME = "rig_adapter_robot2dof"
CONTRACT = load_contract("robot2dof")
# Unloaded, 0.5 s: one turn of a 20 mm circle starting at the rest pose (x = 0.33 + 0.02 m), so that the pistons,
# pressures and commands all move (the load's time moved into the short run; its magnitude is 0).
UNLOADED = ["disturbance.magnitude=0", "disturbance.time=0", "duration=0.5", "window=[0.1, 0.5]",
            'controller.position={type="circle", x0=0.33, y0=-0.005, radius=0.02, period=0.5}']
QUIET = 1000  # emulator watchdog periods: the watchdog is not under test here (1 s at 1 ms)


def path(version: int, name: str = NAME):
    return BUILD / (f"{name}.fmu" if version == 2 else f"fmi3/{name}.fmu")


def rig(port: int, *more: str) -> list[str]:
    return ["plant.kind=rig", f"plant.address=127.0.0.1:{port}", *more]


@pytest.mark.parametrize("version", [2, 3])
def test_the_robots_adapter_validates_and_is_standalone(version):
    assert validate_fmu(str(path(version))) == []
    md = read_model_description(path(version))
    assert md.coSimulation is not None and md.modelExchange is None  # a step model, as the actuator's adapter
    assert md.coSimulation.modelIdentifier == NAME
    folder = BUILD / NAME if version == 2 else BUILD / "fmi3" / NAME
    binary = next(folder.glob(f"binaries/*/{NAME}.so"))
    assert needed_libraries(binary) <= {"libc.so.6", "libm.so.6"}


@pytest.mark.parametrize("version", [2, 3])
def test_its_interface_is_the_robots_contract_without_the_disturbance_inputs(version):
    """Every contract variable but F_ex, F_ey, declared as the simulated robot of the same FMI version declares it;
    the inputs are the four valve commands; the adapter's own parameters and outputs are the actuator adapter's."""
    assert contract_for_fmu(path(version)).plant == "robot2dof"
    variables = plant_variables(path(version))
    problems = CONTRACT.check_fmu(variables)
    assert sorted(problems) == sorted(f"no input {n!r} (disturbance, N)" for n in CONTRACT.disturbances), problems
    robot = {v.name: v for v in read_model_description(path(version, "robot2dof")).modelVariables}
    adapter = {v.name: v for v in read_model_description(path(version)).modelVariables}
    for v in CONTRACT.variables:
        if v.role != "disturbance":
            assert (adapter[v.name].causality, adapter[v.name].type, adapter[v.name].unit) == \
                (robot[v.name].causality, robot[v.name].type, robot[v.name].unit), v.name
    assert [n for n, v in adapter.items() if v.causality == "input"] == list(CONTRACT.commands)
    actuator = {v.name: v for v in read_model_description(path(version, "rig_adapter")).modelVariables}
    def own(variables, contract):  # the adapter's own variables, an array by its name
        return {n.split("[")[0] for n in variables if n not in load_contract(contract).names()}
    assert own(adapter, "robot2dof") == own(actuator, "actuator")
    # one safe command per valve, all centred (0: every chamber closed)
    assert [adapter[f"safe_command[{i}]"].start for i in range(1, 5)] == ["0"] * 4
    assert "safe_command[5]" not in adapter


def test_the_rig_channels_are_the_commands_and_the_measured_and_truth_outputs_in_contract_order():
    ch = rig_channels("robot2dof")
    assert ch.command == ("u_p1", "u_n1", "u_p2", "u_n2")
    assert ch.measure == ("y1", "v1", "y2", "v2", "p_p1", "p_n1", "p_p2", "p_n2", "T_p1", "T_n1", "T_p2", "T_n2",
                          "x_c", "y_c", "vx_c", "vy_c")


def test_the_same_robot_scenario_against_the_emulated_rig_gives_the_simulated_trace():
    """Tolerance 0, as for the actuator (tests/test_hardware_loop.py): the emulator steps the same robot2dof binary
    with the same commands at the same communication points (sampling=end), its disturbance inputs at their start
    value 0 N as the simulated unloaded run's load block writes them, and the protocol carries Reals bit for bit. A
    reply later than the 0.2 s receive timeout (a stall of this machine) would be held and counted; the comparison
    covers the steps before the first one."""
    sim = run_scenario(load_scenario(SCENARIO, UNLOADED), None, plots=False)
    parameters = load_scenario(SCENARIO).plant_parameters
    with Emulator(plant="robot2dof", parameters=parameters, watchdog_periods=QUIET) as emu:
        sc = load_scenario(SCENARIO, UNLOADED + rig(emu.port, "realtime=false", "plant.rig.receive_timeout=0.2"))
        real = run_scenario(sc, None, plots=False)
    assert sc.rig.adapter.name == f"{NAME}.fmu"  # the contract's adapter, by default
    assert sim.ok and real.ok, real.error
    assert "load.F_ex" in sim.trace and not any(c.startswith("load.") for c in real.trace)  # the rig's own load
    lost = real.trace["plant.lost_frames"].to_numpy()
    clean = len(lost) if not lost.any() else int(np.argmax(lost > 0))
    assert clean > len(lost) // 2, f"{lost[-1]} measurements came later than 0.2 s"
    compared = [c for c in sim.trace.columns if c.split(".")[0] in ("sensor", "ctrl")] + \
        [f"plant.{n}" for n in sc.contract.measured + sc.contract.truth]
    assert any(c.startswith("ctrl.u_") for c in compared)
    assert np.ptp(sim.trace["plant.x_c"]) > 0.03  # it moved: most of the circle's 40 mm diameter
    for column in compared:
        assert np.array_equal(sim.trace[column].to_numpy()[:clean], real.trace[column].to_numpy()[:clean]), column
    if clean == len(lost):
        assert real.metrics == sim.metrics
    diagnostic = [f"plant.{n}" for n in sc.contract.outputs if n not in sc.contract.measured + sc.contract.truth]
    assert real.trace[diagnostic].isna().all().all()  # what no rig measures is not made up


def test_a_robot_rig_scenario_that_asks_for_a_load_is_refused_naming_the_key():
    """herzig_disturbance.toml applies 50 N from t = 1 s: on a rig that load is physical, so the run is refused
    before any session opens (nothing listens at the address)."""
    sc = load_scenario(SCENARIO, rig(9, "realtime=false"))
    with pytest.raises(ScenarioError) as e:
        run_scenario(sc, None, plots=False)
    assert e.value.key == "disturbance.magnitude", str(e.value)
    assert "50 N" in e.value.problem and "F_ex" in e.value.problem, e.value.problem


def test_the_protocol_document_lists_the_robots_channels_and_hash():
    text = (ROOT / "hardware" / "PROTOCOL.md").read_text(encoding="utf-8")
    ch = rig_channels("robot2dof")
    listed = re.search(r"For the 2-DOF robot .*? command frame has 4 channels, the valve commands (.*?) \(1, .*?"
                       r"The measurement frame has 16, in this order: (.*?)\. Its contract hash", text, re.S)
    assert tuple(re.findall(r"`(\w+)`", listed.group(1))) == ch.command
    assert tuple(re.findall(r"`(\w+)`", listed.group(2))) == ch.measure
    assert f"**0x{contract_hash(ch.command, ch.measure):08x}**" in text
