"""Loopback bench of the rig: round trip, deadline slack and wake-up lateness at 1 kHz.

::

    python -m hardware.bench [--duration-s 60] [--period-ms 1] [--master]

runs the emulator (the rig server with the actuator FMU) and ``fmus/build/rig_bench`` (the adapter's client
stepped by an absolute monotonic clock, in C) against it on 127.0.0.1, and prints p50 / p99 / max of

* the round trip: command sent to measurement received, minus the rig's own processing (the network and the
  two kernels' share; the rig stamps both ends),
* the deadline slack: the step's deadline (anchor + (k + 1) period) minus the end of its exchange; negative
  slack is an overrun,
* the wake-up lateness of the commander's periodic timer,
* the rig's I/O cycle (one FMU doStep of the plant),

with the machine's load, which these numbers depend on: wall-clock timings on a shared machine are only as good
as the machine is idle. ``--master`` also runs the SMC scenario (``scenarios/turkseven_smc.toml``) in the
master's real-time mode against the emulator for the same time and step: what a Python controller loop holds.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from typing import Any

from .contract import REPO, rig_channels
from .emulator import Emulator

__all__ = ["loopback", "master_loop", "format_loopback", "format_master", "main"]

BENCH = REPO / "fmus" / "build" / "rig_bench"
PARAMS = {"line_length": 10.0, "p_initial_a": 4.5e5, "p_initial_b": 4.76e5}  # scenarios/turkseven_*.toml


def machine_state() -> dict[str, Any]:
    """Load averages (1, 5, 15 min) and the number of CPUs."""
    return {"load_average": [round(x, 2) for x in os.getloadavg()], "cpus": os.cpu_count()}


def loopback(duration_s: float = 60.0, period_ms: float = 1.0, timeout_ms: float | None = None) -> dict[str, Any]:
    """One loopback run; the commander's statistics (s), the server's counters, and the machine state before
    and after."""
    ch = rig_channels("actuator")
    timeout_ms = 0.5 * period_ms if timeout_ms is None else timeout_ms
    before = machine_state()
    with Emulator(parameters=PARAMS, watchdog_periods=max(10, int(round(100 / period_ms)))) as emu:
        r = subprocess.run([str(BENCH), "--port", str(emu.port), "--command", ",".join(ch.command),
                            "--measure", ",".join(ch.measure), "--period-ms", repr(period_ms),
                            "--duration-s", repr(duration_s), "--timeout-ms", repr(timeout_ms)],
                           capture_output=True, text=True, timeout=duration_s + 60)
    if r.returncode != 0:
        raise RuntimeError(f"rig_bench failed: {r.stderr.strip()}")
    done = next(json.loads(line) for line in r.stdout.splitlines() if '"done"' in line)
    done["server"] = emu.report
    done["watchdog"] = [e for e in emu.events if e.get("event") == "watchdog"]
    done["machine_before"], done["machine_after"] = before, machine_state()
    done["duration_s"], done["timeout_ms"] = duration_s, timeout_ms
    return done


def master_loop(duration_s: float = 60.0, period_ms: float = 1.0) -> dict[str, Any]:
    """The SMC scenario in real time against the emulator: the pacer's and the rig adapter's reports."""
    from cosim.run import run_scenario
    from cosim.scenario import load_scenario

    scenario = REPO / "scenarios" / "turkseven_smc.toml"
    before = machine_state()
    with Emulator(parameters=load_scenario(scenario).plant_parameters,
                  watchdog_periods=max(10, int(round(100 / period_ms)))) as emu:
        # max_missed: the bench measures what a stall of this machine does instead of ending at the tenth miss
        sc = load_scenario(scenario, ["plant.kind=rig", f"plant.address=127.0.0.1:{emu.port}",
                                      f"step={period_ms * 1e-3!r}", f"duration={duration_s!r}",
                                      f"window=[0.0, {duration_s!r}]", "plant.rig.max_missed=1000000"])
        r = run_scenario(sc, None, plots=False)
    return {"status": r.status, "error": r.error, "realtime": r.summary.get("realtime"), "rig": r.summary.get("rig"),
            "wall_time_s": r.summary["wall_time_s"], "duration_s": duration_s, "period": period_ms * 1e-3,
            "machine_before": before, "machine_after": machine_state()}


def format_master(d: dict[str, Any]) -> str:
    """The master loop's real-time statistics as lines (µs)."""
    rt, rig = d["realtime"] or {}, d["rig"] or {}
    lines = [f"master loop (SMC scenario, real time, {d['period'] * 1e3:g} ms step, {d['duration_s']:g} s): "
             f"status {d['status']}, wall time {d['wall_time_s']:.1f} s"]
    if rt:
        lines.append(f"  pacer slack p50 {rt['slack_p50'] * 1e6:.1f}, p01 {rt['slack_p01'] * 1e6:.1f}, min "
                     f"{rt['slack_min'] * 1e6:.1f} µs; overruns {rt['overruns']} of {rt['steps']} "
                     f"({100 * rt['overruns'] / max(rt['steps'], 1):.1f} %), largest lag {rt['max_lag'] * 1e3:.1f} ms")
    if "round_trip" in rig:
        t = rig["round_trip"]
        lines.append(f"  adapter round trip p50 {t['p50'] * 1e6:.1f}, p99 {t['p99'] * 1e6:.1f}, max "
                     f"{t['max'] * 1e6:.1f} µs; lost {rig.get('lost_frames')}, late {rig.get('late_frames')}")
    if d["error"]:
        lines.append(f"  {d['error']}")
    b, a = d["machine_before"], d["machine_after"]
    lines.append(f"  machine: {b['cpus']} CPUs, load average {b['load_average']} before, {a['load_average']} after")
    return "\n".join(lines)


def format_loopback(d: dict[str, Any]) -> str:
    """The loopback statistics as a table (µs)."""
    s = d["server"]
    lines = [f"rig loopback: {d['steps']} steps of {d['period'] * 1e3:g} ms ({d['duration_s']:g} s), receive timeout "
             f"{d['timeout_ms']:g} ms",
             f"  {'':24s} {'p50':>9s} {'p99':>9s} {'max':>9s}  (µs)"]
    for name, st in (("round trip", d["round_trip"]), ("timer wake-up lateness", d["wake_late"])):
        lines.append(f"  {name:24s} {st['p50'] * 1e6:9.1f} {st['p99'] * 1e6:9.1f} {st['max'] * 1e6:9.1f}")
    st = d["slack"]  # its bad tail is the low end: 99 % of the steps had at least p01
    lines.append(f"  {'deadline slack':24s} {st['p50'] * 1e6:9.1f} {st['p01'] * 1e6:9.1f} {st['min'] * 1e6:9.1f}"
                 "  (p50, p01, min)")
    lines.append(f"  {'rig I/O cycle (FMU step)':24s} {s['cycle_mean_ns'] / 1e3:9.1f} {'':>9s} "
                 f"{s['cycle_max_ns'] / 1e3:9.1f}  (mean, max)")
    lines.append(f"  missed {d['missed']}, overruns {d['overruns']} ({100 * d['overruns'] / max(d['steps'], 1):.2f} %), "
                 f"late {d['late']}, rejected {d['rejected']}; server: commands {s['commands']}, "
                 f"watchdog trips {s['watchdog_trips']}")
    for e in d["watchdog"]:
        lines.append(f"  WATCHDOG tripped: no command for {e['quiet_ns'] / 1e6:.1f} ms")
    b, a = d["machine_before"], d["machine_after"]
    lines.append(f"  machine: {b['cpus']} CPUs, load average {b['load_average']} before, {a['load_average']} after")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hardware.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--duration-s", type=float, default=60.0)
    p.add_argument("--period-ms", type=float, default=1.0)
    p.add_argument("--timeout-ms", type=float, help="receive timeout (default: half the period)")
    p.add_argument("--master", action="store_true", help="also the SMC scenario in the master's real-time mode")
    p.add_argument("--json", action="store_true", help="print the raw results as JSON")
    a = p.parse_args(argv)
    results = {"loopback": loopback(a.duration_s, a.period_ms, a.timeout_ms)}
    if a.master:
        results["master"] = master_loop(a.duration_s, a.period_ms)
    if a.json:
        print(json.dumps(results, indent=2))
    else:
        print(format_loopback(results["loopback"]))
        if a.master:
            print(format_master(results["master"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
