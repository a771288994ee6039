"""Shared test helpers: where the built FMUs are and a plain co-simulation loop over one FMU."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cosim.fmu_block import FMUBlock

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "fmus" / "build"


def fmu(name: str) -> Path:
    path = BUILD / f"{name}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run `make fmus` (make test does)")
    return path


def simulate(name: str, stop: float, step: float = 1e-3, parameters: dict | None = None, inputs=None,
             outputs: list[str] | None = None) -> pd.DataFrame:
    """Co-simulate one FMU alone; inputs is {name: value or f(t)} held over each step. Rows at t = 0, h, ..."""
    inputs = inputs or {}
    block = FMUBlock(name, fmu(name), parameters=parameters, inputs=list(inputs), outputs=outputs, step_size=step)
    try:
        n = int(round(stop / step))
        rows = [block.initial_outputs()]
        for k in range(n):
            t = k * step
            rows.append(block.step(t, {key: (v(t) if callable(v) else v) for key, v in inputs.items()}))
    finally:
        block.terminate()
    return pd.DataFrame(rows, index=pd.Index(np.arange(n + 1) * step, name="time"))
