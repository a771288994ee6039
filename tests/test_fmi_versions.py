"""FMI 2.0 and FMI 3.0 from one config.h: both validate (fmpy, fmutool), both run, they agree bit-identically in
Co-Simulation, FMI 3 declares exactly the states in use (the lines' segments are structural parameters), both are
standalone; String parameters and the plant-contract annotation reach both model descriptions."""
import ctypes
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import BUILD
from fmi_calls import ERROR, OK, Fmu, needed_libraries

FMUS = ["actuator", "valve", "line", "chamber", "cylinder"]
# a nonzero input for each FMU, so that the runs compared below move
INPUTS = {"actuator": {"u": 0.5}, "valve": {"u": 0.3}, "line": {"port_a.m_flow": 1e-5},
          "chamber": {"port.m_flow": 1e-6}, "cylinder": {"port_a.p": 2e5}}


def fmi3(name):
    return BUILD / "fmi3" / f"{name}.fmu"


def fmi2(name):
    return BUILD / f"{name}.fmu"


@pytest.mark.parametrize("name", FMUS)
def test_fmi3_fmu_validates_and_simulates_in_both_interfaces(name):
    assert validate_fmu(str(fmi3(name))) == []
    md = read_model_description(fmi3(name))
    assert md.fmiVersion == "3.0" and md.coSimulation and md.modelExchange
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    for interface in ("CoSimulation", "ModelExchange"):
        result = simulate_fmu(str(fmi3(name)), stop_time=0.05, fmi_type=interface, start_values=INPUTS[name])
        assert len(result) > 10
        for column in result.dtype.names:
            assert np.all(np.isfinite(result[column])), (interface, column)


@pytest.mark.parametrize("name", FMUS)
def test_fmi2_and_fmi3_agree_bit_identically_in_co_simulation(name):
    runs = [simulate_fmu(str(path), stop_time=0.1, output_interval=1e-3, start_values=INPUTS[name])
            for path in (fmi2(name), fmi3(name))]
    assert runs[0].dtype.names == runs[1].dtype.names
    for column in runs[0].dtype.names:
        assert np.array_equal(runs[0][column], runs[1][column]), column
    assert any(np.any(runs[0][c] != 0) for c in runs[0].dtype.names[1:])  # the compared outputs are not all 0


def configure(fmu, c, sizes):
    """Set structural parameters {name: value} in Configuration Mode; the status of the setter."""
    vr = (ctypes.c_uint32 * len(sizes))(*[fmu.vr[n] for n in sizes])
    assert fmu.call("fmi3EnterConfigurationMode", c) == OK
    status = fmu.call("fmi3SetUInt64", c, vr, len(sizes), (ctypes.c_uint64 * len(sizes))(*sizes.values()), len(sizes))
    assert fmu.call("fmi3ExitConfigurationMode", c) == OK
    return status


@pytest.mark.parametrize("name, sizes, fixed", [("actuator", {"line_a_segments": 5, "line_b_segments": 3}, 8),
                                                ("line", {"line_segments": 5}, 0)])
def test_fmi3_model_exchange_sees_exactly_the_states_in_use(name, sizes, fixed):
    """11 states per line segment (models/line.h: mass, flow, 4 thermal modes, 5 filtered flows) plus the fixed
    ones (actuator: chambers, rod, bristles, spool)."""
    md = read_model_description(fmi3(name))
    assert md.numberOfContinuousStates == sum(11 * 24 for _ in sizes) + fixed  # at the default 24 segments a line
    for n in sizes:
        v = next(v for v in md.modelVariables if v.name == n)
        assert (v.causality, v.type, v.variability) == ("structuralParameter", "UInt64", "fixed")
    assert read_model_description(fmi2(name)).numberOfContinuousStates == sum(11 * 64 for _ in sizes) + fixed
    fmu = Fmu(name, 3)
    c = fmu.instantiate(co_simulation=False)
    assert configure(fmu, c, sizes) == OK
    n = ctypes.c_size_t()
    assert fmu.call("fmi3GetNumberOfContinuousStates", c, ctypes.byref(n)) == OK
    assert n.value == sum(11 * k for k in sizes.values()) + fixed
    assert fmu.initialize(c) == OK and fmu.call("fmi3EnterContinuousTimeMode", c) == OK
    x = (ctypes.c_double * n.value)()
    assert fmu.call("fmi3GetContinuousStates", c, x, n.value) == OK
    first = next(iter(sizes.values()))
    assert all(v > 0.0 for v in list(x)[:first])  # the first row: the cell air masses of the first line
    assert fmu.call("fmi3GetContinuousStates", c, x, n.value - 1) == ERROR
    assert f"expected nx = {n.value} but was {n.value - 1}" in fmu.last_message()
    fmu.free(c)


def test_fmi3_structural_parameter_is_set_only_in_configuration_mode():
    fmu = Fmu("actuator", 3)
    c = fmu.instantiate()
    vr = (ctypes.c_uint32 * 1)(fmu.vr["line_a_segments"])
    assert fmu.call("fmi3SetUInt64", c, vr, 1, (ctypes.c_uint64 * 1)(5), 1) == ERROR
    assert fmu.last_message() == ("fmi3SetUInt64: line_a_segments is a structural parameter: set it in "
                                  "ConfigurationMode (the FMU is in Instantiated)")
    fmu.free(c)  # an Error leaves the instance in the error state
    # out of range, shown as given: 2^64 - 1 has no exact double (it would print as 2^64)
    c = fmu.instantiate()
    assert fmu.call("fmi3EnterConfigurationMode", c) == OK
    assert fmu.call("fmi3SetUInt64", c, vr, 1, (ctypes.c_uint64 * 1)(2**64 - 1), 1) == ERROR
    assert "line_a_segments = 18446744073709551615 is outside the allowed range [1, 64]" in fmu.last_message()
    fmu.free(c)


@pytest.mark.parametrize("folder", [*(BUILD / "fmi3" / n for n in FMUS),
                                    BUILD / "tests" / "stepper", BUILD / "tests" / "fmi3" / "stepper"],
                         ids=lambda p: "/".join(p.parts[-2:]))
def test_binaries_need_only_libc_and_libm(folder):
    """(The FMI 2 FMUs: tests/test_fmus.py.)"""
    libraries = needed_libraries(next((folder / "binaries").glob("*/*.so")))
    assert libraries <= {"libc.so.6", "libm.so.6"}, libraries


@pytest.mark.parametrize("path", [*map(fmi2, FMUS), *map(fmi3, FMUS), BUILD / "tests" / "stepper.fmu",
                                  BUILD / "tests" / "fmi3" / "stepper.fmu"], ids=lambda p: "/".join(p.parts[-2:]))
def test_fmutool_check_finds_nothing(path):
    """fmu-manipulation-toolbox's checker: the schema and the semantic rules of FMI 2.0 / 3.0."""
    fmutool = Path(sys.executable).parent / "fmutool"  # installed with the test dependencies (pyproject.toml)
    r = subprocess.run([str(fmutool), "-input", str(path), "-check"],
                       capture_output=True, text=True, timeout=120)
    text = r.stdout + r.stderr
    assert r.returncode == 0, text
    assert "seems to be compliant with FMI" in text and "No semantic error" in text, text
    assert "ERROR" not in text and "WARNING" not in text, text


@pytest.mark.parametrize("version", [2, 3])
def test_a_string_parameter_is_set_and_read(version):
    folder = BUILD / "tests" / ("stepper" if version == 2 else "fmi3/stepper")
    fmu = Fmu("stepper", version, folder=folder)
    c = fmu.instantiate()
    vr = (ctypes.c_uint32 * 1)(fmu.vr["server_address"])
    set_string = f"fmi{version}SetString"
    extra = () if version == 2 else (1,)
    assert fmu.call(set_string, c, vr, 1, (ctypes.c_char_p * 1)(b"rig.local:4840"), *extra) == OK
    assert fmu.call(set_string, c, vr, 1, (ctypes.c_char_p * 1)(None), *extra) == ERROR
    assert "server_address: the value is NULL" in fmu.last_message()
    fmu.call(f"fmi{version}Reset", c)
    assert fmu.call(set_string, c, vr, 1, (ctypes.c_char_p * 1)(b"x" * 300), *extra) == ERROR
    assert "server_address is 300 bytes long; at most 255 fit" in fmu.last_message()
    fmu.call(f"fmi{version}Reset", c)
    assert fmu.call(set_string, c, vr, 1, (ctypes.c_char_p * 1)(b"rig.local:4840"), *extra) == OK
    assert fmu.initialize(c) == OK
    out = (ctypes.c_char_p * 1)()
    assert fmu.call(f"fmi{version}GetString", c, vr, 1, out, *extra) == OK and out[0] == b"rig.local:4840"
    fmu.free(c)
    # the step model's own check of it, at initialization
    c = fmu.instantiate()
    assert fmu.call(set_string, c, vr, 1, (ctypes.c_char_p * 1)(b"no port"), *extra) == OK
    assert fmu.initialize(c) == ERROR
    assert 'server_address = "no port" must be host:port' in fmu.last_message()
    fmu.free(c)


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_model_is_co_simulation_only_and_steps_without_a_solver(version):
    folder = BUILD / "tests" / ("stepper" if version == 2 else "fmi3/stepper")
    md = read_model_description(folder.with_suffix(".fmu"))
    assert md.modelExchange is None and md.numberOfContinuousStates == 0
    fmu = Fmu("stepper", version, folder=folder)
    assert fmu.instantiate(co_simulation=False) is None
    assert "stepper is a step model: Co-Simulation only" in fmu.last_message()
    c = fmu.instantiate()
    assert fmu.set_real(c, ["gain"], [2.0]) == OK and fmu.initialize(c) == OK
    for k in range(10):
        assert fmu.set_real(c, ["u"], [0.5]) == OK and fmu.do_step(c, k * 0.1, 0.1) == OK
    status, (y,) = fmu.get_real(c, ["y"])
    assert status == OK and y == pytest.approx(1.0, rel=1e-12)  # 10 steps of 2 * 0.5 * 0.1
    assert fmu.call(f"fmi{version}Terminate", c) == OK
    connected = (ctypes.c_int * 1)()
    vr = (ctypes.c_uint32 * 1)(fmu.vr["connected"])
    getter = ("fmi2GetInteger", c, vr, 1, connected) if version == 2 else ("fmi3GetInt32", c, vr, 1, connected, 1)
    assert fmu.call(*getter) == OK and connected[0] == 0  # model_terminate ran
    fmu.free(c)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", FMUS)
def test_the_contract_annotation_names_the_plant_contract(name, version):
    with zipfile.ZipFile(fmi2(name) if version == 2 else fmi3(name)) as z:
        text = z.read("modelDescription.xml").decode()
    contract = f'<Contract name="{name}"/>'
    if version == 2:
        assert f'<VendorAnnotations><Tool name="pneumatic-lines">{contract}</Tool></VendorAnnotations>' in text
    else:  # FMI 3 replaced VendorAnnotations by Annotations/Annotation type="..."
        assert f'<Annotations><Annotation type="pneumatic-lines">{contract}</Annotation></Annotations>' in text
    assert (BUILD.parent / "contracts" / f"{name}.csv").exists()
