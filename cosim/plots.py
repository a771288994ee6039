"""PNG plots of run traces (matplotlib, Agg; no pyplot state, safe to call from worker processes).

Which column is what comes from the plant's contract (:class:`cosim.signals.TraceSignals`): the reference and the
tracked output (with a cascaded controller's inner input), the commands and the measured position, the pressures
with the controller's estimates of them.  Missing columns are skipped.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .signals import TraceSignals  # noqa: E402

__all__ = ["plot_run", "plot_tracking", "plot_command", "plot_pressures", "plot_comparison"]


def _fig(nrows=1, ncols=1, size=(9, 4.5), **kw):
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _save(fig, path: Path) -> None:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.part.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)


def _shade(ax, window):
    if window is not None:
        ax.axvspan(window[0], window[1], color="0.93", zorder=0, lw=0)


def _has(df, *cols):
    return all(c in df.columns for c in cols)


def _fmt(v, unit=""):
    return "n/a" if v is None else f"{v:.3g}{unit}"


def _short(col: str) -> str:
    return col.split(".", 1)[-1]


def _unit(df, col: str) -> str:
    return df.attrs.get("units", {}).get(col, "")


def _tracking_axes(ax, df, signals: TraceSignals, window=None, title=None, virtual=True):
    t = df.index.to_numpy(float)
    _shade(ax, window)
    ref, y = signals.reference, signals.tracked
    if _has(df, ref):
        ax.plot(t, df[ref], "k--", lw=1.2, label=_short(ref))
    if _has(df, y):
        ax.plot(t, df[y], color="C0", lw=1.2, label=f"{_short(y)} (plant)")
    pair = signals.virtual(df.columns) if virtual else None
    if pair:
        ax.plot(t, df[pair[0]], color="C3", lw=0.9, alpha=0.8, label=f"{_short(pair[0])} (desired inner input)")
        ax.plot(t, df[pair[1]], color="C1", lw=0.8, alpha=0.8, label=f"{_short(pair[1])} (inner input)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{signals.tracked_quantity} ({signals.tracked_unit})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)


def plot_tracking(df, path, signals: TraceSignals, title: str = "", metrics: Mapping[str, Any] | None = None,
                  window=None) -> None:
    """The reference vs the plant's tracked output (and a cascaded controller's inner input), error below."""
    fig, axes = _fig(2, 1, size=(9, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    q, u = signals.tracked_quantity, signals.tracked_unit
    sub = title
    if metrics:
        sub += (f"\nMSE = {_fmt(metrics.get(f'mse_{q}'), f' {u}²')}, "
                f"MSE_V = {_fmt(metrics.get('mse_virtual'), f' {u}²')}")
        if metrics.get("overshoot_percent") is not None or metrics.get("settling_time") is not None:
            sub += (f", settling {_fmt(metrics.get('settling_time'), ' s')}, "
                    f"overshoot {_fmt(metrics.get('overshoot_percent'), ' %')}, "
                    f"undershoot {_fmt(metrics.get('undershoot_percent'), ' %')}")
    _tracking_axes(axes[0, 0], df, signals, window, sub)
    axes[0, 0].set_xlabel("")
    ax = axes[1, 0]
    _shade(ax, window)
    if _has(df, signals.reference, signals.tracked):
        ax.plot(df.index, df[signals.reference] - df[signals.tracked], color="C2", lw=1)
    ax.set_ylabel(f"{_short(signals.reference)} - {_short(signals.tracked)} ({u})")
    ax.set_xlabel("t (s)")
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def plot_command(df, path, signals: TraceSignals, title: str = "", window=None) -> None:
    """The controller's commands, and the measured position (cm) when the plant has one."""
    fig, axes = _fig(2, 1, size=(9, 5), sharex=True)
    ax = axes[0, 0]
    _shade(ax, window)
    for k, c in enumerate(signals.commands):
        if _has(df, c):
            ax.plot(df.index, df[c], color=f"C{4 + k}", lw=0.8, label=_short(c))
    ax.set_ylabel("command " + ", ".join(f"{_short(c)} ({_unit(df, c) if _unit(df, c) not in ('', '1') else '-'})"
                                         for c in signals.commands))
    lo, hi = signals.command_range
    if lo is not None and hi is not None and hi > lo:
        margin = 0.025 * (hi - lo)
        ax.set_ylim(lo - margin, hi + margin)
    ax.grid(True, alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax = axes[1, 0]
    _shade(ax, window)
    if signals.position and _has(df, signals.position):
        ax.plot(df.index, df[signals.position] * 100, color="C5", lw=1)
        ax.set_ylabel(f"{_short(signals.position)} (cm)")
    ax.set_xlabel("t (s)")
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def plot_pressures(df, path, signals: TraceSignals, title: str = "", window=None) -> None:
    """The pressures (bar abs), one panel per group, with the controller's estimates of them (dashed)."""
    groups = signals.pressure_groups
    fig, axes = _fig(max(1, len(groups)), 1, size=(9, 3 * max(2, len(groups))), sharex=True)
    estimates = {truth: est for _, est, truth in signals.estimates}
    for ax, (label, cols) in zip(axes[:, 0], groups):
        _shade(ax, window)
        for k, col in enumerate(cols):
            if _has(df, col):
                ax.plot(df.index, df[col] / 1e5, color=f"C{k}", lw=0.8 + 0.4 * k, label=_short(col))
            est = estimates.get(col)
            if est and _has(df, est):
                ax.plot(df.index, df[est] / 1e5, color="k", lw=1, ls="--", label=f"{_short(col)} estimate")
        ax.set_ylabel(f"{label} (bar abs)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[0, 0].set_title(title, fontsize=10)
    axes[-1, 0].set_xlabel("t (s)")
    _save(fig, path)


def plot_displaced(df, path, signals: TraceSignals, title: str = "", window=None) -> None:
    """The outputs the disturbance inputs displace (mm, from their first value) above the disturbance (N)."""
    fig, axes = _fig(2, 1, size=(8, 6))
    t = df.index.to_numpy(float)
    for ax in axes[:, 0]:
        _shade(ax, window)
        ax.grid(True, alpha=0.3)
    for d, y in signals.displaced:
        if _has(df, y):
            axes[0, 0].plot(t, (df[y] - df[y].iloc[0]) * 1e3, lw=1.2, label=f"{_short(y)} - {_short(y)}(0)")
        if _has(df, d):
            axes[1, 0].plot(t, df[d], lw=1.2, label=_short(d))
    axes[0, 0].set_ylabel("displacement (mm)")
    axes[1, 0].set_ylabel("disturbance (N)")
    axes[1, 0].set_xlabel("t (s)")
    for ax in axes[:, 0]:
        ax.legend(loc="best", fontsize=8)
    if title:
        axes[0, 0].set_title(title, fontsize=10)
    _save(fig, path)


def plot_run(df, out_dir, signals: TraceSignals, title: str = "", metrics: Mapping[str, Any] | None = None,
             window=None) -> list[str]:
    """``<quantity>.png`` (actuator: force.png), command.png and, with pressures, pressures.png in ``out_dir``;
    returns the file names."""
    out_dir = Path(out_dir)
    if signals.tracked is None:  # a controller that owns its task (the robot): the displaced outputs instead
        files = ["displacement.png", "command.png"]
        plot_displaced(df, out_dir / files[0], signals, title, window)
    else:
        files = [f"{signals.tracked_quantity}.png", "command.png"]
        plot_tracking(df, out_dir / files[0], signals, title, metrics, window)
    plot_command(df, out_dir / files[1], signals, title, window)
    if signals.pressure_groups:
        plot_pressures(df, out_dir / "pressures.png", signals, title, window)
        files.append("pressures.png")
    return files


def plot_comparison(panels: Sequence[Sequence[tuple[str, Any, Mapping[str, Any] | None, Any]]], path,
                    signals: TraceSignals, suptitle: str = "") -> None:
    """A grid of force-tracking panels: ``panels[row][col] = (title, trace, metrics, window)``.

    The demo puts one reference per row and one controller per column (side by side).
    """
    nrows = len(panels)
    ncols = max(len(r) for r in panels)
    fig, axes = _fig(nrows, ncols, size=(6.5 * ncols, 3.6 * nrows))
    for i, row in enumerate(panels):
        for j in range(ncols):
            ax = axes[i, j]
            if j >= len(row) or row[j] is None:
                ax.set_visible(False)
                continue
            title, df, met, window = row[j]
            q, u = signals.tracked_quantity, signals.tracked_unit
            if met:
                title += f"\nMSE = {_fmt(met.get(f'mse_{q}'), f' {u}²')}"
                if met.get("mse_virtual") is not None:
                    title += f", MSE_V = {_fmt(met.get('mse_virtual'), f' {u}²')}"
                if met.get("settling_time") is not None or met.get("overshoot_percent") is not None:
                    title += (f", t_s = {_fmt(met.get('settling_time'), ' s')}, "
                              f"OS = {_fmt(met.get('overshoot_percent'), ' %')}, "
                              f"US = {_fmt(met.get('undershoot_percent'), ' %')}")
            _tracking_axes(ax, df, signals, window, title, virtual=False)
        # same force scale across a row, so the controllers compare at a glance
        ys = [axes[i, j].get_ylim() for j in range(len(row)) if row[j] is not None]
        if ys:
            lo, hi = min(y[0] for y in ys), max(y[1] for y in ys)
            for j in range(len(row)):
                if row[j] is not None:
                    axes[i, j].set_ylim(lo, hi)
    if suptitle:
        fig.suptitle(suptitle)
    _save(fig, path)
