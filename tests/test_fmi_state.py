"""FMU state (canGetAndSetFMUstate, canSerializeFMUstate): a serialized state restored in a fresh instance
continues bit-identically - the state holds variables, time, states, their derivatives and nominals and the
solver's step size, controller memory and derivative at the current point. Bytes of another build, API or
interface type, truncated or corrupted bytes are refused with a message."""
import ctypes
import math

import pytest

from fmi_calls import ERROR, OK, Fmu

OUTPUTS = ["p_valve_a", "p_chamber_a", "p_chamber_b", "x_piston", "v_piston", "F_load", "air_mass"]
H = 1e-3


def names(fmu):
    v = fmu.version
    state = "FMUstate" if v == 2 else "FMUState"
    return {"get": f"fmi{v}Get{state}", "set": f"fmi{v}Set{state}", "free": f"fmi{v}Free{state}",
            "size": f"fmi{v}Serialized{state}Size", "serialize": f"fmi{v}Serialize{state}",
            "deserialize": f"fmi{v}DeSerialize{state}" if v == 2 else "fmi3DeserializeFMUState"}


def run(fmu, c, k0, n):
    """n steps from step k0 with a 3 Hz sine command; the outputs after each step."""
    rows = []
    for k in range(k0, k0 + n):
        assert fmu.set_real(c, ["u"], [math.sin(2 * math.pi * 3 * k * H)]) == OK
        assert fmu.do_step(c, k * H, H) == OK, fmu.last_message()
        status, values = fmu.get_real(c, OUTPUTS)
        assert status == OK
        rows.append(values)
    return rows


def serialize(fmu, c):
    n = names(fmu)
    state, size = ctypes.c_void_p(), ctypes.c_size_t()
    assert fmu.call(n["get"], c, ctypes.byref(state)) == OK
    assert fmu.call(n["size"], c, state, ctypes.byref(size)) == OK
    data = ctypes.create_string_buffer(size.value)
    assert fmu.call(n["serialize"], c, state, data, size.value) == OK
    assert fmu.call(n["free"], c, ctypes.byref(state)) == OK and not state.value
    return data.raw


def restore(fmu, c, data):
    """Status of deserializing data and setting it into c."""
    n = names(fmu)
    state = ctypes.c_void_p()
    status = fmu.call(n["deserialize"], c, data, len(data), ctypes.byref(state))
    if status == OK:
        status = fmu.call(n["set"], c, state)
        fmu.call(n["free"], c, ctypes.byref(state))
    return status


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("segments", [20, 7])  # 7: line A 7, line B 11 cells
def test_a_serialized_state_continues_bit_identically_in_a_fresh_instance(version, segments):
    fmu = Fmu("actuator", version)
    a = fmu.instantiate()
    if segments != 20:  # two lines of different sizes
        sizes = {"line_a_segments": segments, "line_b_segments": segments + 4}
        if version == 2:
            assert fmu.set_integer(a, list(sizes), list(sizes.values())) == OK
        else:
            vr = (ctypes.c_uint32 * 2)(*[fmu.vr[n] for n in sizes])
            assert fmu.call("fmi3EnterConfigurationMode", a) == OK
            assert fmu.call("fmi3SetUInt64", a, vr, 2, (ctypes.c_uint64 * 2)(*sizes.values()), 2) == OK
            assert fmu.call("fmi3ExitConfigurationMode", a) == OK
    assert fmu.set_real(a, ["cylinder_viscous"], [3.0]) == OK  # a parameter that is not its default
    assert fmu.initialize(a) == OK
    run(fmu, a, 0, 150)
    data = serialize(fmu, a)
    expected = run(fmu, a, 150, 150)

    b = fmu.instantiate(name=b"fresh")  # default line sizes: the state brings its own
    assert restore(fmu, b, data) == OK, fmu.last_message()
    assert run(fmu, b, 150, 150) == expected  # bit-identical, not approximately
    assert restore(fmu, a, data) == OK  # and the first instance rewinds to the same point
    assert run(fmu, a, 150, 150) == expected
    fmu.free(a)
    fmu.free(b)


@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_state_round_trip(version):
    fmu = Fmu("actuator", version)
    c = fmu.instantiate(co_simulation=False)
    assert fmu.initialize(c) == OK and fmu.call(f"fmi{version}EnterContinuousTimeMode", c) == OK
    n = 2 * 11 * 64 + 8 if version == 2 else 2 * 11 * 24 + 8  # 11 states per line segment (models/line.h), 24 segments
    x, dx = (ctypes.c_double * n)(), (ctypes.c_double * n)()
    derivatives = "fmi2GetDerivatives" if version == 2 else "fmi3GetContinuousStateDerivatives"
    assert fmu.call(f"fmi{version}GetContinuousStates", c, x, n) == OK
    assert fmu.call(derivatives, c, dx, n) == OK
    before = list(dx)
    data = serialize(fmu, c)
    x[0] *= 1.01  # line A's first cell: more air, other derivatives
    assert fmu.call(f"fmi{version}SetContinuousStates", c, x, n) == OK
    assert fmu.call(derivatives, c, dx, n) == OK and list(dx) != before
    assert restore(fmu, c, data) == OK
    assert fmu.call(derivatives, c, dx, n) == OK and list(dx) == before
    fresh = fmu.instantiate(co_simulation=False)
    assert restore(fmu, fresh, data) == OK
    assert fmu.call(derivatives, fresh, dx, n) == OK and list(dx) == before
    fmu.free(c)
    fmu.free(fresh)


@pytest.fixture
def state2():
    fmu = Fmu("actuator", 2)
    c = fmu.instantiate()
    assert fmu.initialize(c) == OK
    run(fmu, c, 0, 5)
    yield fmu, c, serialize(fmu, c)
    fmu.free(c)


STORED = 8 + 48 + 16 + 8 + 8 + 8  # byte offset of the header's `stored` (fmus/fmi/fmustate.c: magic, guid, api, size,
# variables_size, nx; then stored, all uint64 little-endian on this machine)


@pytest.mark.parametrize("damage, message", [
    (lambda d: d[:-1], "bytes but its header describes"),
    (lambda d: d[:100], "too few for an FMU state"),
    (lambda d: d[:2000] + bytes([d[2000] ^ 1]) + d[2001:], "the FMU state is corrupt (checksum)"),
    (lambda d: b"X" + d[1:], "not an FMU state of this FMU"),
    # the header's count of stored states changed, the size kept: named as an inconsistent header, not a size
    (lambda d: d[:STORED] + (int.from_bytes(d[STORED:STORED + 8], "little") + 1).to_bytes(8, "little")
     + d[STORED + 8:], "the FMU state's header is inconsistent"),
])
def test_damaged_bytes_are_refused(state2, damage, message):
    fmu, c, data = state2
    fresh = fmu.instantiate()
    assert restore(fmu, fresh, damage(data)) == ERROR
    assert message in fmu.last_message()
    fmu.free(fresh)


def test_a_state_of_another_api_interface_or_model_is_refused(state2):
    fmu, c, data = state2
    other = Fmu("actuator", 3)
    i3 = other.instantiate()
    assert restore(other, i3, data) == ERROR
    assert "the FMU state is of the FMI 2.0 interface, this instance uses FMI 3.0" in other.last_message()
    me = fmu.instantiate(co_simulation=False)
    assert restore(fmu, me, data) == ERROR
    assert "another interface type" in fmu.last_message()
    line = Fmu("line", 2)
    i = line.instantiate()
    assert restore(line, i, data) == ERROR and "another build" in line.last_message()
    for f, x in ((other, i3), (fmu, me), (line, i)):
        f.free(x)


@pytest.mark.parametrize("version", [2, 3])
def test_a_step_model_refuses_fmu_state(version):
    from conftest import BUILD

    folder = BUILD / "tests" / "stepper" if version == 2 else BUILD / "tests" / "fmi3" / "stepper"
    fmu = Fmu("stepper", version, folder=folder)
    c = fmu.instantiate()
    state = ctypes.c_void_p()
    assert fmu.call(names(fmu)["get"], c, ctypes.byref(state)) == ERROR
    assert "canGetAndSetFMUState = false" in fmu.last_message()
    assert 'canGetAndSetFMU' not in (folder / "modelDescription.xml").read_text()
    fmu.free(c)
