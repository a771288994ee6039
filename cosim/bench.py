"""Benchmarks (``make bench``, ``python -m cosim bench [--only SECTION ...]``), one section each:

* ``plant``: the plant FMU through fmpy as a ratio to real time;
* ``master``: the master's own overhead per block-step (target <= 5 us);
* ``closed-loop``: one closed loop (10 m, N = 20) as a ratio to real time (target >= 50x), split into plant FMU,
  controller step (target <= 15 us), sensors, reference and master;
* ``robot``: the 2-DOF robot's closed loop, each controller (target >= 20x real time), and Herzig's section 7.2
  study, 36 cases on 2 workers (target <= 60 s on 2 cores);
* ``sweep``: the 32-case Turkseven grid (scenarios/sweeps/turkseven_paper.toml) through ``python -m cosim sweep``
  with 2 workers, as a user runs it (target <= 15 s on 2 cores);
* ``throughput``: a small sweep's cases per second on 1 and 2 local workers and on a Dask LocalCluster of 2;
* ``rig``: ``python -m hardware.bench --master`` (skipped with the reason when the emulator cannot start).

Measured, never asserted: the tests check behaviour, this prints times (best of ``repeats``; wall-clock times on
a shared machine vary, ratios measured back-to-back are the numbers to quote) with the machine's load before and
after each section, which they depend on.
"""
from __future__ import annotations

import functools
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

import numpy as np
from fmpy import read_model_description

from . import registry
from .blocks import Block, Port
from .contracts import contract_for_fmu
from .controller_factory import make_controller
from .fmu_block import FMUBlock
from .loop import build_loop
from .master import Master
from .scenario import REPO, load_scenario, scenario_from_dict
from .signals import CONTROLLER_BLOCK, PLANT_BLOCK, REFERENCE_BLOCK, SENSOR_BLOCK

FMU_DIR = Path(__file__).resolve().parents[1] / "fmus" / "build"
ACTUATOR = FMU_DIR / "actuator.fmu"
ROBOT_SCENARIO = REPO / "scenarios" / "herzig_disturbance.toml"


def time_actuator(segments: int | None = None, duration: float = 10.0, step: float = 1e-3, line_length: float = 10.0,
                  amplitude: float = 0.3, frequency_hz: float = 1.0, fmu_path: Path | None = None,
                  line_model: int | None = None) -> dict:
    """Run the actuator FMU (co-simulation, as an FMUBlock) with every command input = amplitude sin(2 pi f t),
    reading every output of its contract every step; return the wall time (s) and the real-time factor.
    ``segments``, ``line_model``: None keeps the FMU's defaults."""
    fmu_path = fmu_path or ACTUATOR
    contract = contract_for_fmu(fmu_path)
    chosen = {"line_segments": segments, "line_model": line_model}
    parameters = contract.expand_parameters({"line_length": line_length,
                                             **{k: v for k, v in chosen.items() if v is not None}})
    block = FMUBlock("bench", fmu_path, step_size=step, inputs=list(contract.commands),
                     outputs=list(contract.outputs), parameters=parameters)
    try:
        n = int(round(duration / step))
        u = amplitude * np.sin(2 * np.pi * frequency_hz * step * np.arange(n))
        start = time.perf_counter()
        for k in range(n):
            block.step(k * step, {c: u[k] for c in contract.commands})
        wall = time.perf_counter() - start
    finally:
        block.terminate()
    return {"segments": segments, "wall_s": wall, "realtime_factor": duration / wall}


class Timed(Block):
    """Wraps a block and adds the wall time of its step() calls to ``seconds``; counts them in ``calls``."""

    def __init__(self, block: Block):
        self.block = block
        self.seconds = 0.0
        self.calls = 0
        for attr in ("inputs", "outputs", "parameters", "sample_time", "direct_feedthrough"):
            setattr(self, attr, getattr(block, attr))

    def reset(self):
        self.block.reset()

    def initial_outputs(self):
        return self.block.initial_outputs()

    def step(self, t, inputs):
        start = time.perf_counter()
        out = self.block.step(t, inputs)
        self.seconds += time.perf_counter() - start
        self.calls += 1
        return out

    def terminate(self):
        self.block.terminate()


def timed_copy(master: Master) -> tuple[Master, dict[str, Timed]]:
    """A master with the same blocks (each wrapped in :class:`Timed`) and connections."""
    m = Master()
    timers = {name: m.add(Timed(b), name) for name, b in master.blocks.items()}
    for src, dst in master.connections:
        m.connect(src, dst)
    return m, timers


def closed_loop_scenario(kind: str, segments: int = 20, line_length: float = 10.0, duration: float = 10.0,
                         step: float = 1e-3):
    """The bench's closed loop: ``kind`` with its tuning rule on the actuator, F_ref = 5 + 15 sin(2 pi t) N."""
    return scenario_from_dict({
        "name": f"bench_{kind}", "duration": duration, "step": step,
        "plant": {"fmu": str(ACTUATOR), "parameters": {"line_length": line_length, "line_segments": segments}},
        "controller": {"kind": kind},
        "reference": {"type": "sine", "amplitude": 15.0, "frequency_hz": 1.0, "offset": 5.0}}, "bench")


def time_closed_loop(kind: str, segments: int = 20, line_length: float = 10.0, duration: float = 10.0,
                     step: float = 1e-3) -> dict:
    """One controller on the actuator FMU (the scenario loop, :func:`closed_loop_scenario`); wall time (s) split
    into FMU, Python blocks and master (everything else, recording included), master µs per block-step, and each
    block's µs per step (``us_per_step``: ``ctrl``, ``sensor``, ``ref``, ``plant``)."""
    return time_scenario(closed_loop_scenario(kind, segments, line_length, duration, step), kind)


def time_robot(kind: str, duration: float = 10.0) -> dict:
    """One controller on the robot2dof FMU: scenarios/herzig_disturbance.toml (1 kHz, 50 N held) for
    ``duration`` s, timed as :func:`time_closed_loop`."""
    sc = load_scenario(ROBOT_SCENARIO, [f"controller.kind={kind}", f"duration={duration}", f"window=[1.0, {duration}]"])
    return time_scenario(sc, kind)


def time_scenario(sc, kind: str) -> dict:
    """A scenario's loop timed block by block (:func:`time_closed_loop`)."""
    duration, step = sc.duration, sc.step
    loop = build_loop(sc, functools.partial(make_controller, sc.plant_name))
    m, timers = timed_copy(loop.master)
    try:
        start, cpu0 = time.perf_counter(), time.process_time()
        m.run(duration, step, progress=False)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu0
    finally:
        m.terminate()
    fmu = timers["plant"].seconds
    blocks = sum(t.seconds for n, t in timers.items() if n != "plant")
    calls = sum(t.calls for t in timers.values())
    master = wall - fmu - blocks
    return {"kind": kind, "wall_s": wall, "fmu_s": fmu, "python_s": blocks, "master_s": master,
            "master_us_per_block_step": 1e6 * master / calls, "realtime_factor": duration / wall,
            "cpu_s": cpu, "cpu_realtime_factor": duration / cpu if cpu > 0 else None,
            "us_per_step": {n: 1e6 * t.seconds / max(t.calls, 1) for n, t in timers.items()}}


class _Trivial(Block):
    """A block whose step costs almost nothing: the master's overhead is what remains."""

    def __init__(self, n_in: int, n_out: int, feedthrough: bool = True):
        self.inputs = tuple(Port(f"u{i}") for i in range(n_in))
        self.outputs = tuple(Port(f"y{i}") for i in range(n_out))
        self.direct_feedthrough = feedthrough
        self._out = {f"y{i}": 1.0 for i in range(n_out)}

    def initial_outputs(self):
        return dict(self._out)

    def step(self, t, inputs):
        return self._out


def master_overhead(steps: int = 20_000, repeats: int = 5, record: bool = True) -> dict:
    """The master's own cost per block-step (µs) on the scenario loop's shape with trivial blocks.

    Method: the same four blocks as a scenario (reference: 0 -> 1 signal; sensor: 4 -> 4, feedthrough;
    controller: 5 -> 3, feedthrough; plant: 1 -> 14, not feedthrough, the actuator contract's sizes) with steps
    that return a prebuilt dict.  overhead = (wall of the master's run - wall of the same number of bare step
    calls with prebuilt inputs) / (4 (N + 1)), best of ``repeats`` for each.  ``record``: through
    :meth:`Master.run` (every signal recorded into a DataFrame), else the step API with no observer.
    """
    m = Master()
    m.add(_Trivial(0, 1), "ref")
    m.add(_Trivial(4, 4), "sensor")
    m.add(_Trivial(5, 3), "ctrl")
    m.add(_Trivial(1, 14, feedthrough=False), "plant")
    for i in range(4):
        m.connect(f"plant.y{i}", f"sensor.u{i}")
        m.connect(f"sensor.y{i}", f"ctrl.u{i + 1}")
    m.connect("ref.y0", "ctrl.u0")
    m.connect("ctrl.y0", "plant.u0")
    h, n = 1e-3, steps + 1
    runs, bares = [], []
    blocks = list(m.blocks.values())
    inputs = [{p.name: 1.0 for p in b.inputs} for b in blocks]
    for _ in range(repeats):
        start = time.perf_counter()
        if record:
            m.run(steps * h, h, progress=False)
        else:
            m.setup(h, steps * h)
            m.initialize()
            while not m.done:
                m.step()
        runs.append(time.perf_counter() - start)
        start = time.perf_counter()
        for k in range(n):
            t = k * h
            for b, u in zip(blocks, inputs):
                b.step(t, u)
        bares.append(time.perf_counter() - start)
    per = 4 * n
    return {"run_us": 1e6 * min(runs) / per, "bare_us": 1e6 * min(bares) / per,
            "overhead_us": 1e6 * (min(runs) - min(bares)) / per, "record": record}


def machine() -> str:
    """Cores and load average: the ratios below are wall clock on this machine as loaded now."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return f"{platform.machine()}, {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"


PAPER_SWEEP = REPO / "scenarios" / "sweeps" / "turkseven_paper.toml"
THROUGHPUT_SWEEP = """base = "{base}"
duration = 1.0
window = [0.5, 1.0]
[grid]
"controller.kind" = ["smc", "mss"]
line_length = [2.0, 5.0]
"reference.frequency_hz" = [0.5, 1.0]
"""
"""The throughput sweep: 8 cases of 1 s (short, so that the cases' start-up and the pool's cost show)."""


def time_sweep_command(sweep: Path = PAPER_SWEEP, workers: int = 2) -> dict:
    """``python -m cosim sweep SWEEP --out TMP --workers N`` from a fresh results directory, as a user runs it
    (interpreter start-up, imports and the table included): wall time (s), the CPU time of the command and its
    workers (``cpu_s``, user + system), cases and their statuses."""
    import resource

    import pandas as pd

    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as tmp:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "cosim", "sweep", str(sweep), "--out", tmp, "--workers",
                            str(workers), "--no-progress"], capture_output=True, text=True, cwd=REPO)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if p.returncode not in (0, 1):
            raise RuntimeError(f"cosim sweep failed (exit {p.returncode}): {p.stderr.strip()}")
        df = pd.read_csv(Path(tmp) / "results.csv")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "cases": len(df), "statuses": df["status"].value_counts().to_dict(),
            "case_wall_s": float(df["wall_time_s"].sum())}


def sweep_throughput(workers: int | str) -> dict:
    """Cases per second of :data:`THROUGHPUT_SWEEP` through :func:`cosim.sweep.run_sweep`, in this process, on
    ``workers`` local processes or ``"dask"`` (a LocalCluster of 2 single-threaded worker processes; its start-up
    is reported apart, ``startup_s``)."""
    from .sweep import run_sweep

    startup = 0.0
    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as tmp:
        path = Path(tmp) / "sweep.toml"
        path.write_text(THROUGHPUT_SWEEP.format(base=(REPO / "scenarios" / "turkseven_mss.toml").as_posix()))
        if workers == "dask":
            from distributed import Client, LocalCluster

            start = time.perf_counter()
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
                    Client(lc) as client:
                client.wait_for_workers(2)
                startup = time.perf_counter() - start
                start = time.perf_counter()
                df = run_sweep(path, Path(tmp) / "out", scheduler=client, progress=False)
                wall = time.perf_counter() - start
        else:
            start = time.perf_counter()
            df = run_sweep(path, Path(tmp) / "out", workers=int(workers), progress=False)
            wall = time.perf_counter() - start
    return {"workers": workers, "cases": len(df), "wall_s": wall, "cases_per_s": len(df) / wall,
            "startup_s": startup, "failed": int((df["status"] == "failed").sum())}


def plant_alone(repeats: int = 3) -> dict:
    """The issue-6 target, the actuator FMU at 10 m with its default line (target >= 100x real time), next to the
    same loop on the cheapest plant (line_model 0, one segment): that one is what the 1 ms loop through fmpy and
    FMUBlock costs by itself, the ceiling of any plant's ratio."""
    default = min(time_actuator()["wall_s"] for _ in range(repeats))
    floor = min(time_actuator(1, line_model=0)["wall_s"] for _ in range(repeats))
    return {"default_x": 10.0 / default, "floor_x": 10.0 / floor, "default_wall_s": default, "floor_wall_s": floor}


def _plant_section(segments, repeats) -> None:
    start = {v.name: v.start for v in read_model_description(str(ACTUATOR)).modelVariables}
    r = plant_alone(repeats)
    print(f"plant alone: actuator FMU, 10 m, default line (line_model {start['line_a_model']}, N = "
          f"{start['line_a_segments']}, solver_tolerance {float(start['solver_tolerance']):g}): {r['default_x']:.0f}x real time "
          f"(target >= 100x);\n  the same loop on a one-segment steady line: {r['floor_x']:.0f}x (the fmpy/FMUBlock "
          f"ceiling of any plant)")
    print()
    print("actuator FMU, 10 m line, 10 s of u = 0.3 sin(2 pi 1 Hz t), 1 ms communication step, fmpy co-simulation")
    print(f"{'N':>4} {'wall (s)':>10} {'x real time':>12} {'vs N=2':>8}")
    base = None
    for n in segments:
        wall = min(time_actuator(n)["wall_s"] for _ in range(repeats))
        base = base or wall
        print(f"{n:>4} {wall:>10.3f} {10.0 / wall:>12.0f} {wall / base:>8.2f}")


def _master_section() -> None:
    print("master overhead per block-step (4 trivial blocks shaped like the scenario loop, 20000 steps; "
          "target <= 5 us)")
    for record in (True, False):
        r = master_overhead(record=record)
        print(f"  {'recording every signal' if record else 'no observer (step API)':<24} "
              f"{r['overhead_us']:6.2f} us  (run {r['run_us']:.2f} us - bare block calls {r['bare_us']:.2f} us)")


def _closed_loop_section(repeats: int, slow_s: float = 5.0) -> None:
    print("closed loop, 10 m line, N = 20, 10 s at 1 kHz, force reference 5 + 15 sin(2 pi 1 Hz t) N "
          f"(target >= 50x real time; best of {repeats}, one run when a run takes > {slow_s:g} s)")
    print(f"{'controller':>10} {'wall (s)':>9} {'x real time':>12} {'CPU (s)':>8} {'x (CPU)':>8} {'FMU (s)':>8} "
          f"{'Python (s)':>11} {'master (s)':>11} {'us/block-step':>14}")
    per_block = {}
    for kind in registry.kinds(contract_for_fmu(ACTUATOR).plant):
        runs = [time_closed_loop(kind)]
        while len(runs) < repeats and runs[0]["wall_s"] <= slow_s:
            runs.append(time_closed_loop(kind))
        r = min(runs, key=lambda r: r["wall_s"])
        per_block[kind] = r["us_per_step"]
        print(f"{kind:>10} {r['wall_s']:>9.3f} {r['realtime_factor']:>12.1f} {r['cpu_s']:>8.3f} "
              f"{r['cpu_realtime_factor']:>8.1f} {r['fmu_s']:>8.3f} {r['python_s']:>11.3f} {r['master_s']:>11.3f} "
              f"{r['master_us_per_block_step']:>14.2f}")
    print("  us per step of each block (controller target <= 15 us):")
    for kind, us in per_block.items():
        print(f"{kind:>10}   controller {us[CONTROLLER_BLOCK]:7.2f}   sensors {us[SENSOR_BLOCK]:6.2f}   "
              f"reference {us[REFERENCE_BLOCK]:6.2f}   plant FMU {us[PLANT_BLOCK]:8.1f}")


def _sweep_section() -> None:
    print(f"the 32-case Turkseven grid through `python -m cosim sweep {PAPER_SWEEP.relative_to(REPO)} --workers 2` "
          "(fresh directory, CLI start-up included; target <= 15 s on 2 cores)")
    r = time_sweep_command()
    statuses = ", ".join(f"{n} {s}" for s, n in r["statuses"].items())
    print(f"  {r['wall_s']:.1f} s for {r['cases']} cases ({statuses}); CPU {r['cpu_s']:.1f} s (command and "
          f"workers: {r['cpu_s'] / 2:.1f} s on 2 idle cores); the cases' own wall times add up to "
          f"{r['case_wall_s']:.1f} s")


def _throughput_section() -> None:
    print("sweep throughput: 8 cases of 1 s (2 controllers x 2/5 m x 0.5/1 Hz) through run_sweep")
    for workers in (1, 2, "dask"):
        try:
            r = sweep_throughput(workers)
        except ImportError as e:
            print(f"  {workers}: skipped ({e})")
            continue
        label = "Dask LocalCluster, 2 workers" if workers == "dask" else f"{workers} local worker(s)"
        extra = f" (cluster start-up {r['startup_s']:.1f} s, not counted)" if workers == "dask" else ""
        print(f"  {label:<30} {r['cases_per_s']:6.2f} cases/s  ({r['wall_s']:.1f} s, {r['failed']} failed){extra}")


def _rig_section(duration_s: float = 10.0) -> None:
    command = [sys.executable, "-m", "hardware.bench", "--master", "--duration-s", repr(duration_s)]
    print(f"the rig: `python -m hardware.bench --master --duration-s {duration_s:g}` (loopback to the emulator)")
    p = subprocess.run(command, capture_output=True, text=True, cwd=REPO)
    lines = (p.stdout + p.stderr).splitlines()
    missed = [ln for ln in lines if "[logStatusDiscard]" in ln]  # one per missed deadline: counted, not shown
    if p.returncode != 0:
        last = next((ln for ln in reversed(lines) if ln.strip()), f"exit status {p.returncode}")
        print(f"  skipped: the emulator cannot start or the bench failed: {last.strip()}")
        return
    for ln in lines:
        if "[logStatusDiscard]" not in ln:
            print(f"  {ln}")
    if missed:
        print(f"  ({len(missed)} logged missed deadlines of the master loop not shown)")


def _robot_section(repeats: int) -> None:
    """The 2-DOF robot: each controller's closed loop (target >= 20x real time) and the section 7.2 study of
    cosim.study_herzig, 36 cases on 2 workers (target <= 60 s)."""
    from .study_herzig import run_disturbance

    print("2-DOF robot (scenarios/herzig_disturbance.toml), 10 s at 1 kHz, 50 N load held (target >= 20x real time)")
    print(f"{'controller':>12} {'wall (s)':>9} {'x real time':>12} {'CPU (s)':>8} {'x (CPU)':>8} {'FMU (s)':>8} "
          f"{'Python (s)':>11} {'master (s)':>11}")
    for kind in registry.kinds("robot2dof"):
        r = min((time_robot(kind) for _ in range(repeats)), key=lambda r: r["wall_s"])
        print(f"{kind:>12} {r['wall_s']:>9.3f} {r['realtime_factor']:>12.1f} {r['cpu_s']:>8.3f} "
              f"{r['cpu_realtime_factor']:>8.1f} {r['fmu_s']:>8.3f} {r['python_s']:>11.3f} {r['master_s']:>11.3f}")
    with tempfile.TemporaryDirectory(prefix="herzig-bench-") as out:
        start = time.perf_counter()
        df = run_disturbance(Path(out), workers=2)
        wall = time.perf_counter() - start
    ran = df["status"].isin(["ok", "flagged"]).sum()
    print(f"Herzig section 7.2 study: {len(df)} cases x 6 s through run_sweep on 2 workers, {wall:.1f} s wall "
          f"({ran} ran; target <= 60 s on 2 cores)")


SECTIONS = ("plant", "master", "closed-loop", "robot", "sweep", "throughput", "rig")


def main(segments=(2, 10, 20, 24, 40, 64), repeats: int = 3, only: Sequence[str] | None = None) -> None:
    """Print the sections of the module docstring (``only``: those), each with the machine's load."""
    chosen = list(only or SECTIONS)
    unknown = [s for s in chosen if s not in SECTIONS]
    if unknown:
        raise ValueError(f"unknown bench section(s) {', '.join(unknown)}; the sections are {', '.join(SECTIONS)}")
    run = {"plant": lambda: _plant_section(segments, repeats), "master": _master_section,
           "closed-loop": lambda: _closed_loop_section(repeats), "robot": lambda: _robot_section(repeats),
           "sweep": _sweep_section,
           "throughput": _throughput_section, "rig": _rig_section}
    for name in chosen:
        print(f"== {name} ({machine()})")
        start = time.perf_counter()
        run[name]()
        print(f"   ({time.perf_counter() - start:.0f} s; after: {machine()})")
        print()
