"""The rig server and the adapter's client over loopback: the emulated plant against the simulated FMU, lost
commands and replies, a killed server, missed deadlines, the watchdog, stray frames, refusals, sensor dropout.

The loops here run as fast as they can, not paced: with clock=sequence the emulated plant follows the command
sequence numbers, not the wall clock, so scheduling jitter changes no value, and the comparisons with the
simulated FMU are exact (same binary, same inputs, same communication points). Timeouts are generous and
watchdogs long, except in the tests that are about them; the one wall-clock bound is stated where it is used."""
from __future__ import annotations

import math
import random
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import zipfile

import pytest

from conftest import BUILD, fmu
from cosim.aliases import expand_for_fmu
from cosim.fmu_block import FMUBlock
from hardware.client import FAILED, MISSED, OK, RigClient, RigClientError
from hardware.contract import rig_channels
from hardware.emulator import Emulator, EmulatorError
from test_hardware_protocol import decode_doc, doc_examples, frame_bytes

PARAMS = {"line_length": 10.0, "p_initial_a": 4.5e5, "p_initial_b": 4.76e5}  # the operating point of scenarios/turkseven_*.toml
H = 1e-3
CH = rig_channels("actuator")
QUIET = 1000  # watchdog periods where the watchdog is not under test: 1 s of silence, never reached by a test loop


def command(k: int) -> float:
    return 0.05 + 0.3 * math.sin(2 * math.pi * 2.0 * k * H)


def simulate(commands, params=PARAMS) -> list[list[float]]:
    """The simulated plant FMU's measurement channels: [initial, after step 0, after step 1, ...]."""
    b = FMUBlock("plant", fmu("actuator"), parameters=expand_for_fmu(fmu("actuator"), params), inputs=["u"],
                 outputs=list(CH.measure), step_size=H)
    try:
        rows = [b.initial_outputs()] + [b.step(k * H, {"u": u}) for k, u in enumerate(commands)]
    finally:
        b.terminate()
    return [[r[n] for n in CH.measure] for r in rows]


def connect(emu: Emulator, receive_timeout: float = 0.5, max_missed: int = 1000, measure=CH.measure,
            period: float = H) -> RigClient:
    return RigClient("127.0.0.1", emu.port, CH.command, measure, period=period, receive_timeout=receive_timeout,
                     max_missed=max_missed)


def run(client: RigClient, n: int):
    """n exchanges with command(k): statuses, the values after each, the rig's lost-command count after each."""
    statuses, values, rig_lost = [], [], []
    for k in range(n):
        statuses.append(client.exchange(k * H, [command(k)]))
        values.append(client.values)
        rig_lost.append(client.get("rig_commands_lost"))
    return statuses, values, rig_lost


def test_at_zero_loss_the_emulated_plant_is_the_simulated_fmu():
    n = 400
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET) as emu:
        with connect(emu) as c:
            initial = c.values
            statuses, values, _ = run(c, n)
    expected = simulate([command(k) for k in range(n)])
    assert statuses == [OK] * n
    assert initial == expected[0]
    assert values == expected[1:]  # exact: the same binary stepped at the same points with the same inputs
    assert emu.report["commands"] == n and emu.report["rejected"] == 0


def test_arrival_sampling_returns_the_sample_one_period_older():
    """A DAQ samples when the command arrives: the reply to command k is the state after command k - 1."""
    n = 100
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, sampling="arrival") as emu:
        with connect(emu) as c:
            statuses, values, _ = run(c, n)
    expected = simulate([command(k) for k in range(n)])
    assert statuses == [OK] * n
    assert values == expected[:n]


def applied_commands(statuses, rig_lost, n):
    """The command the plant held in each period, from the rig's lost-command counts: between two answered
    exchanges, the increment of the count says how many of the missed ones lost their command (the rest lost
    their reply). Returns (applied, the number of periods known): the reconstruction stops at a gap that mixes
    both, which the counts cannot resolve."""
    applied, held, last_ok, lost_before = [], 0.0, -1, 0  # held: the FMU's start value of u until a command
    for k in range(n):
        if statuses[k] != OK:
            continue
        gap = k - last_ok - 1
        increment = rig_lost[k] - lost_before
        if increment not in (0, gap):
            return applied, last_ok + 1
        for j in range(last_ok + 1, k):
            held = held if increment == gap else command(j)
            applied.append(held)
        held = command(k)
        applied.append(held)
        last_ok, lost_before = k, rig_lost[k]
    return applied, last_ok + 1


def test_a_lost_command_holds_the_valve_for_its_period():
    n = 300
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, loss_in=0.1, seed=3) as emu:
        with connect(emu, receive_timeout=0.02) as c:
            statuses, values, rig_lost = run(c, n)
            lost, late = c.get("lost"), c.get("late")
    applied, known = applied_commands(statuses, rig_lost, n)
    assert known >= n // 2, "mixed gaps (a lost command next to a late reply) cut the reconstruction short"
    expected = simulate(applied)
    for k in range(known):
        if statuses[k] == OK:
            assert values[k] == expected[k + 1], k
    dropped = emu.report["dropped_commands"]
    assert 10 < dropped < 60  # 10 % of 300, for seed 3 (binomial: mean 30, sd 5)
    assert lost - late == dropped  # every drop is a miss, every other miss a late reply
    trailing = n - 1 - max(k for k in range(n) if statuses[k] == OK)  # drops after the last reply: no gap seen
    assert 0 <= dropped - emu.report["commands_lost"] <= trailing


def test_a_lost_reply_leaves_the_plant_on_its_course():
    n = 300
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, loss_out=0.1, seed=4) as emu:
        with connect(emu, receive_timeout=0.02) as c:
            statuses, values, rig_lost = run(c, n)
            lost, late = c.get("lost"), c.get("late")
    expected = simulate([command(k) for k in range(n)])
    assert statuses.count(MISSED) == lost > 10
    for k in range(n):
        if statuses[k] == OK:
            assert values[k] == expected[k + 1], k
        else:
            assert values[k] == (values[k - 1] if k else expected[0])  # held
    assert rig_lost[-1] == emu.report["commands_lost"] == 0
    assert lost - late == emu.report["dropped_replies"]


def test_at_10_percent_loss_both_ways_the_counters_add_up():
    n = 500
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, loss=0.1, seed=5) as emu:
        with connect(emu, receive_timeout=0.02) as c:
            statuses, _, _ = run(c, n)
            lost, late, exchanges = c.get("lost"), c.get("late"), c.get("exchanges")
    r = emu.report
    assert exchanges == n and statuses.count(MISSED) == lost
    assert lost - late == r["dropped_commands"] + r["dropped_replies"]
    assert 0.19 * n - 4 * math.sqrt(0.19 * 0.81 * n) < lost < 0.19 * n + 4 * math.sqrt(0.19 * 0.81 * n)  # 1 - 0.9^2


def test_a_killed_server_fails_the_next_exchange_at_once():
    """On loopback the kernel answers for a dead server (ICMP port unreachable): the step after the kill fails
    with "connection refused", without waiting for the 5 s receive timeout (a timeout would be MISSED)."""
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, kill_after_commands=50) as emu:
        with connect(emu, receive_timeout=5.0) as c:
            statuses = [c.exchange(k * H, [command(k)]) for k in range(50)]
            assert emu.process.wait(10) == -signal.SIGKILL
            assert c.exchange(50 * H, [command(50)]) == FAILED
            assert "connection refused" in c.message and "t = 0.050000 s" in c.message, c.message
            assert c.exchange(51 * H, [0.0]) == FAILED  # the session stays over
    assert statuses == [OK] * 50


def test_a_missing_measurement_is_a_missed_deadline_then_an_error():
    """Replies held for 300 ms against a 10 ms receive timeout: two misses (the outputs hold), the third fails."""
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, delay_ms=300) as emu:
        with connect(emu, receive_timeout=0.01, max_missed=3) as c:
            initial = c.values
            results = []
            for k in range(3):
                results.append((c.exchange(k * H, [command(k)]), c.message))
                assert c.values == initial
    assert [s for s, _ in results] == [MISSED, MISSED, FAILED]
    assert results[0][1].startswith("deadline missed: no measurement within receive_timeout = 10 ms of the "
                                    "command of t = 0.000000 s"), results[0][1]
    assert "3 measurements missed in a row (max_missed = 3)" in results[2][1], results[2][1]


def test_the_watchdog_applies_the_safe_command_when_the_commander_is_killed():
    """rig_bench commands at 5 ms on an absolute clock and is killed mid-run. The rig must stay quiet while
    commands flow, and trip once, no earlier than its 10 periods after the last command. How much later is the
    server's own timer lateness, which it measures and reports; the bound of 100 ms on it is the scheduling delay
    a loaded 2-core machine can cause, 20 x the period (measured lateness here: well under 10 ms)."""
    period, periods = 5e-3, 10
    with Emulator(parameters=PARAMS, watchdog_periods=periods) as emu:
        bench = subprocess.Popen([str(BUILD / "rig_bench"), "--port", str(emu.port), "--command", "u", "--measure",
                                  ",".join(CH.measure), "--period-ms", "5", "--duration-s", "60", "--timeout-ms", "100"],
                                 stdout=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 30
            while emu.counters()["commands"] < 40:
                assert time.monotonic() < deadline and bench.poll() is None
                time.sleep(0.05)
            bench.kill()
            killed_ns = time.monotonic_ns()  # the server's clock is CLOCK_MONOTONIC too
            bench.wait()
            trip = emu.wait_event("watchdog", 10)
            end = emu.wait_event("session_end", 10)
        finally:
            bench.kill()
    trips = [e for e in emu.events if e["event"] == "watchdog"]
    assert len(trips) == 1, "tripped while commands flowed, or more than once"
    # tripped after the kill; the last command's arrival is stamped when the server reads it, which can be just
    # after the kill (a datagram sent before it, read after it: 0.1 ms seen on a loaded CI machine)
    assert killed_ns < trip["trip_ns"] and trip["last_command_ns"] < trip["trip_ns"]
    assert trip["quiet_ns"] >= periods * period * 1e9
    assert trip["quiet_ns"] - periods * period * 1e9 == trip["late_ns"]
    assert trip["late_ns"] < 0.1e9
    assert trip["safe_command"] == [0.0]
    assert end["reason"] == "watchdog" and end["session"] == trip["session"]


def test_stray_frames_are_counted_and_ignored():
    n = 40
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET) as emu:
        with connect(emu) as c, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stray:
            stray.settimeout(5)
            session = int(c.get("session"))
            first, _, _ = run(c, n // 2)
            example = bytes.fromhex(doc_examples()["COMMAND"][0])  # session 0x1A2B3C4D
            assert decode_doc("COMMAND", example)["session"] != session
            impostor = frame_bytes("COMMAND", {"session": session, "sequence": n // 2, "n": 1, "values": [1.0]}, n=1)
            corrupted = bytearray(impostor)
            corrupted[30] ^= 0x10
            for datagram in (example, impostor, b"not a frame at all", bytes(corrupted)):
                stray.sendto(datagram, ("127.0.0.1", emu.port))
            hello = frame_bytes("HELLO", {"nonce": 77, "contract_hash": emu.contract_hash, "period_ns": 1000000,
                                          "n_command": 1, "n_measure": len(CH.measure), "safe_command": [0.0]}, n=1)
            stray.sendto(hello, ("127.0.0.1", emu.port))
            reject = decode_doc("REJECT", stray.recv(512))
            statuses = first
            for k in range(n // 2, n):
                statuses.append(c.exchange(k * H, [command(k)]))
            values = c.values
            counters = emu.counters()
            rejected = c.get("rejected")
    assert statuses == [OK] * n
    assert values == simulate([command(k) for k in range(n)])[n]  # the impostor's u = 1 was never applied
    assert counters["rejected_session"] == 2  # another session's id, and the right id from another address
    assert counters["rejected_format"] == 2  # garbage, and a bit flipped
    assert counters["busy"] == 1 and reject["reason"] == 5 and reject["nonce"] == 77
    assert rejected == 0


def test_the_adapter_drops_foreign_and_late_measurements():
    """A fake rig (the document's tables, in Python) answers each command with a frame of another session, then
    the reply to the previous command, then the right one."""
    rig = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rig.bind(("127.0.0.1", 0))
    rig.settimeout(5)
    S, n_measure = 0x5EED, len(CH.measure)

    def measurement(session, echo, value):
        return frame_bytes("MEASUREMENT", {"session": session, "command_sequence": echo, "n": n_measure,
                                           "valid": (1 << n_measure) - 1, "values": [value] * n_measure,
                                           "timestamp_ns": time.monotonic_ns(), "sample_ns": time.monotonic_ns()},
                           n=n_measure)

    def serve():
        data, peer = rig.recvfrom(512)
        hello = decode_doc("HELLO", data)
        rig.sendto(frame_bytes("WELCOME", {"session": S, "nonce": hello["nonce"], "contract_hash": hello["contract_hash"],
                                           "hello_timestamp_ns": hello["timestamp_ns"], "watchdog_periods": 10,
                                           "receive_ns": time.monotonic_ns(), "timestamp_ns": time.monotonic_ns()}), peer)
        rig.sendto(measurement(S, 0xFFFFFFFF, -1.0), peer)
        for k in range(5):
            data, peer = rig.recvfrom(512)
            assert decode_doc("COMMAND", data)["sequence"] == k
            rig.sendto(measurement(S + 1, k, 666.0), peer)
            if k:
                rig.sendto(measurement(S, k - 1, 555.0), peer)
            rig.sendto(measurement(S, k, float(k)), peer)

    server = threading.Thread(target=serve, daemon=True)
    server.start()
    try:
        c = RigClient("127.0.0.1", rig.getsockname()[1], CH.command, CH.measure, period=H, receive_timeout=1.0)
        assert c.values == [-1.0] * n_measure
        for k in range(5):
            assert c.exchange(k * H, [0.0]) == OK
            assert c.values == [float(k)] * n_measure
        assert c.get("rejected") == 5 and c.get("late") == 4 and c.get("lost") == 0
        c.close()
    finally:
        server.join(5)
        rig.close()


def test_a_contract_or_period_the_rig_does_not_serve_is_refused_with_the_reason():
    with Emulator(parameters=PARAMS) as emu:
        with pytest.raises(RigClientError, match=r"refused the session \(contract mismatch\): contract 0x"):
            connect(emu, measure=CH.measure[::-1])
        with pytest.raises(RigClientError, match=r"refused the session \(contract mismatch\): rig has 1 command, 7"):
            connect(emu, measure=CH.measure[:3])
        with pytest.raises(RigClientError, match=r"period or step not served\): period 0.05 ms outside"):
            connect(emu, period=5e-5)


def test_no_rig_listening_is_a_clear_error():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(RigClientError, match=rf"no rig server at 127.0.0.1:{port}: connection refused"):
        RigClient("127.0.0.1", port, CH.command, CH.measure, period=H, receive_timeout=0.01)


def test_a_sensor_dropout_holds_the_channels_last_valid_value():
    n = 200
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, dropout=0.2, seed=6) as emu:
        with connect(emu) as c:
            masks, rows = [int(c.get("valid"))], [c.values]  # the initial sample draws its dropouts too
            for k in range(n):
                assert c.exchange(k * H, [command(k)]) == OK
                rows.append(c.values)
                masks.append(int(c.get("valid")))
            dropouts = c.get("dropouts")
    expected = simulate([command(k) for k in range(n)])
    last = [math.nan] * len(CH.measure)  # NaN until a channel's first valid sample
    for k in range(n + 1):
        for i in range(len(CH.measure)):
            if masks[k] >> i & 1:
                last[i] = expected[k][i]
            assert rows[k][i] == last[i] or (math.isnan(rows[k][i]) and math.isnan(last[i])), (k, i)
    invalid = sum(bin(~m & 0x7F).count("1") for m in masks)
    assert dropouts == invalid == emu.report["dropouts"]
    assert 0.1 < invalid / ((n + 1) * 7) < 0.3  # 20 %, 1407 draws


def test_an_injected_delay_is_part_of_the_round_trip():
    """Replies held 2 ms + uniform [0, 1] ms: every round trip is at least 2 ms (the delay is network time: the
    rig stamps its send time before the delay)."""
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, delay_ms=2.0, jitter_ms=1.0) as emu:
        with connect(emu, receive_timeout=0.5) as c:
            trips = []
            for k in range(30):
                assert c.exchange(k * H, [command(k)]) == OK
                trips.append(c.get("round_trip"))
    assert min(trips) >= 2e-3
    assert emu.report["delayed"] >= 30


def test_with_the_wall_clock_the_emulated_plant_keeps_moving_between_commands():
    """clock=wall: a command applies from the period its arrival falls in, the previous one held until then. After
    command 0, 100 ms of silence at a 20 ms period: command 1 lands in the period the server's clock puts it in (5 on
    an idle machine, later on a loaded one), not in period 1 as with clock=sequence. The client's clock brackets the
    server's time between the two arrivals, so the test names the periods it may fall in without guessing the load."""
    period = 20e-3
    with Emulator(parameters=PARAMS, watchdog_periods=QUIET, clock="wall") as emu:
        with connect(emu, period=period) as c:
            t0 = time.monotonic()
            assert c.exchange(0.0, [0.4]) == OK
            t1 = time.monotonic()
            time.sleep(0.1)
            t2 = time.monotonic()
            assert c.exchange(period, [-0.4]) == OK
            t3 = time.monotonic()
            after = c.values

    def plant_after(commands):
        b = FMUBlock("plant", fmu("actuator"), parameters=expand_for_fmu(fmu("actuator"), PARAMS), inputs=["u"],
                     outputs=list(CH.measure), step_size=period)
        try:
            for k, u in enumerate(commands):
                y = b.step(k * period, {"u": u})
            return [y[n] for n in CH.measure]
        finally:
            b.terminate()

    # the server rounds the time between arrivals to whole periods; that time lies in [t2 - t1, t3 - t0]
    earliest, latest = round((t2 - t1) / period), round((t3 - t0) / period)
    assert earliest >= 5
    assert after in [plant_after([0.4] * j + [-0.4]) for j in range(earliest, latest + 1)]
    assert after != plant_after([0.4, -0.4])


def test_the_daq_stub_serves_sessions_with_every_channel_invalid():
    """The DAQ driver's template drives nothing: the protocol works, every sample is a dropout (NaN held)."""
    server = subprocess.Popen([str(BUILD / "rig_server"), "--port", "0", "--driver", "daq-stub", "--command",
                               ",".join(CH.command), "--measure", ",".join(CH.measure)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    try:
        import json

        port = json.loads(server.stdout.readline())["port"]
        c = RigClient("127.0.0.1", port, CH.command, CH.measure, period=H, receive_timeout=0.5)
        assert all(c.exchange(k * H, [0.0]) == OK for k in range(5))
        assert all(math.isnan(v) for v in c.values) and c.get("valid") == 0
        assert c.get("dropouts") == 6 * len(CH.measure)  # the initial sample and five replies
        c.close()
    finally:
        server.terminate()
        server.wait(10)


# --- start-up: refused before "ready" with the server's and the plant's own words (exit status 2) ----------------

def _unzipped(tmp_path, name="actuator"):
    d = tmp_path / "unzipped"
    with zipfile.ZipFile(fmu(name)) as z:
        z.extractall(d)
    return d


def _zipped(d, path):
    with zipfile.ZipFile(path, "w") as z:
        for f in sorted(d.rglob("*")):
            z.write(f, f.relative_to(d).as_posix())
    return path


@pytest.mark.parametrize("kwargs, said", [
    ({"port": 70000}, "--port = 70000 is not a number in [0, 65535]"),
    ({"watchdog_periods": 0}, "--watchdog-periods = 0 is not a number in [1, 10000]"),
    ({"kill_after_commands": -1}, "--kill-after-commands = -1 is not a number in [1, 1e+15]"),
    ({"seed": -1}, "--seed = -1 is not a number in [0, 1e+15]"),
])
def test_a_refused_option_is_reported_in_the_servers_words_every_time(kwargs, said):
    """The server exits at once with its message on stderr; the error must carry it (it was lost in about half
    the runs: the error was built before the stderr reader had read it) and say how the server ended."""
    for _ in range(5):  # the lost message was a race: each of these runs lost it with probability ~1/2
        emu = Emulator(**kwargs)
        try:
            with pytest.raises(EmulatorError) as raised:
                emu.start()
        finally:
            emu.close()
        text = str(raised.value)
        assert said in text and "the server exited with status 2" in text and "within" not in text, text
        assert raised.value.started is False


def test_the_command_line_exits_with_status_2_for_a_refused_argument():
    for args, said in ((["--port", "70000"], "--port = 70000 is not a number in [0, 65535]"),
                       (["--port", "0", "--report-s", "nan"], "--report-s: got nan; expected a finite number >= 0"),
                       (["--port", "0", "--report-s", "-5"], "--report-s: got -5; expected a finite number >= 0")):
        r = subprocess.run([sys.executable, "-m", "hardware.emulator", *args], capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 2 and said in r.stderr, r.stderr


def test_a_truncated_plant_binary_is_named_before_the_server_starts(tmp_path):
    d = _unzipped(tmp_path)
    so = d / "binaries" / "linux64" / "actuator.so"
    so.write_bytes(so.read_bytes()[: so.stat().st_size // 2])
    bad = _zipped(d, tmp_path / "truncated.fmu")
    with pytest.raises(ValueError, match=r"truncated.fmu: binaries/linux64/actuator.so is truncated: .* but the "
                                         r"file has \d+ bytes \(rebuild or replace the FMU\)"):
        Emulator(fmu=bad)


@pytest.mark.parametrize("probe", [True, False], ids=["probed", "crash in the server"])
def test_a_corrupt_plant_binary_names_the_binary(tmp_path, monkeypatch, probe):
    """Random bytes after the first 8 KiB, same size: the ELF headers pass, dlopen crashes (SIGSEGV or an ld.so
    assertion). cosim.binary_check's load probe finds it before the server starts (a ValueError); should a binary
    pass the probe and still kill the server in dlopen, the server's last word says it was loading the binary,
    and the error names the FMU, the binary and how the server died."""
    d = _unzipped(tmp_path)
    so = d / "binaries" / "linux64" / "actuator.so"
    data = bytearray(so.read_bytes())
    rng = random.Random(1)
    data[8192:] = bytes(rng.randrange(256) for _ in range(len(data) - 8192))
    so.write_bytes(bytes(data))
    bad = _zipped(d, tmp_path / "corrupt.fmu")
    if not probe:
        monkeypatch.setattr("hardware.emulator.probe_load", lambda path: None)
    with pytest.raises(ValueError if probe else EmulatorError) as raised:
        emu = Emulator(fmu=bad)
        try:
            emu.start()
        finally:
            emu.close()
    text = str(raised.value)
    assert "corrupt.fmu: " in text and "binaries/linux64/actuator.so" in text and "within" not in text, text
    if isinstance(raised.value, EmulatorError):  # found by the crash, not by the check before it
        assert "loading its binary binaries/linux64/actuator.so killed the server: the binary is corrupt" in text
        assert "the server was killed by signal" in text or "the server exited with status" in text, text


@pytest.mark.parametrize("parameters, said", [
    ({"line_segments": 1000}, "fmi2SetInteger: parameter line_a_segments = 1000 is outside the allowed range [1, 64]"),
    ({"line_length": -1}, "fmi2SetReal: parameter line_a_length = -1 m is outside the allowed range [0.01, 100] m"),
])
def test_a_plant_parameter_the_fmu_refuses_stops_the_start_with_the_fmus_whole_message(parameters, said):
    """The plant is instantiated and initialised once before "ready": a refused parameter is found then, not
    by the first client, and the message is the FMU's, whole."""
    emu = Emulator(parameters=parameters)
    try:
        with pytest.raises(EmulatorError) as raised:
            emu.start()
    finally:
        emu.close()
    text = str(raised.value)
    assert f"plant FMU: initialization failed: {said}" in text and "exited with status 2" in text, text


def test_a_plant_fmu_whose_guid_its_binary_does_not_know_stops_the_start(tmp_path):
    d = _unzipped(tmp_path)
    md = d / "modelDescription.xml"
    text = md.read_text()
    guid = re.search(r'guid="(\{[^"]+\})"', text).group(1)
    wrong = "{00000000-0000-0000-0000-000000000000}"
    md.write_text(text.replace(guid, wrong))
    emu = Emulator(fmu=_zipped(d, tmp_path / "wrong_guid.fmu"))
    try:
        with pytest.raises(EmulatorError) as raised:
            emu.start()
    finally:
        emu.close()
    said = str(raised.value)
    assert "plant FMU: fmi2Instantiate failed: " in said and wrong in said and guid in said, said


def test_a_long_refusal_is_cut_after_a_whole_word_and_reported_whole():
    """A REJECT's text field holds 64 bytes (PROTOCOL.md): a longer message arrives cut after its last whole word
    that fits, with "…", and the server's report has it whole. (The driver is given one measurement value
    reference fewer than the contract has, which it finds when a session begins.)"""
    emu = Emulator(parameters=PARAMS)
    i = next(i for i, a in enumerate(emu.args) if a.startswith("measure_vr="))
    emu.args[i] = emu.args[i].rsplit(",", 1)[0]
    with emu:
        with pytest.raises(RigClientError) as raised:
            connect(emu)
        reject = emu.wait_event("reject", 5)
    whole = (f"fmu driver: the contract has 1 command and {len(CH.measure)} measurement channels, the driver was "
             f"given 1 and {len(CH.measure) - 1} value references")
    assert reject["message"] == whole
    sent = str(raised.value).split("refused the session (driver failure): ", 1)[1]
    assert sent.endswith("…") and len(sent.encode()) <= 64
    kept = sent[:-1]
    assert whole.startswith(kept) and whole[len(kept)] == " ", sent  # cut before a space: the last word whole
