"""Benchmarks (``make bench``): wall time of the plant FMU through fmpy, as a ratio to real time.

Measured, never asserted: the tests check behaviour, this prints times.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .fmu_block import FMUBlock

FMU_DIR = Path(__file__).resolve().parents[1] / "fmus" / "build"
OUTPUTS = ["p_valve_a", "p_valve_b", "p_chamber_a", "p_chamber_b", "x_piston", "v_piston", "F_load",
           "mdot_valve_a", "mdot_valve_b", "mdot_chamber_a", "mdot_chamber_b"]


def time_actuator(segments: int, duration: float = 10.0, step: float = 1e-3, line_length: float = 10.0,
                  amplitude: float = 0.3, frequency_hz: float = 1.0, fmu_path: Path | None = None) -> dict:
    """Run the actuator FMU (co-simulation, as an FMUBlock) with u = amplitude sin(2 pi f t), reading all
    eleven contract outputs every step; return the wall time (s) and the real-time factor."""
    block = FMUBlock("bench", fmu_path or FMU_DIR / "actuator.fmu", step_size=step, inputs=["u"], outputs=OUTPUTS,
                     parameters={"line_segments": segments, "line_length": line_length})
    try:
        n = int(round(duration / step))
        u = amplitude * np.sin(2 * np.pi * frequency_hz * step * np.arange(n))
        start = time.perf_counter()
        for k in range(n):
            block.step(k * step, {"u": u[k]})
        wall = time.perf_counter() - start
    finally:
        block.terminate()
    return {"segments": segments, "wall_s": wall, "realtime_factor": duration / wall}


def main(segments=(2, 10, 20, 40, 64), repeats: int = 3) -> None:
    print("actuator FMU, 10 m line, 10 s of u = 0.3 sin(2 pi 1 Hz t), 1 ms communication step, fmpy co-simulation")
    print(f"{'N':>4} {'wall (s)':>10} {'x real time':>12} {'vs N=2':>8}")
    base = None
    for n in segments:
        wall = min(time_actuator(n)["wall_s"] for _ in range(repeats))
        base = base or wall
        print(f"{n:>4} {wall:>10.3f} {10.0 / wall:>12.0f} {wall / base:>8.2f}")
