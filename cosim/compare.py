"""Tube comparison of time series: does a run stay inside a tolerance tube around a reference trace?

The tube follows the idea of the Modelica community's CSV compare (modelica-tools/csv-compare): a run may deviate
from the reference by a little in value *and* a little in time, so that a steep edge arriving a hair later does
not fail while a real change does. Around every point of the reference curve (piecewise linear between its
samples, vertical at repeated time points) put a rectangle of half-width ``dt`` and half-height ``dy``; the tube is
the union of all of them. Because the reference curve is connected, the tube's bounds at time t are simply

    upper(t) = max { y_ref(s) : |s - t| <= dt } + dy,      lower(t) = min { ... } - dy

(the window's maximum of a piecewise-linear curve is at a sample inside it or at one of its two ends; within dt of
the record's ends the first and last segments are continued). A run
passes when, at each of its own samples and at each reference sample (run interpolated there), its value lies
in [lower, upper], over the reference's whole time range.

Half-sizes, per signal (:class:`Tolerance`): ``dy = max(value_rel * range(y_ref), value_abs)`` and
``dt = max(time_rel * (t_end - t_start), time_abs)``. Defaults 2e-3 of range and of span, the values the FMI
cross-check results are usually compared with.

A comparison fails, naming the signal, the time and the size of the violation, when a signal of the reference is
missing from the run, the run ends (or starts) more than ``dt`` away from the reference's ends, a run value is NaN
or infinite, or a value leaves the tube (a time shift larger than ``dt`` shows as values outside the tube at the
signal's edges). A reference with NaN values is refused (:class:`CompareError`).

Command line (exit status 0 pass, 1 fail, 2 bad input)::

    python -m cosim compare REF.csv RUN.csv [--signals a,b] [--value-rel 2e-3] [--value-abs [SIGNAL=]VALUE ...]
                            [--time-tol SECONDS] [--tolerances tol.toml] [--plot where.png]
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from .result_dir import OutputError, check_file_path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = ["Tolerance", "CompareError", "SignalResult", "Comparison", "tube_bounds", "compare_signal",
           "compare_traces", "read_trace", "load_tolerances", "plot_comparison", "main"]


def _shown(value) -> str:
    """A value for a message: numbers (numpy's too) as plain Python floats, ``0.008`` not ``np.float64(0.008)``."""
    if isinstance(value, (bool, np.bool_)):
        return repr(bool(value))
    if isinstance(value, (int, np.integer)):
        return repr(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return repr(value)


@dataclass(frozen=True)
class Tolerance:
    """Tube half-sizes of one signal: value as a fraction of the reference's range or an absolute floor (the
    signal's unit), time as a fraction of the reference's time span or an absolute floor (s)."""

    value_rel: float = 2e-3
    value_abs: float = 0.0
    time_rel: float = 2e-3
    time_abs: float = 0.0

    def __post_init__(self):
        for name in ("value_rel", "value_abs", "time_rel", "time_abs"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise CompareError(f"tolerance {name} = {_shown(v)} must be a finite number >= 0")

    def sizes(self, t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
        """(dt, dy) for the reference samples t (s), y; never zero (1e-15 of the scale at least)."""
        span = float(t[-1] - t[0]) if t.size else 0.0
        rng = float(np.max(y) - np.min(y)) if y.size else 0.0
        dt = max(self.time_rel * span, self.time_abs)
        dy = max(self.value_rel * rng, self.value_abs)
        if dy == 0.0:  # a constant reference with no absolute floor: relative to its magnitude
            dy = self.value_rel * float(np.max(np.abs(y))) if y.size else 0.0
        return max(dt, 1e-15 * max(1.0, abs(float(t[-1])) if t.size else 1.0)), max(dy, 1e-15)


class CompareError(ValueError):
    """The inputs cannot be compared (unreadable file, NaN in the reference, bad tolerance)."""


def _interp(t: np.ndarray, y: np.ndarray, s: np.ndarray, extrapolate: bool = False) -> np.ndarray:
    """Piecewise-linear y(s) of samples (t, y) with t non-decreasing; at a repeated time the last sample's value
    (the right limit). Outside [t[0], t[-1]]: the end value, or with ``extrapolate`` the end segment continued."""
    s = np.asarray(s, float)
    if t.size == 1:
        return np.full(s.shape, float(y[0]))
    j = np.clip(np.searchsorted(t, s, side="right"), 1, t.size - 1)  # first sample after s
    i = j - 1
    ti, tj = t[i], t[j]
    w = np.where(tj > ti, (s - ti) / np.where(tj > ti, tj - ti, 1.0), 1.0)
    if not extrapolate:
        w = np.clip(w, 0.0, 1.0)
    out = y[i] + w * (y[j] - y[i])
    if not extrapolate:
        out = np.where(s >= t[-1], y[-1], out)
    return out


class _RangeExtremes:
    """Maximum and minimum of y over index ranges [a, b), O(1) per query after an O(n log n) sparse table."""

    def __init__(self, y: np.ndarray):
        self.max_levels, self.min_levels = [y], [y]
        k = 1
        while 2 * k <= y.size:
            mx, mn = self.max_levels[-1], self.min_levels[-1]
            self.max_levels.append(np.maximum(mx[:-k], mx[k:]))
            self.min_levels.append(np.minimum(mn[:-k], mn[k:]))
            k *= 2

    def query(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(max, min) of y[a:b] per pair; -inf/+inf where the range is empty."""
        n = b - a
        empty = n <= 0
        level = np.floor(np.log2(np.maximum(n, 1))).astype(int)
        hi = np.full(a.shape, -np.inf)
        lo = np.full(a.shape, np.inf)
        for lev in np.unique(level[~empty]):
            sel = (~empty) & (level == lev)
            w = 1 << int(lev)
            mx, mn = self.max_levels[lev], self.min_levels[lev]
            hi[sel] = np.maximum(mx[a[sel]], mx[b[sel] - w])
            lo[sel] = np.minimum(mn[a[sel]], mn[b[sel] - w])
        return hi, lo


def tube_bounds(t_ref: np.ndarray, y_ref: np.ndarray, t: np.ndarray, dt: float, dy: float) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the tube of half-width dt (s) and half-height dy around the reference at times t."""
    t_ref, y_ref, t = (np.asarray(a, float) for a in (t_ref, y_ref, t))
    # the window's ends; beyond the reference's first or last sample its end segment is continued, so that a run
    # shifted by less than dt in time also passes at the ends of the record
    ends = np.concatenate([_interp(t_ref, y_ref, t - dt, extrapolate=True)[None],
                           _interp(t_ref, y_ref, t + dt, extrapolate=True)[None]])
    a = np.searchsorted(t_ref, t - dt, side="left")
    b = np.searchsorted(t_ref, t + dt, side="right")
    inner_max, inner_min = _RangeExtremes(y_ref).query(a, b)
    upper = np.maximum(ends.max(axis=0), inner_max) + dy
    lower = np.minimum(ends.min(axis=0), inner_min) - dy
    return lower, upper


@dataclass
class SignalResult:
    """The verdict on one signal.

    ``ratio``: the largest distance of the run from the reference's window envelope (the tube without its value
    band) in units of dy, so the run passes in value when ``ratio <= 1``; ``excess = max(ratio - 1, 0)``.
    ``worst_time`` (s) and ``worst_beyond`` (signal unit) say where the run is farthest outside and by how much.
    """

    name: str
    ok: bool
    problem: str = ""
    dt: float = math.nan
    dy: float = math.nan
    ratio: float = 0.0
    excess: float = 0.0
    first_outside: float | None = None
    worst_time: float | None = None
    worst_beyond: float = 0.0
    points_outside: int = 0
    points_checked: int = 0
    unit: str = ""
    times: np.ndarray | None = field(default=None, repr=False)      # where checked (s)
    values: np.ndarray | None = field(default=None, repr=False)     # run there
    lower: np.ndarray | None = field(default=None, repr=False)
    upper: np.ndarray | None = field(default=None, repr=False)

    def message(self) -> str:
        """One line naming the signal, the time and the size of the violation ("" when it passed)."""
        if self.ok:
            return ""
        if self.problem:
            return f"{self.name}: {self.problem}"
        u = f" {self.unit}" if self.unit else ""
        return (f"{self.name}: outside its tube by {self.worst_beyond:.4g}{u} at t = {self.worst_time:.6g} s "
                f"({self.ratio:.3g} x dy = {self.dy:.4g}{u}, dt = {self.dt:.3g} s); {self.points_outside} of "
                f"{self.points_checked} points outside, the first at t = {self.first_outside:.6g} s")


@dataclass
class Comparison:
    """Result of :func:`compare_traces`: ``ok`` when every signal passed."""

    signals: dict[str, SignalResult]

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.signals.values())

    @property
    def failed(self) -> list[SignalResult]:
        return [s for s in self.signals.values() if not s.ok]

    @property
    def problems(self) -> list[str]:
        """One message per failed signal (:meth:`SignalResult.message`)."""
        return [s.message() for s in self.failed]

    def report(self) -> str:
        """A table (signal, verdict, tube sizes, points outside, worst distance in dy), then one line per failure."""
        lines = [f"{'signal':<24} {'verdict':<7} {'dy':>11} {'dt (s)':>10} {'outside':>11} {'worst/dy':>9}"]
        for s in self.signals.values():
            verdict = "ok" if s.ok else "FAIL"
            if s.points_checked == 0:
                lines.append(f"{s.name:<24} {verdict:<7} {'':>11} {'':>10} {'':>11} {'':>9}")
                continue
            lines.append(f"{s.name:<24} {verdict:<7} {s.dy:>11.4g} {s.dt:>10.3g} "
                         f"{f'{s.points_outside}/{s.points_checked}':>11} {s.ratio:>9.3g}")
        lines += [f"FAIL {s.message()}" for s in self.failed]
        return "\n".join(lines)


def compare_signal(name: str, t_ref, y_ref, t_run, y_run, tolerance: Tolerance = Tolerance()) -> SignalResult:
    """Compare one run signal (t_run, y_run) with its reference (t_ref, y_ref); see the module docstring."""
    t_ref, y_ref, t_run, y_run = (np.asarray(a, float) for a in (t_ref, y_ref, t_run, y_run))
    if t_ref.size == 0:
        raise CompareError(f"{name}: the reference has no samples")
    bad = ~np.isfinite(y_ref) | ~np.isfinite(t_ref)
    if bad.any():
        k = int(np.argmax(bad))
        raise CompareError(f"{name}: the reference is not finite at sample {k + 1} (t = {_shown(t_ref[k])} s)")
    if np.any(np.diff(t_ref) < 0):
        raise CompareError(f"{name}: the reference's time is not non-decreasing")
    dt, dy = tolerance.sizes(t_ref, y_ref)
    res = SignalResult(name, True, dt=dt, dy=dy)
    if t_run.size == 0:
        return replace(res, ok=False, problem="the run has no samples")
    if not np.all(np.isfinite(t_run)) or np.any(np.diff(t_run) < 0):
        return replace(res, ok=False, problem="the run's time is not finite and non-decreasing")
    if t_run[0] > t_ref[0] + dt:
        return replace(res, ok=False, problem=f"the run starts at t = {t_run[0]:.6g} s, the reference at "
                                              f"{t_ref[0]:.6g} s (more than dt = {dt:.3g} s later)")
    if t_run[0] < t_ref[0] - dt:
        return replace(res, ok=False, problem=f"the run starts at t = {t_run[0]:.6g} s, the reference at "
                                              f"{t_ref[0]:.6g} s (more than dt = {dt:.3g} s earlier)")
    if abs(t_run[-1] - t_ref[-1]) > dt:
        return replace(res, ok=False, problem=f"the run ends at t = {t_run[-1]:.6g} s, the reference at "
                                              f"{t_ref[-1]:.6g} s (different length: more than dt = {dt:.3g} s "
                                              f"{'shorter' if t_run[-1] < t_ref[-1] else 'longer'})")
    nonfinite = ~np.isfinite(y_run)
    inside_range = (t_run >= t_ref[0]) & (t_run <= t_ref[-1])
    if (nonfinite & inside_range).any():
        k = int(np.argmax(nonfinite & inside_range))
        return replace(res, ok=False, points_checked=int(inside_range.sum()), points_outside=int(nonfinite.sum()),
                       first_outside=float(t_run[k]), worst_time=float(t_run[k]), excess=math.inf,
                       ratio=math.inf, worst_beyond=math.inf,
                       problem=f"the run is {_shown(y_run[k])} at t = {t_run[k]:.6g} s "
                               f"({int((nonfinite & inside_range).sum())} non-finite samples)")
    # check at the run's samples in the reference's range and at the reference's samples (run interpolated)
    times = np.union1d(t_run[inside_range], t_ref)
    values = _interp(t_run, y_run, times)
    lower, upper = tube_bounds(t_ref, y_ref, times, dt, dy)
    # distance from the window envelope (the tube without its value band): <= dy inside the tube
    dev = np.maximum(np.maximum(lower + dy - values, values - upper + dy), 0.0)
    out = dev > dy
    res.times, res.values, res.lower, res.upper = times, values, lower, upper
    res.points_checked = int(times.size)
    k = int(np.argmax(dev))
    res.ratio = float(dev[k] / dy)
    if out.any():
        res.ok = False
        res.points_outside = int(out.sum())
        res.first_outside = float(times[np.argmax(out)])
        res.worst_time, res.worst_beyond = float(times[k]), float(dev[k] - dy)
        res.excess = res.ratio - 1.0
    return res


def compare_traces(reference: pd.DataFrame, run: pd.DataFrame,
                   tolerance: Tolerance | Mapping[str, Tolerance] = Tolerance(),
                   signals: Sequence[str] | None = None) -> Comparison:
    """Compare every signal of ``reference`` (or ``signals``) in ``run``; both indexed by time (s).

    ``tolerance``: one for all signals, or {signal: Tolerance} with key "*" for the others.
    """
    names = list(signals) if signals is not None else [str(c) for c in reference.columns]
    units = reference.attrs.get("units", {})
    results: dict[str, SignalResult] = {}
    for name in names:
        if name not in reference.columns:
            raise CompareError(f"signal {name!r} is not in the reference (it has: {', '.join(map(str, reference.columns))})")
        tol = tolerance if isinstance(tolerance, Tolerance) else tolerance.get(name, tolerance.get("*", Tolerance()))
        if name not in run.columns:
            results[name] = SignalResult(name, False, problem="missing from the run (it has: "
                                                              f"{', '.join(map(str, run.columns))})")
            continue
        results[name] = compare_signal(name, reference.index.to_numpy(float), reference[name].to_numpy(float),
                                       run.index.to_numpy(float), run[name].to_numpy(float), tol)
        results[name].unit = units.get(name, "")
    return Comparison(results)


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def read_trace(path: str | os.PathLike) -> pd.DataFrame:
    """A CSV trace indexed by its first column (time, s): this project's trace.csv (header + units row) or a plain
    CSV such as the FMI cross-check's ``*_ref.csv``. Units, when given, go to ``df.attrs["units"]``."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = csv.reader(f)
            header = next(rows, None)
            second = next(rows, None)
    except (OSError, UnicodeDecodeError) as e:
        raise CompareError(f"{path}: cannot read ({e})") from None
    if not header or second is None:
        raise CompareError(f"{path}: no header and data rows")
    units_row = bool(second) and not _is_number(second[0])
    try:
        df = pd.read_csv(path, skiprows=[1] if units_row else None, index_col=0)
    except (ValueError, pd.errors.ParserError) as e:
        raise CompareError(f"{path}: not a CSV trace ({e})") from None
    df.columns = [str(c).strip().strip('"') for c in df.columns]
    try:
        df.index = df.index.astype(float)
        df = df.astype(float)
    except (TypeError, ValueError) as e:
        raise CompareError(f"{path}: non-numeric value ({e})") from None
    df.index.name = header[0].strip().strip('"') or "time"
    df.attrs["units"] = dict(zip(df.columns, second[1:])) if units_row else {}
    return df


def load_tolerances(path: str | os.PathLike) -> dict[str, Tolerance]:
    """Tolerances from a TOML file: ``[default]`` and ``[signals.NAME]`` tables with keys value_rel, value_abs,
    time_rel, time_abs (a signal's table overrides the default's keys)."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise CompareError(f"{path}: {e}") from None
    unknown = set(data) - {"default", "signals"}
    if unknown:
        raise CompareError(f"{path}: unknown table(s) {', '.join(sorted(unknown))} (allowed: default, signals)")

    def make(table: Mapping, where: str, base: Tolerance) -> Tolerance:
        bad = set(table) - {"value_rel", "value_abs", "time_rel", "time_abs"}
        if bad:
            raise CompareError(f"{path}: {where}: unknown key(s) {', '.join(sorted(bad))} "
                               "(allowed: value_rel, value_abs, time_rel, time_abs)")
        try:
            return replace(base, **table)
        except CompareError as e:
            raise CompareError(f"{path}: {where}: {e}") from None

    default = make(data.get("default", {}), "[default]", Tolerance())
    out = {"*": default}
    for name, table in data.get("signals", {}).items():
        out[name] = make(table, f"[signals.{name}]", default)
    return out


def plot_comparison(result: Comparison, path: str | os.PathLike, reference: pd.DataFrame, run: pd.DataFrame,
                    signals: Sequence[str] | None = None) -> Path:
    """A PNG with one panel per signal (default: the failed ones, else all): the tube, the reference, the run, and
    red marks where the run leaves the tube. Written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(signals) if signals is not None else ([s.name for s in result.failed] or list(result.signals))
    units = reference.attrs.get("units", {})
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.4 * len(names) + 0.6), squeeze=False, sharex=True)
    for ax, name in zip(axes[:, 0], names):
        s = result.signals[name]
        if s.times is not None:
            ax.fill_between(s.times, s.lower, s.upper, color="0.85", label="tube", step=None)
            out = (s.values < s.lower) | (s.values > s.upper)
            if out.any():
                ax.plot(s.times[out], s.values[out], "r.", ms=4, label="outside")
        if name in reference.columns:
            ax.plot(reference.index, reference[name], "k-", lw=0.8, label="reference")
        if name in run.columns:
            ax.plot(run.index, run[name], "C0-", lw=0.8, label="run")
        verdict = "ok" if s.ok else "FAIL " + s.message()
        unit = units.get(name, "")
        ax.set_ylabel(f"{name}" + (f" ({unit})" if unit else ""))
        ax.set_title(verdict, fontsize=9, loc="left", color="k" if s.ok else "r")
        ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    path = Path(path)
    tmp = path.with_name(f".{path.name}.part")
    try:
        fig.savefig(tmp, dpi=110, format="png")
        os.replace(tmp, path)
    finally:  # a failed write (a directory at path, a full disk) leaves no temporary behind
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return path


def _value_abs(text: str) -> tuple[str, float]:
    """``VALUE`` (every signal, name "*") or ``SIGNAL=VALUE``; VALUE >= 0 in the signal's unit."""
    name, sep, value = text.rpartition("=")
    try:
        v = float(value)
    except ValueError:
        v = math.nan
    if (sep and not name) or not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"expected VALUE or SIGNAL=VALUE with VALUE >= 0, got {text!r}")
    return (name if sep else "*"), v


def _non_negative(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cosim compare``: exit 0 when RUN stays in the tube of REF, 1 when it does not, 2 on bad input."""
    p = argparse.ArgumentParser(
        prog="python -m cosim compare", description=__doc__.split("\n\n")[0],
        epilog="Tube half-height per signal: max(value_rel * range of the reference, value_abs); half-width: "
               "--time-tol seconds (default 2e-3 of the reference's time span). Exit status: 0 every signal inside "
               "its tube, 1 a signal failed (each failure is printed with the signal, the time and the size of the "
               "violation), 2 bad input.")
    p.add_argument("reference", help="reference CSV (time in s in the first column; an optional units row)")
    p.add_argument("run", help="CSV to check against it")
    p.add_argument("--signals", help="comma-separated signals to compare (default: every signal of the reference)")
    p.add_argument("--value-rel", type=_non_negative, default=None,
                   help="tube half-height as a fraction of each signal's range in the reference (default 2e-3)")
    p.add_argument("--value-abs", action="append", type=_value_abs, default=[], metavar="[SIGNAL=]VALUE",
                   help="absolute floor of the half-height, in the signal's unit: VALUE for every signal, "
                        "SIGNAL=VALUE for one; repeatable")
    p.add_argument("--time-tol", type=_non_negative, default=None, metavar="SECONDS",
                   help="tube half-width in s (default 2e-3 of the reference's time span)")
    p.add_argument("--tolerances", help="TOML file with [default] and [signals.NAME] tables (keys value_rel, "
                   "value_abs, time_rel, time_abs); the options above override it")
    p.add_argument("--plot", metavar="OUT.png", help="write a PNG of where signals leave their tube (the failed "
                   "signals; every signal when none failed)")
    args = p.parse_args(argv)
    try:
        if args.plot is not None:
            try:
                check_file_path(args.plot, "--plot")
            except OutputError as e:
                raise CompareError(str(e)) from None
        tol = load_tolerances(args.tolerances) if args.tolerances else {"*": Tolerance()}
        if args.value_rel is not None:
            tol = {k: replace(v, value_rel=args.value_rel) for k, v in tol.items()}
        if args.time_tol is not None:
            tol = {k: replace(v, time_rel=0.0, time_abs=args.time_tol) for k, v in tol.items()}
        for name, value in args.value_abs:
            if name == "*":
                tol = {k: replace(v, value_abs=value) for k, v in tol.items()}
        for name, value in args.value_abs:
            if name != "*":
                tol[name] = replace(tol.get(name, tol["*"]), value_abs=value)
        ref, run = read_trace(args.reference), read_trace(args.run)
        signals = [s.strip() for s in args.signals.split(",") if s.strip()] if args.signals else None
        result = compare_traces(ref, run, tol, signals)
    except CompareError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(result.report())
    if args.plot is not None:
        try:
            plot_comparison(result, args.plot, ref, run)
        except OSError as e:
            print(f"error: --plot {args.plot}: cannot write: {e.strerror or e}", file=sys.stderr)
            return 2
        print(f"wrote {args.plot}", file=sys.stderr)
    n_bad = len(result.failed)
    print(f"{'PASS' if result.ok else 'FAIL'}: {len(result.signals) - n_bad} of {len(result.signals)} signals "
          f"inside their tube", file=sys.stderr)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
