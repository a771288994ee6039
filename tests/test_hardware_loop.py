"""Scenarios against the rig emulator: ``--set plant.kind=rig --set plant.address=127.0.0.1:PORT`` runs a scenario
of the actuator against the emulated rig with the same controller; the same trace as the simulated plant at 0 %
loss; at 10 % loss the controller holds and the counters add up; a killed emulator is a clean error within one
period; the watchdog applies the safe command when the master is killed; SIGINT stops a real-time run cleanly.

The comparisons run unpaced (``realtime = false``): the emulated plant follows the command sequence numbers, so
scheduling jitter cannot change a value, only delay a reply past its receive timeout, which the adapter counts
(``plant.lost_frames``). The real-time runs use a 5 ms step, which this loaded 2-core machine holds where 1 ms
(the Python loop's ~0.3-1 ms per step under load) it does not."""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest

from conftest import ROOT
from cosim.checking import ScenarioError
from cosim.run import run_scenario
from cosim.scenario import load_scenario, scenario_from_dict
from hardware.emulator import Emulator

SCENARIO = ROOT / "scenarios" / "turkseven_smc.toml"
SHORT = ["duration=3", "window=[1.0, 3.0]"]  # two periods of the 1 Hz sine after the first second
QUIET = 1000  # emulator watchdog periods where the watchdog is not under test (1 s at 1 ms)
WATCHDOG = 20  # periods, 100 ms at the 5 ms real-time step: longer than this machine's (and CI's) scheduling stalls


# The real-time runs test pacing, the watchdog and SIGINT, not the line: their emulated plant is a coarse line
# (8 segments: 0.3 ms mean, 0.7 ms worst per 5 ms command here) so that the emulator holds its period with room to
# spare. With the default 24 segments the emulator needed 1.6-4.6 ms mean, 5.7-7.3 ms worst per 5 ms command on
# this 2-core machine: not real time, and the runs missed 10 deadlines in a row (README, "The rig": limits).
REALTIME_PLANT = ["line_segments=8"]


def plant_parameters(overrides=()):
    return load_scenario(SCENARIO, list(overrides)).plant_parameters


def rig(port: int, *more: str) -> list[str]:
    return ["plant.kind=rig", f"plant.address=127.0.0.1:{port}", *more]


def test_the_same_scenario_against_the_emulated_rig_gives_the_simulated_trace():
    """Tolerance 0: the emulator steps the same FMU binary with the same commands at the same communication points
    (sampling=end), and the protocol carries Reals bit for bit. A reply later than the 0.2 s receive timeout (a
    stall of this machine) would be held and counted; the comparison covers the steps before the first one."""
    sim = run_scenario(load_scenario(SCENARIO, SHORT), None, plots=False)
    with Emulator(parameters=plant_parameters(), watchdog_periods=QUIET) as emu:
        sc = load_scenario(SCENARIO, SHORT + rig(emu.port, "realtime=false", "plant.rig.receive_timeout=0.2"))
        real = run_scenario(sc, None, plots=False)
    assert sim.ok and real.ok, real.error
    lost = real.trace["plant.lost_frames"].to_numpy()
    clean = len(lost) if not lost.any() else int(np.argmax(lost > 0))
    assert clean > len(lost) // 2, f"{lost[-1]} measurements came later than 0.2 s"
    compared = [c for c in sim.trace.columns if c.split(".")[0] in ("ref", "sensor", "ctrl")] + \
        [f"plant.{n}" for n in sc.contract.measured + sc.contract.truth]
    for column in compared:
        assert np.array_equal(sim.trace[column].to_numpy()[:clean], real.trace[column].to_numpy()[:clean]), column
    if clean == len(lost):
        assert real.metrics == sim.metrics
    diagnostic = [f"plant.{n}" for n in sc.contract.outputs if n not in sc.contract.measured + sc.contract.truth]
    assert real.trace[diagnostic].isna().all().all()  # what no rig measures is not made up
    assert real.summary["rig"]["held_steps"] == real.summary["rig"]["lost_frames"] == lost[-1]


def test_at_10_percent_loss_the_controller_holds_and_the_counters_report_it():
    """10 % of the frames dropped each way (19 % of the exchanges). The run completes (max_missed = 10 in a row:
    0.19^10 per step), every missed measurement is either a dropped frame or a late reply, and the force tracking
    stays within a quarter of the lossless error: a held measurement delays the controller's input by one period
    (1 ms) on 19 % of the steps, a phase lag of 2 pi 1 Hz 1 ms = 0.36 degrees at the 1 Hz reference."""
    sim = run_scenario(load_scenario(SCENARIO, SHORT), None, plots=False)
    with Emulator(parameters=plant_parameters(), watchdog_periods=QUIET, loss=0.1, seed=7) as emu:
        real = run_scenario(load_scenario(SCENARIO, SHORT + rig(emu.port, "realtime=false",
                                                                      "plant.rig.receive_timeout=0.005")),
                            None, plots=False)
    assert real.ok, real.error
    r, counters = emu.report, real.summary["rig"]
    n = round(3 / 1e-3)
    assert counters["held_steps"] == counters["lost_frames"]
    assert counters["lost_frames"] - counters["late_frames"] == r["dropped_commands"] + r["dropped_replies"]
    p = 1 - 0.9 ** 2
    assert abs(counters["lost_frames"] - p * n) < 4 * math.sqrt(p * (1 - p) * n) + counters["late_frames"]
    assert real.trace["plant.lost_frames"].iloc[-1] <= counters["lost_frames"]  # recorded as the run went
    assert abs(real.metrics["mse_force"] / sim.metrics["mse_force"] - 1) < 0.25


def test_killing_the_emulator_gives_a_clean_error_within_one_period():
    """The emulator kills itself (SIGKILL) after answering command 500 (t = 0.499 s). The step of t = 0.5 s finds
    nothing listening (connection refused), or, if its command reached the dying server, misses its
    measurement and the next step finds nothing: the run fails at most one period after the kill, with the
    reason, and its partial trace."""
    with Emulator(parameters=plant_parameters(), watchdog_periods=QUIET, kill_after_commands=500) as emu:
        r = run_scenario(load_scenario(SCENARIO, SHORT + rig(emu.port, "realtime=false",
                                                                   "plant.rig.receive_timeout=0.5")),
                         None, plots=False)
    assert r.status == "failed"
    assert 0.5 - 1e-9 <= r.error_time <= 0.501 + 1e-9, r.error_time
    assert "connection refused (the server is not running)" in r.error, r.error
    assert len(r.trace) == round(r.error_time / 1e-3) + 1 or len(r.trace) == round(r.error_time / 1e-3)


def _master(port: int, out, duration: float = 30.0, *more: str) -> subprocess.Popen:
    """``python -m cosim run`` of the scenario against the rig at ``port``, real time, 5 ms step (``more``: further
    ``--set`` overrides)."""
    sets = [a for m in more for a in ("--set", m)]
    return subprocess.Popen([sys.executable, "-m", "cosim", "run", str(SCENARIO), "--out", str(out), "--no-plots",
                             "--set", "plant.kind=rig", "--set", f"plant.address=127.0.0.1:{port}",
                             "--set", "step=0.005", "--set", f"duration={duration}", "--set", "window=[0.0, 1.0]",
                             *sets], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_commands(emu: Emulator, master: subprocess.Popen, n: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while emu.counters()["commands"] < n:
        if master.poll() is not None:
            pytest.fail(f"the master stopped: {master.stderr.read()}")
        assert time.monotonic() < deadline, "the master sent no commands"
        time.sleep(0.05)


def test_the_watchdog_applies_the_safe_command_when_the_master_is_killed(tmp_path):
    """The master (a real-time scenario run, 5 ms step) is killed with SIGKILL: no BYE. The rig's watchdog
    (WATCHDOG = 20 periods, 100 ms) must not trip while the commands flow, and trip once after they stop, no
    earlier than 20 periods after the last command; how much later is the server's timer lateness, measured and
    reported by it, bounded here by 200 ms (twice the watchdog's time: a busy 2-core machine's scheduling delay)."""
    with Emulator(parameters=plant_parameters(REALTIME_PLANT), watchdog_periods=WATCHDOG) as emu:
        master = _master(emu.port, tmp_path / "run")
        try:
            _wait_for_commands(emu, master, 100)
            master.kill()
            killed_ns = time.monotonic_ns()
            master.wait(10)
            trip = emu.wait_event("watchdog", 10)
            end = emu.wait_event("session_end", 10, after=emu.events.index(trip))
        finally:
            master.kill()
            master.wait()
    trips = [e for e in emu.events if e["event"] == "watchdog"]
    assert len(trips) == 1
    # tripped after the kill; the last command is stamped when the server reads it, possibly just after the kill
    assert killed_ns < trip["trip_ns"] and trip["last_command_ns"] < trip["trip_ns"]
    assert trip["period_ns"] == 5_000_000 and trip["quiet_ns"] >= WATCHDOG * 5_000_000
    assert trip["quiet_ns"] - WATCHDOG * 5_000_000 == trip["late_ns"] < 2 * WATCHDOG * 5_000_000
    assert end["reason"] == "watchdog" and end["safe_command"] == [0.0] and end["safe_applied"]


def test_sigint_stops_a_real_time_run_with_the_rig_safe_and_the_trace_written(tmp_path):
    with Emulator(parameters=plant_parameters(REALTIME_PLANT), watchdog_periods=WATCHDOG) as emu:
        master = _master(emu.port, tmp_path / "run")
        try:
            _wait_for_commands(emu, master, 60)
            master.send_signal(signal.SIGINT)
            code = master.wait(30)
            stderr = master.stderr.read()
            ends = [e for e in emu.events if e["event"] == "session_end"]
        finally:
            master.kill()
            master.wait()
    assert code == 130, stderr
    assert "stopped by SIGINT at t = " in stderr
    summary = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert summary["status"] == "stopped" and summary["error"]["message"].startswith("stopped by SIGINT")
    assert summary["realtime"]["steps"] > 50 and "rig" in summary
    trace = (tmp_path / "run" / "trace.csv").read_text().splitlines()
    assert len(trace) - 2 == round(summary["simulated_until"] / 0.005) + 1  # header, units, every point to the stop
    assert ends[-1]["reason"] == "adapter ended the session" and ends[-1]["safe_applied"]
    assert not [e for e in emu.events if e["event"] == "watchdog"]  # the adapter's BYE came first


def test_sigint_stops_a_slow_motion_run_in_the_middle_of_its_wait(tmp_path):
    """At realtime = 1e-3 a 10 ms step lasts 10 s of wall time, almost all of it in the pacer's wait. One SIGINT
    during the wait for point 1 must end that wait (it is sliced and watches the stop request) and the run
    cleanly, with the trace written. Before, Python resumed the interrupted sleep for its remainder: the run
    could not end before point 1 was due, 10 s after step 0, so its wall time was over 10 s. The stop is seen
    within one 50 ms slice; the bound of 9 s is room for a loaded machine's start-up, not a measurement."""
    with Emulator(parameters=plant_parameters(REALTIME_PLANT), watchdog_periods=10000) as emu:  # 100 s
        master = _master(emu.port, tmp_path / "run", 30.0, "step=0.01", "realtime=1e-3")
        try:
            _wait_for_commands(emu, master, 1)  # command 0 sent: the pacer waits for point 1, due 10 s later
            master.send_signal(signal.SIGINT)
            code = master.wait(60)
            stderr = master.stderr.read()
        finally:
            master.kill()
            master.wait()
    assert code == 130, stderr
    assert "stopped by SIGINT at t = " in stderr and "Traceback" not in stderr, stderr
    summary = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert summary["status"] == "stopped" and summary["realtime"]["real_time_factor"] == 1e-3
    assert summary["realtime"]["steps"] == 1  # point 0; the wait for point 1 was cut short
    assert summary["wall_time_s"] < 9.0, summary["wall_time_s"]  # >= 10 s if the wait ran out; see above
    assert len((tmp_path / "run" / "trace.csv").read_text().splitlines()) >= 3  # header, units, point 0


def test_a_rig_run_is_paced_in_real_time():
    """The pacer never starts step k before k h on its clock (anchored when step 0 ends): 0.5 s of a 5 ms run
    take at least 0.495 s of wall-clock time. How much more they take is this machine's business (reported)."""
    with Emulator(parameters=plant_parameters(REALTIME_PLANT), watchdog_periods=WATCHDOG) as emu:
        r = run_scenario(load_scenario(SCENARIO, rig(emu.port, "step=0.005", "duration=0.5", "window=[0, 0.5]")),
                         None, plots=False)
    assert r.ok, r.error
    assert r.summary["wall_time_s"] >= 0.5 - 0.005
    report = r.summary["realtime"]
    assert report["steps"] == 101 and report["real_time_factor"] == 1.0
    assert 0 <= report["overruns"] <= 101


@pytest.mark.parametrize("override, key, problem", [
    (["plant.kind=rig"], "plant.address", "required"),
    (["plant.kind=rig", "plant.address=nowhere"], "plant.address", "is not host:port"),
    (["plant.kind=rig", "plant.address=127.0.0.1:70000"], "plant.address", "outside the allowed range [1, 65535]"),
    (["plant.address=127.0.0.1:50000"], "plant.address", 'is for plant.kind = "rig"'),
    (["plant.kind=robot"], "plant.kind", "'robot' is not one of"),
    (["plant.kind=rig", "plant.address=127.0.0.1:50000", "plant.rig.period=0.002"], "plant.rig.period",
     "is set from step"),
    (["plant.kind=rig", "plant.address=127.0.0.1:50000", "plant.rig.recieve_timeout=0.002"],
     "plant.rig.recieve_timeout", "did you mean 'receive_timeout'"),
    (["plant.kind=rig", "plant.address=127.0.0.1:50000", "plant.rig.max_missed=0"], "plant.rig.max_missed",
     "out of range"),
    (["realtime=-1"], "realtime", "expected true, false or a real-time factor in [0.001, 1000], got integer -1"),
    (["realtime=1e-9"], "realtime", "expected true, false or a real-time factor in [0.001, 1000], got float 1e-09"),
])
def test_rig_keys_are_checked_with_the_key_named(override, key, problem):
    with pytest.raises(ScenarioError) as e:
        load_scenario(SCENARIO, override)
    assert e.value.key == key and problem in e.value.problem, str(e.value)


def test_the_swap_is_one_key_and_the_resolved_scenario_says_so():
    sc = load_scenario(SCENARIO, ["plant.kind=rig", "plant.address=127.0.0.1:50000"])
    assert sc.rig.host == "127.0.0.1" and sc.rig.port == 50000 and sc.realtime == 1.0
    assert sc.rig.fmu_parameters(sc.step) == {"rig_host": "127.0.0.1", "rig_port": 50000, "period": 1e-3,
                                              "receive_timeout": 5e-4}
    again = load_scenario(SCENARIO)  # the controller and its gains are the simulated plant's
    assert (sc.controller_kind, sc.gains, sc.plant_parameters) == (again.controller_kind, again.gains,
                                                                  again.plant_parameters)
    text = sc.to_toml()
    assert 'kind = "rig"' in text and 'address = "127.0.0.1:50000"' in text
    assert "realtime" not in text  # real time is a rig's default
    for more in ([], ["realtime=false"], ["realtime=0.5"]):  # the resolved scenario reruns as it ran
        sc = load_scenario(SCENARIO, ["plant.kind=rig", "plant.address=127.0.0.1:50000", *more])
        again = scenario_from_dict(tomllib.loads(sc.to_toml()))
        assert (again.rig, again.realtime) == (sc.rig, sc.realtime)
