"""PNG plots of run traces (matplotlib, Agg; no pyplot state, safe to call from worker processes).

Column names are the Master's ("block.signal"): ref.F_ref, plant.F_load, sensor.F_load, ctrl.u,
plant.p_valve_a, ..., ctrl.p_chamber_a_est, ctrl.F_Vd, ctrl.F_V.  Missing columns are skipped.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ["plot_run", "plot_force", "plot_command", "plot_pressures", "plot_comparison"]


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


def _force_axes(ax, df, window=None, title=None, virtual=True):
    t = df.index.to_numpy(float)
    _shade(ax, window)
    if _has(df, "ref.F_ref"):
        ax.plot(t, df["ref.F_ref"], "k--", lw=1.2, label="F_ref")
    if _has(df, "plant.F_load"):
        ax.plot(t, df["plant.F_load"], color="C0", lw=1.2, label="F_load (plant)")
    if virtual and _has(df, "ctrl.F_Vd", "ctrl.F_V"):
        ax.plot(t, df["ctrl.F_Vd"], color="C3", lw=0.9, alpha=0.8, label="F_Vd (desired valve force)")
        ax.plot(t, df["ctrl.F_V"], color="C1", lw=0.8, alpha=0.8, label="F_V (valve force)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("force (N)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)


def plot_force(df, path, title: str = "", metrics: Mapping[str, Any] | None = None, window=None) -> None:
    """Force tracking: F_ref vs the plant's F_load (and F_Vd / F_V of the MSS controller), error below."""
    fig, axes = _fig(2, 1, size=(9, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    sub = title
    if metrics:
        sub += (f"\nMSE_F = {_fmt(metrics.get('mse_force'), ' N²')}, "
                f"MSE_V = {_fmt(metrics.get('mse_virtual'), ' N²')}")
        if metrics.get("overshoot_percent") is not None or metrics.get("settling_time") is not None:
            sub += (f", settling {_fmt(metrics.get('settling_time'), ' s')}, "
                    f"overshoot {_fmt(metrics.get('overshoot_percent'), ' %')}")
    _force_axes(axes[0, 0], df, window, sub)
    axes[0, 0].set_xlabel("")
    ax = axes[1, 0]
    _shade(ax, window)
    if _has(df, "ref.F_ref", "plant.F_load"):
        ax.plot(df.index, df["ref.F_ref"] - df["plant.F_load"], color="C2", lw=1)
    ax.set_ylabel("F_ref - F_load (N)")
    ax.set_xlabel("t (s)")
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def plot_command(df, path, title: str = "", window=None) -> None:
    """Valve command u, and the piston position."""
    fig, axes = _fig(2, 1, size=(9, 5), sharex=True)
    ax = axes[0, 0]
    _shade(ax, window)
    if _has(df, "ctrl.u"):
        ax.plot(df.index, df["ctrl.u"], color="C4", lw=0.8)
    ax.set_ylabel("valve command u (-)")
    ax.set_ylim(-1.05, 1.05)
    ax.grid(True, alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax = axes[1, 0]
    _shade(ax, window)
    if _has(df, "plant.x_piston"):
        ax.plot(df.index, df["plant.x_piston"] * 100, color="C5", lw=1)
    ax.set_ylabel("x_piston (cm)")
    ax.set_xlabel("t (s)")
    ax.grid(True, alpha=0.3)
    _save(fig, path)


def plot_pressures(df, path, title: str = "", window=None) -> None:
    """Valve-port and chamber pressures (bar abs), with the controller's chamber estimates."""
    fig, axes = _fig(2, 1, size=(9, 6), sharex=True)
    for ax, side in zip(axes[:, 0], "ab"):
        _shade(ax, window)
        for col, style, label in ((f"plant.p_valve_{side}", dict(color="C0", lw=0.8), f"p_valve_{side}"),
                                  (f"plant.p_chamber_{side}", dict(color="C1", lw=1.2), f"p_chamber_{side}"),
                                  (f"ctrl.p_chamber_{side}_est", dict(color="k", lw=1, ls="--"),
                                   f"p_chamber_{side} estimate")):
            if _has(df, col):
                ax.plot(df.index, df[col] / 1e5, label=label, **style)
        ax.set_ylabel(f"side {side.upper()} (bar abs)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[0, 0].set_title(title, fontsize=10)
    axes[1, 0].set_xlabel("t (s)")
    _save(fig, path)


def plot_run(df, out_dir, title: str = "", metrics: Mapping[str, Any] | None = None,
             window=None) -> list[str]:
    """force.png, command.png, pressures.png in ``out_dir``; returns the file names."""
    out_dir = Path(out_dir)
    plot_force(df, out_dir / "force.png", title, metrics, window)
    plot_command(df, out_dir / "command.png", title, window)
    plot_pressures(df, out_dir / "pressures.png", title, window)
    return ["force.png", "command.png", "pressures.png"]


def plot_comparison(panels: Sequence[Sequence[tuple[str, Any, Mapping[str, Any] | None, Any]]], path,
                    suptitle: str = "") -> None:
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
            if met:
                title += f"\nMSE_F = {_fmt(met.get('mse_force'), ' N²')}"
                if met.get("mse_virtual") is not None:
                    title += f", MSE_V = {_fmt(met.get('mse_virtual'), ' N²')}"
                if met.get("settling_time") is not None or met.get("overshoot_percent") is not None:
                    title += (f", t_s = {_fmt(met.get('settling_time'), ' s')}, "
                              f"OS = {_fmt(met.get('overshoot_percent'), ' %')}")
            _force_axes(ax, df, window, title, virtual=False)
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
