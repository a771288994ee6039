"""The main job (``python -m cosim demo --out out/``): both controllers on a 10 m line, through the sweep engine.

Four cases of one sweep (:data:`CASES`, base scenarios/turkseven_mss.toml, :mod:`cosim.sweep`), each into its own
result directory under OUT with its trace and plots (see cosim.run for the files):

* ``smc_sine``, ``mss_sine``: the Turkseven scenario as it is (1 Hz sine, 10 m line), one per controller;
* ``smc_step``, ``mss_step``: the same with the sweep's built-in ``step`` preset (5 -> 20 N at 1.5 s, evaluated
  from the step to 4 s; :mod:`cosim.sweep_file`).

Then prints the MSE table (MSE_F, MSE_V, chamber-pressure-estimate MSE, step settling time, overshoot and undershoot),
writes it as OUT/summary.csv and OUT/summary.json, and draws OUT/comparison.png: the force tracking of the
two controllers side by side (columns), sine and step (rows), on the same force scale per row.  The sweep's own
OUT/results.csv (every metric of the four runs) is written too.  The demo always runs its cases again.

Exit status: 0 when all four runs completed, 1 when one failed (the others are still written), 2 for a
scenario error.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

from .checking import ScenarioError
from .contracts import load_contract
from .controller_factory import make_controller
from .fmu_block import FMULoadError
from .loop import build_controller  # the run's own controller construction and error keys
from .overrides import parse_override
from .result_dir import OutputError, check_output_path
from .scenario import REPO, Scenario
from .signals import trace_signals
from .sweep_file import SweepError, sweep_from_dict

__all__ = ["BASE", "CASES", "RUNS", "check_controllers", "format_metrics", "format_table", "main"]

BASE = "scenarios/turkseven_mss.toml"
"""The demo's base scenario (relative to the repository); turkseven_smc.toml differs from it only in the controller."""
CASES = (
    {"name": "smc_sine", "controller.kind": "smc", "reference": "sine"},
    {"name": "mss_sine", "controller.kind": "mss", "reference": "sine"},
    {"name": "smc_step", "controller.kind": "smc", "reference": "step"},
    {"name": "mss_step", "controller.kind": "mss", "reference": "step"},
)
"""The sweep's case list: the run name (its directory), the controller, the reference preset.  The step preset
holds 5 N and steps to 20 N at 1.5 s (environment 0.5 -> 2 cm), evaluated from the step to 4 s."""
RUNS = tuple(c["name"] for c in CASES)


def _f(v: Any, fmt: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, fmt)


def format_metrics(summary: Mapping[str, Any]) -> str:
    """A few lines describing one run's metrics (used by ``python -m cosim run``).

    The tracking error of the reference's quantity is labelled as the paper does (``MSE_F`` for a force)."""
    m = summary.get("metrics") or {}
    units = summary.get("metric_units") or {}
    w = summary.get("window") or [None, None]
    lines = [f"{summary.get('scenario')}: {str(summary.get('controller')).upper()} on the {summary.get('plant')}, "
             f"status {summary.get('status')}, window [{_f(w[0], 'g')}, {_f(w[1], 'g')}] s"]
    lines += [f"  flagged: {reason}" for reason in summary.get("flag_reasons") or []]
    tracking = next((k for k in m if k.startswith("mse_") and f"rms_{k[4:]}_error" in m), None)
    if tracking:
        q = tracking[4:]
        u = units.get(f"rms_{q}_error", "")
        lines.append(f"  MSE_{q[0].upper()} = {_f(m.get(tracking))} {u}^2   (RMS {_f(m.get(f'rms_{q}_error'))} {u}, "
                     f"max |e| {_f(m.get(f'max_abs_{q}_error'))} {u})")
    if m.get("mse_virtual") is not None:  # a cascaded controller's inner input (MSS); none for the SMC
        lines.append(f"  MSE_V = {_f(m.get('mse_virtual'))} {units.get('mse_virtual', '').rstrip('2')}^2")
    for k in m:
        if k.startswith("stiffness_"):
            axis = k[len("stiffness_"):]
            lines.append(f"  under the load along {axis}: displacement {_f(1e3 * m[f'displacement_{axis}'], '.4g')} mm, "
                         f"stiffness {_f(m[k], '.5g')} N/m")
    for k in m:
        if k.startswith("mse_") and k.endswith("_estimate"):
            q = k[4:-len("_estimate")]
            u = units.get(f"rms_{q}_estimate", "")
            each = ", ".join(f"{n[len('mse_estimate_'):]} {_f(v)}" for n, v in m.items()
                             if n.startswith("mse_estimate_") and units.get(n) == units.get(k))
            lines.append(f"  {q} estimate MSE = {_f(m.get(k))} {u}^2   (RMS {_f(m.get(f'rms_{q}_estimate'))} {u}; "
                         f"{each})")
    if summary.get("reference", {}).get("type") == "step":
        lines.append(f"  settling time (2 %) = {_f(m.get('settling_time'))} s, "
                     f"overshoot = {_f(m.get('overshoot_percent'))} %, undershoot = {_f(m.get('undershoot_percent'))} %")
    if m.get("max_excursion") is not None:
        lines.append(f"  environment displacement max |x - x_rest| = {100 * m['max_excursion']:.3g} cm")
    rt = summary.get("realtime_factor")
    lines.append(f"  wall time {_f(summary.get('wall_time_s'), '.2f')} s ({_f(rt, '.1f')} x real time)")
    return "\n".join(lines)


COLUMNS = (
    ("run", "run", "{}"),
    ("controller", "ctrl", "{}"),
    ("reference", "reference", "{}"),
    ("mse_force", "MSE_F (N²)", ".4g"),
    ("mse_virtual", "MSE_V (N²)", ".4g"),
    ("mse_pressure_estimate", "p_est MSE (Pa²)", ".3e"),
    ("rms_pressure_estimate_kpa", "p_est RMS (kPa)", ".3g"),
    ("settling_time", "settling (s)", ".3f"),
    ("overshoot_percent", "overshoot (%)", ".3g"),
    ("undershoot_percent", "undershoot (%)", ".3g"),
    ("max_excursion_cm", "|x - x_rest| max (cm)", ".2f"),
    ("status", "status", "{}"),
)


def _reference_label(ref: Mapping[str, Any]) -> str:
    t = ref.get("type")
    if t == "sine":
        return f"{ref['frequency_hz']:g} Hz sine"
    if t == "step":
        return f"step {ref['initial']:g}->{ref['final']:g} N"
    return str(t)


def table_rows(summaries: Sequence[tuple[str, Mapping[str, Any]]]) -> list[dict[str, Any]]:
    rows = []
    for name, s in summaries:
        m = s.get("metrics") or {}
        pe = m.get("mse_pressure_estimate")
        rows.append({
            "run": name, "controller": str(s.get("controller", "")).upper(),
            "reference": _reference_label(s.get("reference", {})),
            "mse_force": m.get("mse_force"), "mse_virtual": m.get("mse_virtual"),
            "mse_pressure_estimate": pe,
            "rms_pressure_estimate_kpa": None if pe is None else math.sqrt(pe) / 1e3,
            "settling_time": m.get("settling_time"), "overshoot_percent": m.get("overshoot_percent"),
            "undershoot_percent": m.get("undershoot_percent"),
            "max_excursion_cm": None if m.get("max_excursion") is None else 100 * m["max_excursion"],
            "status": s.get("status"),
        })
    return rows


def format_table(rows: Sequence[Mapping[str, Any]]) -> str:
    cells = [[h for _, h, _ in COLUMNS]]
    for r in rows:
        cells.append([(str(r.get(k)) if fmt == "{}" else _f(r.get(k), fmt)) for k, _, fmt in COLUMNS])
    widths = [max(len(c[i]) for c in cells) for i in range(len(COLUMNS))]
    out = []
    for n, c in enumerate(cells):
        out.append("  ".join(x.ljust(w) if i < 3 else x.rjust(w) for i, (x, w) in enumerate(zip(c, widths))))
        if n == 0:
            out.append("  ".join("-" * w for w in widths))
    return "\n".join(out)


def demo_sweep(overrides: Sequence[str] = ()):
    """The demo's sweep (:data:`CASES` on :data:`BASE`), ``--set`` overrides applied to every case."""
    data: dict[str, Any] = {"base": str(REPO / BASE), "cases": [dict(c) for c in CASES]}
    for text in overrides:
        key, value = parse_override(text)
        data[key] = value
    return sweep_from_dict(data, REPO, "demo")


def check_controllers(scenarios: Sequence[Scenario]) -> None:
    """Build each scenario's controller as its run will: a controller's refusal (a ``--set step`` below its
    sample-time range, a gain out of range) is the ScenarioError ``cosim run`` gives, before any case runs."""
    for sc in scenarios:
        build_controller(sc, functools.partial(make_controller, sc.plant_name))


def main(out: str | os.PathLike = "out", jobs: int | None = None, overrides: Sequence[str] = ()) -> int:
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        print(f"error: --jobs must be a whole number >= 1, got {jobs!r}", file=sys.stderr)
        return 2
    from .sweep import run_sweep

    try:
        out = check_output_path(out)
        sweep = demo_sweep(overrides)
        check_controllers(sweep.scenarios())  # every case checked before any runs
        jobs = jobs or min(len(CASES), os.cpu_count() or 1)
        print(f"demo: {len(CASES)} runs into {out}/ ({jobs} in parallel)", file=sys.stderr)
        df = run_sweep(sweep, out, workers=jobs, traces=True, plots=True, rerun=True, progress=False)
    except (ScenarioError, SweepError, OutputError, FMULoadError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    from .trace_csv import read_csv

    results = {}
    for name in RUNS:
        summary = json.loads((out / name / "metrics.json").read_text())
        trace_file = out / name / "trace.csv"
        results[name] = (summary, read_csv(trace_file) if trace_file.is_file() else None)
        _report(name, summary)
    del df
    return _finish(out, results)


def _finish(out: Path, results: dict[str, tuple]) -> int:
    rows = table_rows([(n, results[n][0]) for n in RUNS])
    print()
    print("Both controllers, 10 m line (Turkseven & Ueda 2017, Table I / Fig. 7-8 protocol); metrics over each run's "
          "evaluation window")
    print(format_table(rows))
    print("MSE_F: mean of (force reference - load force)^2; MSE_V: of (desired - actual valve force)^2 (MSS only); "
          "p_est: chamber-pressure estimate vs plant, (MSE_A + MSE_B)/2; settling: 2 % band of the step; "
          "see cosim/metrics.py")
    _write_summary(out, rows, {n: results[n][0] for n in RUNS})
    _comparison(out, results)
    print(f"wrote {out}/comparison.png, {out}/summary.csv, {out}/summary.json and "
          f"{', '.join(f'{out}/{n}/' for n in RUNS)}", file=sys.stderr)
    return 0 if all(results[n][0]["status"] != "failed" for n in RUNS) else 1


def _report(name: str, summary: Mapping[str, Any]) -> None:
    for w in summary.get("warnings") or ():
        print(f"warning: {name}: {w}", file=sys.stderr)
    if summary["status"] == "failed":
        e = summary["error"]
        at = f" at t = {e['time']:.6g} s" if e.get("time") is not None else ""
        print(f"  {name}: FAILED{at}: {e['message']}", file=sys.stderr)
        return
    print(f"  {name}: done in {summary['wall_time_s']:.1f} s", file=sys.stderr)
    for reason in summary.get("flag_reasons") or ():
        print(f"  {name}: flagged: {reason}", file=sys.stderr)


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.part")
    tmp.write_text(text)
    os.replace(tmp, path)


def _write_summary(out: Path, rows, summaries) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    _atomic_text(out / "summary.csv", buf.getvalue())
    _atomic_text(out / "summary.json", json.dumps({"rows": rows, "runs": summaries}, indent=2, default=str) + "\n")


def _comparison(out: Path, results) -> None:
    from .plots import plot_comparison  # matplotlib only when drawing

    panels = []
    for ref in ("sine", "step"):
        row = []
        for kind in ("smc", "mss"):
            name = f"{kind}_{ref}"
            summary, trace = results[name]
            if trace is None:  # a case that died before it wrote a trace
                row.append(None)
                continue
            title = (f"{kind.upper()}: {_reference_label(summary['reference'])}, "
                     f"{summary['plant_parameters']['line_length']:g} m line")
            if summary["status"] == "failed":
                title += f" (FAILED at {summary['error']['time']:.3g} s)"
            elif summary["status"] == "flagged":
                title += f" (flagged: {', '.join(summary['flags'])})"
            row.append((title, trace, summary.get("metrics"), summary["window"]))
        panels.append(row)
    signals = trace_signals(load_contract(results[RUNS[0]][0]["plant"]))
    plot_comparison(panels, out / "comparison.png", signals,
                    suptitle="Force tracking: standard SMC (left) vs multiple-sliding-surface with line model (right)")
