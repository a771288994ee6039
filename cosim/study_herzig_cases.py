"""The Herzig study's cases until the sweep engine (issue 7, branch ``sweep``) is in main: :func:`run_cases` takes
the part of a sweep file the study writes (``base``, top-level overrides, ``[grid]``) and runs one scenario per case
through :func:`cosim.run.run_scenario`, in worker processes, into ``out/<case>/``. It returns the table
``cosim.sweep.run_sweep`` returns for the same file (columns ``case``, the swept keys as written, ``status``,
``wall_time_s``, ``error``, every metric of metrics.json), so :mod:`cosim.study_herzig` switches to the engine by
its import alone. No resume, retry or timeout: that is the engine's job.
"""

from __future__ import annotations

import itertools
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

__all__ = ["run_cases"]

_OWN_KEYS = ("base", "grid")


def _literal(value: Any) -> str:
    """A value as its TOML literal (what ``--set key=...`` takes)."""
    from .toml_writer import dumps_toml

    return dumps_toml({"v": value}).strip()[len("v = "):]


def _cell(value: Any) -> Any:
    """A swept value as the results table shows it: scalars as they are, arrays and tables as their TOML literal
    (as cosim.sweep_file.format_value)."""
    return value if isinstance(value, (bool, int, float, str)) else _literal(value)


def _flatten(prefix: str, value: Any) -> list[tuple[str, Any]]:
    """Top-level override tables as ``--set`` keys, key by key (tables merge into the base's, as a sweep's do)."""
    if isinstance(value, dict):
        return [kv for k, v in value.items() for kv in _flatten(f"{prefix}.{k}" if prefix else k, v)]
    return [(prefix, value)]


def _cases(data: dict[str, Any]) -> tuple[list[list[str]], list[dict[str, Any]]]:
    """(``--set`` overrides per case, swept values per case): every combination of the grid, the last key
    fastest; every other top-level key is an override of every case."""
    if "cases" in data or "presets" in data:
        raise ValueError("run_cases takes base, [grid] and overrides; [[cases]] and [presets] need cosim.sweep")
    common = [kv for k, v in data.items() if k not in ("base", "grid") for kv in _flatten(k, v)]
    grid = data.get("grid", {})
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise ValueError(f"grid.{k}: expected a non-empty array of values, got {v!r}")
    combos = list(itertools.product(*grid.values()))
    overrides = [[f"{k}={_literal(v)}" for k, v in [*common, *zip(grid, combo)]] for combo in combos]
    return overrides, [{k: _cell(v) for k, v in zip(grid, combo)} for combo in combos]


def _run_one(base: str, overrides: list[str], case_dir: str, traces: bool, plots: bool) -> dict[str, Any]:
    """One case in a worker: its metrics.json (status, wall time, error, metrics)."""
    from .run import run_scenario
    from .scenario import load_scenario

    return run_scenario(load_scenario(base, overrides), case_dir, progress=False, plots=plots, trace=traces).summary


def run_cases(sweep: str | os.PathLike, out: str | os.PathLike, *, workers: int | None = None,
              traces: bool = False, plots: bool = False):
    """Run the cases of the sweep file ``sweep`` into ``out/case-NNN/``; the results table (DataFrame, also
    ``out/results.csv``), one row per case in grid order.

    Raises ValueError for a sweep file this runner does not take (``[[cases]]``, presets) and
    cosim.scenario.ScenarioError for a case that is not a valid scenario, before any case runs."""
    import pandas as pd

    from .scenario import REPO, load_scenario

    sweep = Path(sweep)
    data = tomllib.loads(sweep.read_text(encoding="utf-8"))
    base = Path(data["base"])
    base = base if base.is_absolute() else next((p for p in (sweep.parent / base, REPO / base) if p.is_file()),
                                                REPO / base)
    overrides, rows = _cases(data)
    for case in overrides:  # every case valid before any runs
        load_scenario(base, case)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = [f"case-{i:03d}" for i in range(len(overrides))]
    n = min(workers or os.cpu_count() or 1, len(overrides))
    with ProcessPoolExecutor(max_workers=n) as pool:
        futures = [pool.submit(_run_one, str(base), case, str(out / name), traces, plots)
                   for case, name in zip(overrides, names)]
        summaries = []
        for i, f in enumerate(futures):
            summaries.append(f.result())
            print(f"  case {i + 1}/{len(futures)} {summaries[-1].get('status')}", file=sys.stderr)
    table = []
    for name, row, s in zip(names, rows, summaries):
        err = s.get("error") or {}
        table.append({"case": name, **row, "status": s.get("status"), "wall_time_s": s.get("wall_time_s"),
                      "error": err.get("message"), **(s.get("metrics") or {})})
    df = pd.DataFrame(table)
    df.to_csv(out / "results.csv", index=False)
    return df
