"""FMI cross-check of the built FMUs: each one simulated by two importers and compared with its reference result.

Every FMU of ``fmus/build/`` (FMI 2.0) and ``fmus/build/fmi3/`` (FMI 3.0) ships the files of the FMI community's
cross-check (modelica/fmi-cross-check) in its ``documentation/`` folder and beside the ``.fmu``:

* ``<model>_in.csv``: the inputs over time (a "time" column, then one column per input; piecewise linear), from
  ``fmus/<model>/crosscheck_in.csv``;
* ``<model>_ref.opt``: ``StartTime``, ``StopTime``, ``StepSize`` (the communication step) and ``RelTol`` (the
  tolerance an importer passes to the FMU), from ``fmus/<model>/crosscheck_ref.opt``;
* ``<model>_ref.csv``: the reference result, simulated by the build (Makefile, ``crosscheck_files``) with the C host
  ``fmus/build/fmu_host`` at ``REF_TOLERANCE`` = 1e-9, 100 times tighter than the ``RelTol`` of the ``.opt``.

:func:`check_fmu` runs the FMU as an importer following the ``.opt`` would: with fmpy (``simulate_fmu``, the inputs
interpolated linearly at each communication point) and with the C host (``--in``/``--out``, the same), both at
``RelTol``, and compares each result with the reference in the tube of :mod:`cosim.compare` with the cross-check
community's sizes (:data:`TOLERANCE`: 2e-3 of each signal's range and of the time span). The reference is not a
copy of the runs checked: it is the converged solution (the runs at RelTol are within 0.06 of the tube's half-height
of it, the reference within 0.003 of the one at 1e-10, measured on the actuator), so the check fails when the
solver at RelTol misses the converged solution by more than the tube, when an importer feeds the inputs or reads
the outputs differently from the others, when an FMU's documentation files and the ones beside it differ, or when
the FMU and its reference come from different builds.

Command line (``make crosscheck``): ``python -m cosim.crosscheck [--build fmus/build] [--plots DIR]``; exit status
0 when every FMU passed with both importers, 1 otherwise.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .compare import CompareError, Comparison, Tolerance, compare_traces, plot_comparison, read_trace

__all__ = ["TOLERANCE", "NOT_CROSS_CHECKED", "CrossCheckFiles", "find_fmus", "read_opt", "cross_check_files",
           "run_fmpy", "run_host", "check_fmu", "main"]

TOLERANCE = Tolerance(value_rel=2e-3, time_rel=2e-3)
"""Tube half-sizes: 2e-3 of the range and of the span, the CSV compare settings of the FMI cross-check results."""

_RIG = "its outputs are the rig's measurements (hardware/), there is no model to give a reference"
NOT_CROSS_CHECKED = {"rig_adapter": _RIG, "rig_adapter_robot2dof": _RIG}
"""FMUs without cross-check files, and why."""

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class CrossCheckFiles:
    """The three files of one FMU, beside it in the build folder."""

    inputs: Path
    reference: Path
    options: Path


def find_fmus(build: Path) -> list[Path]:
    """Every .fmu of the build folder and of its fmi3/ folder (test-only FMUs of build/tests/ excluded)."""
    build = Path(build)
    return sorted(build.glob("*.fmu")) + sorted((build / "fmi3").glob("*.fmu"))


def read_opt(path: Path) -> dict[str, float]:
    """The ``<model>_ref.opt`` settings; the four keys are required, StartTime < StopTime, 0 < StepSize."""
    opts = {}
    for n, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        key, sep, value = line.partition(",")
        try:
            opts[key.strip()] = float(value)
        except ValueError:
            raise CompareError(f"{path}, line {n}: expected KEY,NUMBER, got {line!r}") from None
    missing = [k for k in ("StartTime", "StopTime", "StepSize", "RelTol") if k not in opts]
    if missing:
        raise CompareError(f"{path}: missing {', '.join(missing)}")
    if not (opts["StartTime"] < opts["StopTime"] and 0 < opts["StepSize"] <= opts["StopTime"] - opts["StartTime"]):
        raise CompareError(f"{path}: expected StartTime < StopTime and 0 < StepSize <= StopTime - StartTime, got "
                           f"{opts}")
    return opts


def cross_check_files(fmu: Path) -> CrossCheckFiles:
    """The cross-check files beside ``fmu``, checked to be those of its ``documentation/`` folder."""
    fmu = Path(fmu)
    model = fmu.stem
    files = CrossCheckFiles(*(fmu.with_name(f"{model}{suffix}") for suffix in ("_in.csv", "_ref.csv", "_ref.opt")))
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        for path in (files.inputs, files.reference, files.options):
            inside = f"documentation/{path.name}"
            if inside not in names:
                raise CompareError(f"{fmu}: no {inside}")
            if not path.is_file():
                raise CompareError(f"{fmu}: no {path.name} beside it")
            if z.read(inside) != path.read_bytes():
                raise CompareError(f"{fmu}: {inside} differs from {path}")
    return files


def _inputs(path: Path) -> np.ndarray:
    """``<model>_in.csv`` as the structured array fmpy takes (time first)."""
    df = read_trace(path)
    arr = np.zeros(len(df), dtype=[("time", float)] + [(c, float) for c in df.columns])
    arr["time"] = df.index.to_numpy(float)
    for c in df.columns:
        arr[c] = df[c].to_numpy(float)
    return arr


def run_fmpy(fmu: Path, files: CrossCheckFiles) -> pd.DataFrame:
    """The FMU simulated by fmpy (Co-Simulation) with the .opt settings and the inputs; every output."""
    from fmpy import read_model_description, simulate_fmu

    opts = read_opt(files.options)
    outputs = [v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "output"]
    res = simulate_fmu(str(fmu), fmi_type="CoSimulation", start_time=opts["StartTime"], stop_time=opts["StopTime"],
                       output_interval=opts["StepSize"], relative_tolerance=opts["RelTol"],
                       input=_inputs(files.inputs), output=outputs)
    return pd.DataFrame({n: res[n] for n in outputs}, index=pd.Index(res["time"], name="time"))


def run_host(fmu: Path, files: CrossCheckFiles, host: Path) -> pd.DataFrame:
    """The FMU simulated by the C host (``fmu_host --in --out``) with the .opt settings; every Real output."""
    opts = read_opt(files.options)
    if opts["StartTime"] != 0:
        raise CompareError(f"{files.options}: the C host starts at 0, StartTime = {opts['StartTime']}")
    with tempfile.TemporaryDirectory(prefix="crosscheck-") as tmp:
        with zipfile.ZipFile(fmu) as z:
            z.extractall(tmp)
        out = Path(tmp) / "out.csv"
        r = subprocess.run([str(host), tmp, "--in", str(files.inputs), "--out", str(out),
                            "--stop", repr(opts["StopTime"]), "--step", repr(opts["StepSize"]),
                            "--tolerance", repr(opts["RelTol"])], capture_output=True, text=True, timeout=600)
        if r.returncode != 0:
            raise CompareError(f"{fmu}: fmu_host failed (exit {r.returncode}): {r.stderr.strip()}")
        return read_trace(out)


def check_fmu(fmu: Path, host: Path) -> dict[str, Comparison]:
    """{importer: comparison with the reference} for fmpy and the C host."""
    files = cross_check_files(fmu)
    reference = read_trace(files.reference)
    return {importer: compare_traces(reference, run(), TOLERANCE)
            for importer, run in (("fmpy", lambda: run_fmpy(fmu, files)),
                                  ("fmu_host", lambda: run_host(fmu, files, host)))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m cosim.crosscheck", description=__doc__.split("\n\n")[0])
    p.add_argument("--build", default=str(REPO / "fmus" / "build"), help="build folder (default fmus/build)")
    p.add_argument("--plots", help="folder for a PNG of each failed comparison")
    args = p.parse_args(argv)
    build = Path(args.build)
    host = build / "fmu_host"
    fmus = find_fmus(build)
    if not fmus or not host.is_file():
        print(f"error: no FMUs or no fmu_host in {build} (run make fmus)", file=sys.stderr)
        return 2
    failed = 0
    for fmu in fmus:
        label = f"{fmu.parent.name}/{fmu.name}" if fmu.parent != build else fmu.name
        if fmu.stem in NOT_CROSS_CHECKED:
            print(f"{label}: not cross-checked: {NOT_CROSS_CHECKED[fmu.stem]}")
            continue
        try:
            results = check_fmu(fmu, host)
        except (CompareError, OSError, zipfile.BadZipFile) as e:
            print(f"{label}: FAIL: {e}")
            failed += 1
            continue
        for importer, c in results.items():
            worst = max(c.signals.values(), key=lambda s: s.ratio)
            print(f"{label} with {importer}: {'ok' if c.ok else 'FAIL'} ({len(c.signals)} outputs, worst "
                  f"{worst.ratio:.3g} x the tube's half-height: {worst.name})")
            if not c.ok:
                failed += 1
                for line in c.problems:
                    print(f"    {line}")
                if args.plots:
                    out = Path(args.plots)
                    out.mkdir(parents=True, exist_ok=True)
                    files = cross_check_files(fmu)
                    png = out / f"{fmu.parent.name}_{fmu.stem}_{importer}.png"
                    run = run_fmpy(fmu, files) if importer == "fmpy" else run_host(fmu, files, host)
                    plot_comparison(c, png, read_trace(files.reference), run)
                    print(f"    wrote {png}")
    print(f"cross-check: {'PASS' if not failed else f'{failed} FAILED'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
