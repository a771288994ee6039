"""Golden traces: short canonical closed-loop runs whose downsampled traces are committed in tests/refs/.

Each golden scenario is ``tests/refs/NAME.toml`` (a scenario file, run with its default gains from the
tuning rule) with its reference trace ``tests/refs/NAME.csv``: the signals of :func:`golden_signals` (from the
plant's contract: reference, measured and truth outputs, commands, estimates, inner input), every
:data:`DECIMATE`-th communication point (every 10 ms), 9 significant digits, with the units row of
cosim.master.write_csv.

:func:`compare` checks a new trace against a golden one with the tube comparison of :mod:`cosim.compare` (the
same as ``python -m cosim compare``) and fails on

* a signal of the golden trace missing from the new one,
* a different time range (start or end),
* a NaN or infinite value,
* a value outside the tube: half-height ``dy = max(RTOL * span, ATOL[unit])``, where ``span`` is ``max - min``
  of the signal in the golden trace, half-width :data:`TIME_TOL` = 0 s.

Tolerance and why (:data:`RTOL` = 5e-4, :data:`ATOL` = 1e-3 N, 1 Pa, 1 um, 1e-4 of the valve command, no time
tolerance).  Time: a golden trace and its rerun are sampled on the same communication grid ``t_k = k h`` of the
master, computed from k (not summed), so there is no time error to absorb; a tube wider in time would only let a
real change of phase through (1 ms of window on the 1 Hz sine hides a 0.36 degree lag).  Value: the
runs are deterministic, so on one machine a rerun is bit-identical.  What the band must absorb is
floating-point noise across machines, compilers, libm and NumPy versions: last-bit differences enter the
adaptive Dormand-Prince step control of the FMU (relative tolerance 1e-6) and the controllers' arithmetic,
and the closed loop carries them on.  ``python -m cosim refs --sensitivity`` measures both sides of the
band on every golden scenario (:func:`sensitivity`):

* noise-sized perturbations (:data:`NOISE_PERTURBATIONS`: the line length by 1 part in 1e9, the solver
  tolerance by 1 %, i.e. a different step sequence): at most 0.08 of the band (mss_2m_step, valve force
  F_V, where the valve crosses its dead band), 2e-4 or less elsewhere;
* small real changes (:data:`CHANGE_PERTURBATIONS`: the first gain +1 %, env_damping +1 %, one more line cell,
  the derivative filters at 45 instead of 50 Hz): at least 1.3 times the band (env_damping on smc_10m_sine),
  mostly 4 to 3000 times.

So a change that moves any signal by more than 0.05 % of its span fails, and the noise sits at least 12
times below that.  (Measured when the band was ``RTOL * span + ATOL``; the tube's ``max`` of the two is at most
2 times narrower, and only for nearly constant signals, where the floor is of the order of the span.)  (Numbers as measured with the controllers of this writing; rerun ``--sensitivity`` after
changing them.)  The unit floors only matter for nearly constant signals.  The 10 m golden runs start pre-filled (as
the turkseven scenarios), the 2 m step runs from vented lines (the filling transient); smc_10m_sine also
runs seeded sensor noise, so it depends on NumPy's PCG64 / standard_normal stream (stable since NumPy 1.17).
Short runs (1.5 s) keep the loop's amplification of small differences bounded.

``python -m cosim refs`` reruns all golden scenarios, prints the largest deviation of every signal from the
committed trace (in units and as a fraction of the band), and rewrites the CSV files.  ``--check`` only
compares (exit 1 on a failure).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from . import compare as tube
from .contracts import load_contract
from .run import run_scenario
from .scenario import REPO, load_scenario
from .signals import trace_signals
from .trace_csv import read_csv, write_csv

__all__ = ["REFS_DIR", "golden_signals", "DECIMATE", "RTOL", "ATOL", "TIME_TOL", "golden_names", "run_golden",
           "downsample", "tolerances", "compare", "write_golden", "read_golden", "main"]

REFS_DIR = REPO / "tests" / "refs"
DECIMATE = 10

RTOL = 5e-4
"""Allowed deviation as a fraction of the signal's span (max - min) in the golden trace."""

ATOL = {"N": 1e-3, "Pa": 1.0, "m": 1e-6, "": 1e-4, "1": 1e-4}
"""Floor of the allowed deviation by unit (the larger of it and RTOL * span); unknown units: 1e-6 of the signal's
scale."""

TIME_TOL = 0.0
"""Half-width of the tube in time (s): none, the golden trace and the rerun share the master's grid (see above)."""


def golden_names(refs_dir: Path = REFS_DIR) -> list[str]:
    """The golden scenarios: stems of tests/refs/*.toml."""
    return sorted(p.stem for p in Path(refs_dir).glob("*.toml"))


def run_golden(name: str, refs_dir: Path = REFS_DIR, overrides: Sequence[str] = (), controller_factory=None):
    """Run golden scenario ``name`` (no files written); returns the RunResult (full-rate trace)."""
    sc = load_scenario(Path(refs_dir) / f"{name}.toml", list(overrides))
    return run_scenario(sc, None, progress=False, plots=False, controller_factory=controller_factory)


def golden_signals(result) -> list[str]:
    """The signals of a run's trace a golden trace keeps (:meth:`cosim.signals.TraceSignals.golden`)."""
    return trace_signals(load_contract(result.summary["plant"])).golden(result.trace.columns)


def downsample(df: pd.DataFrame, every: int = DECIMATE, signals: Iterable[str] | None = None) -> pd.DataFrame:
    """Every ``every``-th row of the ``signals`` present in ``df`` (default: all columns; units kept)."""
    cols = [c for c in (df.columns if signals is None else signals) if c in df.columns]
    out = df.iloc[::every][cols].copy()
    units = df.attrs.get("units", {})
    out.attrs["units"] = {c: units.get(c, "") for c in cols}
    return out


def _round(df: pd.DataFrame, digits: int = 9) -> pd.DataFrame:
    out = df.apply(lambda c: c.map(lambda v: float(f"{v:.{digits}g}") if math.isfinite(v) else v))
    out.attrs["units"] = dict(df.attrs.get("units", {}))
    return out


def write_golden(df: pd.DataFrame, path: Path) -> None:
    """Write a downsampled trace as a golden CSV (atomic, 9 significant digits)."""
    write_csv(_round(df), path)


def read_golden(path: Path) -> pd.DataFrame:
    return read_csv(path)


def tolerances(ref: pd.DataFrame, rtol: float = RTOL, atol: Mapping[str, float] = ATOL,
               time_tol: float = TIME_TOL) -> dict[str, tube.Tolerance]:
    """The tube of each signal of the golden trace ``ref``: value_rel = rtol, value_abs = the unit's floor."""
    units = ref.attrs.get("units", {})
    out = {}
    for c in ref.columns:
        floor = atol.get(units.get(c, ""), None)
        if floor is None:
            x = ref[c].to_numpy(float)
            x = x[np.isfinite(x)]
            floor = 1e-6 * (float(np.max(np.abs(x))) if x.size else 1.0)
        out[c] = tube.Tolerance(value_rel=rtol, value_abs=floor, time_rel=0.0, time_abs=time_tol)
    return out


def compare(new: pd.DataFrame, ref: pd.DataFrame, rtol: float = RTOL, atol: Mapping[str, float] = ATOL,
            time_tol: float = TIME_TOL) -> tube.Comparison:
    """Tube comparison of trace ``new`` (downsampled, or full-rate: then taken at the golden trace's times) with the
    golden trace ``ref``; see the module docstring."""
    t_ref, t_new = ref.index.to_numpy(float), new.index.to_numpy(float)
    if t_new.size > t_ref.size:  # full-rate: the rows at the golden times, when it has them all
        idx = np.clip(np.searchsorted(t_new, t_ref - 1e-9), 0, t_new.size - 1)
        if np.all(np.abs(t_new[idx] - t_ref) <= 1e-9):
            new = new.iloc[idx]
    return tube.compare_traces(ref, new, tolerances(ref, rtol, atol, time_tol))


NOISE_PERTURBATIONS = (
    ("line_length x (1 + 1e-9)", lambda plant, gains: [f"line_length={plant['line_length'] * (1 + 1e-9)!r}"]),
    ("solver_tolerance +1 %", lambda plant, gains: [f"solver_tolerance={plant['solver_tolerance'] * 1.01!r}"]),
)
"""Perturbations of the size of floating-point noise: last-bit-like, and a different adaptive step sequence
of the FMU's solver (what another compiler or libm can cause).  A golden comparison must pass them."""

CHANGE_PERTURBATIONS = (
    ("first gain +1 %", lambda plant, gains: [f"controller.gains.{next(iter(gains))}="
                                              f"{gains[next(iter(gains))] * 1.01!r}"]),
    ("env_damping +1 %", lambda plant, gains: [f"env_damping={plant['env_damping'] * 1.01!r}"]),
    ("line_segments + 1", lambda plant, gains: [f"line_segments={plant['line_segments'] + 1}"]),
    ("cutoff_hz 50 -> 45", lambda plant, gains: ["controller.gains.cutoff_hz=45.0"] if "cutoff_hz" in gains else []),
)
"""Small real changes of the plant or the controller; a golden comparison should notice them."""


def sensitivity(names: Sequence[str] | None = None, refs_dir: Path = REFS_DIR, out=sys.stdout) -> list[tuple]:
    """How far each perturbation moves each golden trace, as a multiple of the tolerance band.

    Returns rows (golden, kind, perturbation, worst ratio, worst signal); prints a table.
    """
    rows = []
    print(f"{'golden':<14} {'kind':<7} {'perturbation':<26} {'worst |dev| / band':>19}  signal", file=out)
    for name in names or golden_names(refs_dir):
        base = run_golden(name, refs_dir)
        sc = load_scenario(Path(refs_dir) / f"{name}.toml")
        plant, gains = sc.plant_dict(), base.summary["gains"]
        ref = _round(downsample(base.trace, DECIMATE, golden_signals(base)))
        for kind, table in (("noise", NOISE_PERTURBATIONS), ("change", CHANGE_PERTURBATIONS)):
            for label, make in table:
                ov = make(plant, gains)
                if not ov:
                    continue
                new = run_golden(name, refs_dir, ov)
                if not new.ok:
                    rows.append((name, kind, label, math.inf, "run failed"))
                else:
                    c = compare(downsample(new.trace, DECIMATE, golden_signals(new)), ref)
                    worst = max(c.signals.values(), key=lambda d: d.ratio)
                    rows.append((name, kind, label, worst.ratio, worst.name))
                r = rows[-1]
                print(f"{r[0]:<14} {r[1]:<7} {r[2]:<26} {r[3]:>19.3g}  {r[4]}", file=out)
    return rows


def _show(p: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(REPO))
    except ValueError:
        return str(p)


def main(names: Sequence[str] | None = None, check: bool = False, refs_dir: Path = REFS_DIR,
         study: bool = False) -> int:
    refs_dir = Path(refs_dir)
    all_names = golden_names(refs_dir)
    names = list(names) if names else all_names
    unknown = [n for n in names if n not in all_names]
    if unknown:
        print(f"error: no golden scenario {', '.join(unknown)} in {refs_dir} (have: {', '.join(all_names)})",
              file=sys.stderr)
        return 2
    if study:
        sensitivity(names, refs_dir)
        return 0
    failed = run_failed = 0
    for name in names:
        csv = refs_dir / f"{name}.csv"
        res = run_golden(name, refs_dir)
        if not res.ok:
            print(f"{name}: the run FAILED at t = {res.error_time:.6g} s: {res.error}", file=sys.stderr)
            run_failed += 1
            continue
        new = downsample(res.trace, DECIMATE, golden_signals(res))
        if csv.exists():
            cmp = compare(new, read_golden(csv))
            status = "unchanged (inside the tube)" if cmp.ok else "CHANGED"
            print(f"{name}: {status}, per signal against {_show(csv)} (worst/dy: the largest deviation in "
                  "units of the tube's half-height):")
            print(cmp.report())
            failed += 0 if cmp.ok else 1
        else:
            print(f"{name}: new golden trace ({len(new)} points, {len(new.columns)} signals)")
        if not check:
            write_golden(new, csv)
            print(f"  wrote {_show(csv)} ({csv.stat().st_size / 1e3:.1f} kB)")
    if not check:
        total = sum(p.stat().st_size for p in refs_dir.glob("*.csv"))
        print(f"golden traces: {total / 1e3:.1f} kB in {_show(refs_dir)}")
    return 1 if run_failed or (check and failed) else 0
