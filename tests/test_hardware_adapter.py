"""The rig adapter FMU (fmus/rig_adapter/, FMI 2.0 and 3.0), called through raw FMI (tests/fmi_calls.py): its
interface is the actuator's contract, it is standalone, against the emulator it reproduces the simulated actuator
exactly, and it fails as issue 13 asks, never with a hang: a missed measurement is Discard naming the step, misses
in a row are Error, a dead rig is Error at once, no rig at all an initialization error."""
from __future__ import annotations

import ctypes
import math

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import BUILD
from fmi_calls import DISCARD, ERROR, OK, Fmu, needed_libraries
from hardware.contract import rig_channels
from hardware.emulator import Emulator
from test_hardware_server import PARAMS, QUIET, command, simulate

CH = rig_channels("actuator")
DIAGNOSTIC = [n for n in CH.units if n not in CH.command and n not in CH.measure]
COUNTERS = ["overruns", "lost_frames", "late_frames", "rejected_frames", "sensor_dropouts"]
H = 1e-3


def path(version: int, name: str = "rig_adapter"):
    return BUILD / (f"{name}.fmu" if version == 2 else f"fmi3/{name}.fmu")


def get_integers(fmu: Fmu, c, names):
    values = [0] * len(names)
    fmu._access("GetInteger", "GetInt32", ctypes.c_int, c, names, values)
    return dict(zip(names, fmu._last_values))


def open_adapter(version: int, port: int, **parameters):
    """An initialized adapter instance on the rig at 127.0.0.1:port; (fmu, instance, status of initialization)."""
    fmu = Fmu("rig_adapter", version)
    c = fmu.instantiate()
    assert c
    integers = {"rig_port": port, **{k: v for k, v in parameters.items() if isinstance(v, int)}}
    reals = {k: v for k, v in parameters.items() if isinstance(v, float)}
    assert fmu.set_integer(c, list(integers), list(integers.values())) == OK, fmu.last_message()
    if reals:
        assert fmu.set_real(c, list(reals), list(reals.values())) == OK, fmu.last_message()
    return fmu, c, fmu.initialize(c)


@pytest.mark.parametrize("version", [2, 3])
def test_it_validates_and_is_standalone(version):
    assert validate_fmu(str(path(version))) == []
    md = read_model_description(path(version))
    assert md.coSimulation is not None and md.modelExchange is None  # a step model
    folder = BUILD / "rig_adapter" if version == 2 else BUILD / "fmi3" / "rig_adapter"
    binary = next(folder.glob("binaries/*/rig_adapter.so"))
    assert needed_libraries(binary) <= {"libc.so.6", "libm.so.6"}


@pytest.mark.parametrize("version", [2, 3])
def test_its_interface_is_the_actuators_contract_and_its_own_parameters(version):
    variables = {v.name: v for v in read_model_description(path(version)).modelVariables}
    # the contract's variables as the simulated actuator of the same FMI version declares them
    contract = [v for v in read_model_description(path(version, "actuator")).modelVariables if v.name in CH.units]
    assert len(contract) == len(CH.units)
    for v in contract:
        a = variables[v.name]
        assert (a.causality, a.type, a.unit) == (v.causality, v.type, v.unit), v.name
    own = {n for n, v in variables.items() if n not in CH.units}
    assert {n for n in own if variables[n].causality == "parameter"} == {
        "rig_host", "rig_port", "period", "receive_timeout", "max_missed", "safe_command"}
    assert {n for n in own if variables[n].causality == "output"} == {
        "deadline_slack", "last_sample_age", "sample_time", "round_trip", *COUNTERS}
    assert variables["rig_host"].type == "String"
    assert {v.name for v in variables.values() if v.causality == "input"} == {"u"}


@pytest.mark.parametrize("version", [2, 3])
def test_against_the_emulator_it_is_the_simulated_actuator(version):
    n = 300
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET) as emu:
        fmu, c, status = open_adapter(version, emu.port, receive_timeout=0.5)
        assert status == OK, fmu.last_message()
        rows = [fmu.get_real(c, list(CH.measure))[1]]
        for k in range(n):
            assert fmu.set_real(c, ["u"], [command(k)]) == OK
            assert fmu.do_step(c, k * H, H) == OK, fmu.last_message()
            rows.append(fmu.get_real(c, list(CH.measure))[1])
        diagnostics = fmu.get_real(c, DIAGNOSTIC)[1]
        counters = get_integers(fmu, c, COUNTERS)
        assert fmu.call("fmi2Terminate" if version == 2 else "fmi3Terminate", c) == OK
        end = emu.wait_event("session_end", 10)
        fmu.free(c)
    assert rows == simulate([command(k) for k in range(n)])  # exact, initial sample included
    assert all(math.isnan(x) for x in diagnostics)  # no rig measures them
    assert counters["lost_frames"] == counters["late_frames"] == counters["rejected_frames"] == 0
    assert counters["sensor_dropouts"] == 0  # overruns depend on this machine's scheduling, not asserted here
    assert end["reason"] == "adapter ended the session" and end["safe_command"] == [0.0] and end["safe_applied"]


@pytest.mark.parametrize("version", [2, 3])
def test_a_missed_measurement_is_discard_with_the_step_named_then_error(version):
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, delay_ms=300) as emu:
        fmu, c, status = open_adapter(version, emu.port, receive_timeout=1e-3, max_missed=3)
        assert status == OK, fmu.last_message()
        initial = fmu.get_real(c, list(CH.measure))[1]
        results = []
        for k in range(3):
            fmu.set_real(c, ["u"], [command(k)])
            results.append((fmu.do_step(c, k * H, H), fmu.last_message()))
            if k < 2:
                assert fmu.get_real(c, list(CH.measure))[1] == initial  # held
                assert get_integers(fmu, c, ["lost_frames"])["lost_frames"] == k + 1
        fmu.free(c)
    assert [s for s, _ in results] == [DISCARD, DISCARD, ERROR]
    assert "deadline missed: no measurement within receive_timeout = 1 ms of the command of t = 0.001000 s" in \
        results[1][1], results[1][1]
    assert "3 measurements missed in a row (max_missed = 3)" in results[2][1], results[2][1]


@pytest.mark.parametrize("version", [2, 3])
def test_a_dead_rig_is_an_error_at_the_next_step(version):
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, kill_after_commands=5) as emu:
        fmu, c, status = open_adapter(version, emu.port, receive_timeout=5.0)  # a timeout would take 5 s
        assert status == OK, fmu.last_message()
        statuses = [fmu.do_step(c, k * H, H) for k in range(5)]
        emu.process.wait(10)  # killed after its 5th reply
        statuses.append(fmu.do_step(c, 5 * H, H))
        assert statuses == [OK] * 5 + [ERROR]
        assert "is gone at t = 0.005000 s: connection refused" in fmu.last_message(), fmu.last_message()
        fmu.free(c)


@pytest.mark.parametrize("version", [2, 3])
def test_no_rig_listening_fails_the_initialization_with_the_address(version):
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    fmu, c, status = open_adapter(version, port)
    assert status == ERROR
    assert f"no rig server at 127.0.0.1:{port}: connection refused" in fmu.last_message(), fmu.last_message()
    fmu.free(c)


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_size_other_than_the_period_and_bad_parameters_are_refused(version):
    fmu = Fmu("rig_adapter", version)
    c = fmu.instantiate()
    assert fmu.set_integer(c, ["rig_port"], [70000]) == ERROR
    assert "rig_port = 70000" in fmu.last_message() and "[1, 65535]" in fmu.last_message(), fmu.last_message()
    fmu.free(c)
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET) as emu:
        fmu, c, status = open_adapter(version, emu.port)
        assert status == OK
        assert fmu.do_step(c, 0.0, 2 * H) == ERROR
        assert "step size 0.002 s, but the rig runs one command per period = 0.001 s" in fmu.last_message()
        fmu.free(c)
