"""Run a scenario and write its result directory.

The loop is built from the plant's contract (:mod:`cosim.loop`), stepped by the master with a recorder
(:mod:`cosim.observers`), evaluated (:mod:`cosim.metrics`) and written (:mod:`cosim.result_dir`)::

    DIR/trace.csv       every (``record.every``-th) communication point, units row (cosim.trace_csv)
    DIR/metrics.json    status, metrics, gains used, error, timing
    DIR/scenario.toml   the resolved scenario (gains included): rerun it with `python -m cosim run`
    DIR/<quantity>.png, DIR/command.png, DIR/pressures.png   (actuator: force.png, ...; cosim.plots)

Guarantees (tested in tests/test_run_files.py):

* ``DIR`` is checked, created and locked before the simulation starts; a second run into the same ``DIR`` is
  refused (:class:`cosim.result_dir.OutputBusy`); leftovers of killed runs are removed;
* everything is written into a fresh staging directory and swapped in with one rename, so ``DIR`` never holds a
  half-written file or a mix of two runs, whenever the process is killed;
* a run whose metrics show saturation, a sustained oscillation or amplification of the reference
  (:func:`cosim.metrics.status_flags`) has status ``"flagged"`` and its ``flags``; it is a completed result;
* a run that fails (an FMU error, a block raising) still writes its partial trace, ``metrics.json`` with
  ``"status": "failed"`` and the error, and the plots of what was simulated -- into ``DIR``, unless ``DIR``
  holds a previous good result (``metrics.json`` with ``"status"`` ``"ok"`` or ``"flagged"``): that one is kept and the failure goes
  to ``DIR.failed`` next to it (:attr:`RunResult.kept_previous`).  A later good run removes a stale
  ``DIR.failed``.
* problems found before the simulation (a scenario error while building, an FMU that cannot be loaded, an
  unusable ``DIR``) write nothing.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.metadata
import json
import math
import os
import shutil
import signal
import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import metrics as _metrics
from .controller_factory import ControllerFactory, make_controller
from .fmu_block import FMUError
from .fmu_description import fmu_guid
from .loop import build_loop
from .master import SimulationError
from .observers import Progress, Recorder, TextProgressBar
from .realtime import RealTimeObserver, StopOnSignal
from .result_dir import ResultDir, check_replaceable, is_result
from .rig import rig_counters, rig_summary
from .scenario import Scenario
from .signals import trace_signals
from .spring_environment import rest_position
from .toml_writer import dumps_toml
from .trace_csv import write_csv

__all__ = ["run_scenario", "RunResult", "FAILED_SUFFIX"]

FAILED_SUFFIX = ".failed"
"""A failed run next to a kept good result goes to ``DIR + FAILED_SUFFIX``."""


@dataclass
class RunResult:
    """Outcome of :func:`run_scenario`."""

    status: str  # "ok" | "flagged" | "failed" | "stopped"
    out_dir: Path | None
    """Where the files went (``DIR``, or ``DIR.failed`` when a previous result was kept); None: nothing written."""
    trace: pd.DataFrame
    metrics: dict[str, Any]
    summary: dict[str, Any]
    error: str | None = None
    error_time: float | None = None
    files: list[str] = field(default_factory=list)
    kept_previous: Path | None = None
    """The directory whose previous good result this failed run did not replace."""
    plant: Any = None
    """The plant block, when the caller keeps it (``keep_plant``) for another run; else None (terminated)."""

    @property
    def ok(self) -> bool:
        """The simulation completed (status ``ok`` or ``flagged``)."""
        return self.status in ("ok", "flagged")


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def _clean_json(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean_json(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean_json(x) for x in v]
    return v


def _holds_good_result(directory: Path) -> bool:
    try:
        return json.loads((directory / "metrics.json").read_text()).get("status") in ("ok", "flagged")
    except (OSError, ValueError, AttributeError):
        return False


@dataclass
class _Outcome:
    trace: pd.DataFrame
    error: str | None = None
    error_time: float | None = None
    error_block: str | None = None
    stopped: str | None = None  # what stopped a real-time run early (SIGINT, SIGTERM)
    realtime: dict[str, Any] | None = None  # the pacer's report
    rig: dict[str, Any] | None = None  # the rig adapter's counters and timing (cosim.rig.rig_summary)


def _simulate(loop, sc: Scenario, progress: bool) -> _Outcome:
    """Step the loop's master to the end, an error, or (real-time runs) SIGINT / SIGTERM between two steps."""
    m = loop.master
    plan = m.setup(sc.step, sc.duration)
    recorder = m.observe(Recorder())
    if progress:
        m.observe(Progress(TextProgressBar(), plan.stop_time))
    pacer = m.observe(RealTimeObserver(sc.realtime)) if sc.realtime else None  # last: after the recording
    out = _Outcome(pd.DataFrame())
    counters = None
    try:
        with StopOnSignal() if pacer else contextlib.nullcontext() as stop:
            m.initialize()
            while not m.done:
                if stop is not None and stop.requested is not None:
                    out.stopped = f"{signal.Signals(stop.requested).name} at t = {m.time or 0.0:.6g} s"
                    break
                m.step()
        if sc.rig is not None:  # end the session at once: its watchdog would take the bookkeeping for a stall
            counters = rig_counters(loop.plant)
            loop.plant.terminate()
        m.finish()
    except SimulationError as e:
        cause = e.__cause__ if isinstance(e.__cause__, FMUError) else e
        out.error, out.error_time, out.error_block = str(cause), cause.time, e.block
    out.trace = recorder.frame()
    out.realtime = pacer.report() if pacer else None
    if sc.rig is not None:
        out.rig = rig_summary(counters if counters is not None else rig_counters(loop.plant), out.trace)
    return out


def _title(sc: Scenario, failed_at: float | None) -> str:
    given = [f"{k} = {v:g}" for k, v in sc.plant_parameters.items() if isinstance(v, (int, float))][:3]
    title = f"{sc.name}: {sc.controller_kind.upper()}" + (f", {', '.join(given)}" if given else "")
    return title + (f" (FAILED at t = {failed_at:.4g} s)" if failed_at is not None else "")


def _write(staging: Path, sc: Scenario, df: pd.DataFrame, summary: dict, gains: dict, signals, *, plots: bool,
           trace: bool) -> list[str]:
    files: list[str] = []
    if trace:
        dec = df.iloc[::sc.record_every] if sc.record_every > 1 else df
        if sc.record_every > 1 and len(df) and dec.index[-1] != df.index[-1]:
            dec = pd.concat([dec, df.iloc[[-1]]])
        dec.attrs["units"] = dict(df.attrs.get("units", {}))
        write_csv(dec, staging / "trace.csv")
        files.append("trace.csv")
    resolved = sc.to_dict()
    if gains:
        resolved["controller"]["gains"] = dict(gains)
    (staging / "scenario.toml").write_text(dumps_toml(resolved))
    files.append("scenario.toml")
    if plots and len(df):
        from . import plots as _plots  # matplotlib is imported only when plots are drawn

        failed_at = summary["error"]["time"] if summary["error"] else None
        files += _plots.plot_run(df, staging, signals, title=_title(sc, failed_at), metrics=summary["metrics"],
                                 window=sc.window)
    with open(staging / "metrics.json", "w") as f:
        json.dump(_clean_json(summary), f, indent=2, default=_json_default)
        f.write("\n")
    files.append("metrics.json")
    return files


@functools.lru_cache(maxsize=1)
def project_version() -> str:
    """The installed pneumatic-lines version ("unknown" when it is not installed)."""
    try:
        return importlib.metadata.version("pneumatic-lines")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _summary(sc: Scenario, status: str, gains: dict, df: pd.DataFrame, met: dict, units: dict, error, err_time,
             err_block, wall: float, plant: dict, flags: list[tuple[str, str]]) -> dict[str, Any]:
    """The contents of metrics.json."""
    simulated = float(df.index[-1]) if len(df) else 0.0
    return {
        "scenario": sc.name,
        "status": status,
        "flags": [f for f, _ in flags],
        "flag_reasons": [r for _, r in flags],
        "plant": sc.plant_name,
        "controller": sc.controller_kind,
        "gains": gains,
        "reference": _clean_json({k: (str(v) if isinstance(v, Path) else v) for k, v in (sc.reference or {}).items()}),
        **({"disturbance": _clean_json(sc.disturbance)} if sc.disturbance is not None else {}),
        **({"task": _clean_json(sc.task)} if sc.task else {}),
        "window": list(sc.window),
        "duration": sc.duration,
        "step": sc.step,
        "simulated_until": simulated,
        "metrics": met,
        "metric_units": units,
        "error": None if error is None else {"message": error, "time": err_time, "block": err_block},
        "warnings": list(sc.warnings),
        "wall_time_s": wall,
        "realtime_factor": (simulated / wall) if wall > 0 and simulated > 0 else None,
        "plant_parameters": plant,
        "fmu_guid": fmu_guid(sc.plant_fmu),
        "project_version": project_version(),
    }


def run_scenario(sc: Scenario, out_dir: str | os.PathLike | None, *,
                 controller_factory: ControllerFactory | None = None, progress: bool | None = None,
                 plots: bool = True, trace: bool = True, log_callback=None, plant=None, keep_plant: bool = False,
                 extra: dict[str, Any] | None = None) -> RunResult:
    """Run ``sc``; write the result directory ``out_dir`` (None: write nothing; see the module docstring).

    Args:
        controller_factory: ``factory(kind, plant, gains, sample_time) -> Block`` (default: the controller
            registered for the scenario's plant, :func:`cosim.controller_factory.make_controller`).
        progress: a progress bar on stderr (None: when stderr is a terminal and the run has > 2000 steps).
        plots, trace: write the PNG plots and trace.csv (metrics.json and scenario.toml always).
        log_callback: receives the plant FMU's log messages (see :class:`cosim.fmu_block.FMUBlock`).
        plant, keep_plant: a plant block to reuse and whether to keep the plant for another run (see
            :func:`cosim.loop.build_loop`); a kept plant is :attr:`RunResult.plant`, the caller terminates it.
        extra: more entries for metrics.json (a sweep's case record).

    Returns a RunResult whose status is "failed" when the simulation stopped on an error (FMU error at
    initialization or during the run, a block raising), and "stopped" when SIGINT / SIGTERM stopped a real-time run
    (``sc.realtime``) between two steps: the partial trace is kept and written.

    Raises:
        OutputError: ``out_dir`` cannot be used (before anything runs); OutputBusy: another run writes there.
        ScenarioError: wiring or controller problems found while building; FMULoadError: the plant FMU cannot be
            loaded.  Nothing is written then.
    """
    rd = ResultDir(out_dir).open() if out_dir is not None else None
    try:
        failed_dir = rd.path.with_name(rd.path.name + FAILED_SUFFIX) if rd is not None else None
        if failed_dir is not None:  # where a failure next to a kept result goes: not over the user's files
            check_replaceable(failed_dir, f"{rd.what}'s {FAILED_SUFFIX} sibling (where a failure next to a kept "
                                          f"result goes)")
        factory = controller_factory or functools.partial(make_controller, sc.plant_name)
        signals = trace_signals(sc.contract)
        wall0 = _time.perf_counter()
        error = err_time = err_block = None
        try:
            loop = build_loop(sc, factory, log_callback=log_callback, plant=plant, keep_plant=keep_plant)
        except FMUError as e:  # the plant rejected its parameters at initialization
            loop, error, err_time, err_block = None, str(e), e.time, "plant"
            df = pd.DataFrame(index=pd.Index([], name="time", dtype=float))
            df.attrs["units"] = {}
            gains = dict(sc.gains or {})
        if loop is not None:
            gains = loop.gains
            show = sys.stderr.isatty() if progress is None else progress
            try:  # terminating the loop ends a rig's session: the rig applies its safe command
                outcome = _simulate(loop, sc, show and round(sc.duration / sc.step) > 2000)
            finally:
                loop.terminate()
            df, error, err_time, err_block = outcome.trace, outcome.error, outcome.error_time, outcome.error_block
        wall = _time.perf_counter() - wall0
        status = "ok" if error is None else "failed"
        if loop is not None and outcome.stopped and error is None:
            status, error = "stopped", f"stopped by {outcome.stopped}"
            err_time = float(df.index[-1]) if len(df) else 0.0
        params = sc.plant_dict()
        met, units = (_metrics.evaluate(df, sc.window, sc.reference, signals, x_rest=rest_position(params),
                                        disturbance=sc.disturbance)
                      if status == "ok" else ({}, {}))
        flags = _metrics.status_flags(met) if status == "ok" else []
        if flags:
            status = "flagged"
        summary = _summary(sc, status, gains, df, met, units, error, err_time, err_block, wall, params, flags)
        if loop is not None:
            summary.update({k: v for k, v in (("realtime", outcome.realtime), ("rig", outcome.rig)) if v})
        summary.update(extra or {})
        kept = loop.plant if loop is not None and not loop.owns_plant else None
        result = RunResult(status, None, df, met, summary, error, err_time, plant=kept)
        if rd is not None:
            result.files = _write(rd.staging, sc, df, summary, gains, signals, plots=plots, trace=trace)
            if status == "failed" and _holds_good_result(rd.path):
                result.kept_previous = rd.path
                result.out_dir = rd.commit(failed_dir)
            else:
                result.out_dir = rd.commit()
                if is_result(failed_dir):  # a stale failure next to a newer result
                    shutil.rmtree(failed_dir, ignore_errors=True)
        return result
    finally:
        if rd is not None:
            rd.close()
