"""Batch sweeps: ``python -m cosim sweep SWEEP.toml --out DIR`` and :func:`run_sweep` (a pandas DataFrame).

A sweep file (:mod:`cosim.sweep_file`) gives a base scenario and its cases; every case is validated before any
runs, keyed (:func:`cosim.sweep_results.case_key`), run in parallel (:mod:`cosim.sweep_pool`: local worker
processes, or a Dask cluster with ``scheduler``) into its own result directory ``DIR/<case>/``
(:mod:`cosim.run`), and the table ``DIR/results.csv`` / ``results.parquet`` is rebuilt from those
(:mod:`cosim.sweep_results`).

* **Resumable.** A case whose key has a result in ``DIR`` is not run again; a failed case neither, unless
  ``retry_failed`` (then only the failures, and the cases that never ran, run).  A case asked to write traces or
  plots that its earlier result lacks is rerun.  Interrupted (SIGINT) the sweep stops its workers and writes the
  table of what finished; killed (SIGKILL), every finished case is in ``DIR`` and the next run rebuilds the table.
* **Failures never stop the rest.** A case that raises, kills its worker or outlives its timeout (default
  :func:`default_timeout`) is recorded as failed in its own directory, with the error and the wall time.
* **Case directories** are named ``case-<first 16 hex digits of the key>``, or by the cases' scenario names when
  the sweep sets ``name`` for every case (distinct names).
* **Progress** on stderr: cases done / failed / skipped, elapsed time and an ETA.

Exit status of the command: 0 every case ran (``ok`` or ``flagged``), 1 some case failed, 2 refused before
anything ran (a bad sweep file, an unusable ``--out``, another sweep writing there).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence, TextIO

from .fmu_description import fmu_guid
from .result_dir import ResultDir
from .sweep_file import Sweep, SweepError, cases_table, check_distinct, load_sweep
from .sweep_pool import DaskPool, LocalPool, Outcome, Task
from .sweep_results import (RECORD, SWEEP_FILE, SweepDir, case_key, check_case_name, failure_summary, read_records,
                            results_frame, write_table)

__all__ = ["run_sweep", "default_timeout", "SweepProgress", "main"]


def default_timeout(sc) -> float:
    """The per-case timeout (s) unless one is given: 60 s plus 10 s per simulated second (the closed loops run at
    several times real time; a case 10x slower than real time is hanging)."""
    return 60.0 + 10.0 * sc.duration


class SweepProgress:
    """``[#####.....] 12/32 cases, 1 failed, 3 skipped, 5.2 s, ETA 8 s`` on a stream (redrawn in place on a
    terminal; elsewhere one line per finished case)."""

    def __init__(self, total: int, skipped: int, stream: TextIO | None = None, width: int = 30):
        self.total, self.skipped, self.width = total, skipped, width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.monotonic()
        self.done = self.failed = 0

    def update(self, outcome: Outcome | None = None) -> None:
        if outcome is not None:
            self.done += 1
            self.failed += outcome.status == "failed"
        finished = self.done + self.skipped
        frac = finished / self.total if self.total else 1.0
        n = int(round(frac * self.width))
        elapsed = time.monotonic() - self.start
        left = self.total - finished
        eta = f", ETA {elapsed / self.done * left:.0f} s" if self.done and left else ""
        text = (f"[{'#' * n}{'.' * (self.width - n)}] {finished}/{self.total} cases, {self.failed} failed"
                f"{f', {self.skipped} skipped (done before)' if self.skipped else ''}, {elapsed:.1f} s{eta}")
        if self.tty:
            self.stream.write("\r" + text + ("\n" if not left else ""))
        elif outcome is not None or not left:
            self.stream.write(text + "\n")
        self.stream.flush()


def _case_dirs(sweep: Sweep, scenarios, keys: Sequence[str]) -> list[str]:
    names = [sc.name for sc in scenarios]
    named = "name" in sweep.swept_keys and len(set(names)) == len(names)
    if named:
        for case, name in zip(sweep.cases, names):
            problem = check_case_name(name)
            if problem:
                raise SweepError(f"{sweep.source}: case {case.values}: name = {name!r}: {problem}")
        return names
    return [f"case-{k[:16]}" for k in keys]


def _needs_run(record: tuple[str, dict] | None, retry_failed: bool, traces: bool, plots: bool, out: Path) -> bool:
    if record is None:
        return True
    name, summary = record
    if summary.get("status") == "failed":
        return retry_failed
    files = set(os.listdir(out / name)) if (out / name).is_dir() else set()
    return (traces and "trace.csv" not in files) or (plots and not any(f.endswith(".png") for f in files))


def _record_failure(out: Path, task: Task, outcome: Outcome) -> None:
    """The case's directory for a failure that wrote none (a good earlier result is kept: the failure goes beside
    it, as for a run)."""
    from .run import FAILED_SUFFIX, _holds_good_result, project_version
    from .toml_writer import dumps_toml

    sc = task.scenario
    summary = failure_summary(sc, outcome.error or "failed", outcome.wall_time_s, task.extra, fmu_guid(sc.plant_fmu),
                              project_version())
    target = Path(task.case_dir)
    with ResultDir(target) as rd:
        (rd.staging / "scenario.toml").write_text(dumps_toml(sc.to_dict()))
        (rd.staging / "metrics.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
        rd.commit(target.with_name(target.name + FAILED_SUFFIX) if _holds_good_result(target) else None)


def run_sweep(sweep: Sweep | str | os.PathLike, out: str | os.PathLike, *, workers: int | None = None,
              scheduler: Any = None, retry_failed: bool = False, traces: bool = False, plots: bool = False,
              timeout_s: float | None = None, progress: bool | None = None, rerun: bool = False,
              controller_factory: Callable | None = None, stream: TextIO | None = None):
    """Run a sweep into ``out``; returns the results table (a pandas DataFrame, as ``out/results.csv``).

    Args:
        sweep: a sweep file or a :class:`cosim.sweep_file.Sweep`.
        workers: local worker processes (default: the CPUs); ignored with ``scheduler``.
        scheduler: a Dask scheduler address (``tcp://host:8786``) or a ``distributed.Client``.
        retry_failed: run the failed cases again (the finished ones are still skipped).
        traces, plots: write each case's trace.csv and PNG plots (default: metrics.json and scenario.toml only).
        timeout_s: per-case wall-time limit (default :func:`default_timeout`).
        progress: the progress bar on ``stream`` (default stderr; None: when it is a terminal).
        rerun: run every case again, finished or not (the demo).
        controller_factory: as for :func:`cosim.run.run_scenario` (must be picklable for Dask).

    Raises:
        SweepError: a bad sweep file or case (before anything runs).
        OutputError / OutputBusy: ``out`` cannot be used, another sweep writes there.
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep)
    scenarios = sweep.scenarios()
    guids = [fmu_guid(sc.plant_fmu) for sc in scenarios]
    keys = [case_key(sc, g) for sc, g in zip(scenarios, guids)]
    check_distinct(sweep, keys)
    names = _case_dirs(sweep, scenarios, keys)
    rows = cases_table(sweep)
    stream = stream if stream is not None else sys.stderr
    with SweepDir(out) as sd:
        out = sd.path.absolute()
        if sweep.text:
            sd.write_text(SWEEP_FILE, sweep.text)
        records = read_records(out)
        tasks = []
        for i, (sc, key, name) in enumerate(zip(scenarios, keys, names)):
            record = records.get(key)
            if rerun or _needs_run(record, retry_failed, traces, plots, out):
                case_dir = out / (record[0] if record and not record[0].endswith(".failed") else name)
                extra = {RECORD: {"key": key, "index": i, "values": rows[i]}}
                tasks.append(Task(i, sc, str(case_dir), extra, traces, plots,
                                  timeout_s if timeout_s is not None else default_timeout(sc)))
        bar = SweepProgress(len(scenarios), len(scenarios) - len(tasks), stream)
        show = stream.isatty() if progress is None else progress
        if show:
            bar.update()
        pool = (DaskPool(scheduler, controller_factory) if scheduler is not None
                else LocalPool(min(workers or os.cpu_count() or 1, max(1, len(tasks))), controller_factory))
        try:
            for task, outcome in pool.run(tasks):
                if not outcome.written:
                    _record_failure(out, task, outcome)
                if show:
                    bar.update(outcome)
                elif outcome.status == "failed":
                    print(f"case {task.index} ({Path(task.case_dir).name}) failed: {outcome.error}", file=stream)
        finally:
            pool.close()
            records = read_records(out)
            df = results_frame(rows, [records.get(k) for k in keys], keys, sweep.swept_keys)
            write_table(df, sd)
    return df


def main(args) -> int:
    """``python -m cosim sweep`` (argparse namespace: sweep, out, workers, scheduler, retry_failed, traces, plots,
    timeout, progress)."""
    from .result_dir import OutputError

    try:
        df = run_sweep(args.sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                       retry_failed=args.retry_failed, traces=args.traces, plots=args.plots, timeout_s=args.timeout,
                       progress=args.progress)
    except (SweepError, OutputError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted: the finished cases are in {args.out}/ (rerun the same command to go on)",
              file=sys.stderr)
        return 130
    counts = df["status"].value_counts().to_dict()
    print(f"{len(df)} cases: " + ", ".join(f"{n} {s}" for s, n in counts.items()) +
          f"; wrote {args.out}/results.csv, results.parquet and one directory per case", file=sys.stderr)
    flagged = df[df["status"] == "flagged"]
    for _, row in flagged.iterrows():
        print(f"  flagged: {row['case']}: {row['flags']}", file=sys.stderr)
    return 1 if (df["status"] == "failed").any() else 0
