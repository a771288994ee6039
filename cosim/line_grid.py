"""The line model against Bergh-Tijdeman on a grid of tubes (issue 6's targets): peak and low-frequency errors.

Per case (diameter, length, mean pressure, end volume, end exponent) the line and chamber FMUs are linearized
through Model Exchange (:mod:`cosim.freqresp`) and compared with :func:`cosim.bergh_tijdeman.pressure_ratio`:

* where BT has a clear first peak (gain >= ``CLEAR_PEAK``): the errors of the first resonance frequency ``f1``,
  of its gain ``g1`` and of the second resonance frequency ``f2`` (relative, signed);
* everywhere: the largest gain error (relative) and phase error (degrees) from 0 Hz up to the low-frequency band
  edge ``f_lf`` = the lowest of half of BT's first resonance (where it is clear), the frequency where |BT| falls to
  0.1, and the frequency where BT's phase reaches -360 deg.

Targets (``TARGETS``): f1 2 %, g1 5 %, f2 3 %, low-frequency gain 3 % and phase 3 deg.
"""
from __future__ import annotations

import itertools
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from . import bergh_tijdeman
from .cstructs import constant
from .freqresp import FMU_DIR, linearize_line
from .linear import linearize

DIAMETERS = (0.002, 0.004, 0.006)              # m
LENGTHS = (1.0, 2.0, 5.0, 10.0, 20.0)          # m
PRESSURES = (1e5, 3e5, 6e5)                    # Pa abs
END_VOLUMES = (0.0, 5e-6, 20e-6, 50e-6)        # m3, 0 = blocked
END_EXPONENTS = (1.0, 1.4)
CLEAR_PEAK = 1.05
TARGETS = {"f1": 0.02, "g1": 0.05, "f2": 0.03, "lf_gain": 0.03, "lf_phase_deg": 3.0}
TEMPERATURE = 293.15
VISCOSITY = 1.81e-5


def grid_cases() -> list[dict]:
    """The issue's 360 cases (blocked ends appear once per end exponent, as specified)."""
    return [dict(diameter=D, length=L, pressure=p, end_volume=V, end_exponent=k)
            for D, L, p, V, k in itertools.product(DIAMETERS, LENGTHS, PRESSURES, END_VOLUMES, END_EXPONENTS)]


@lru_cache(maxsize=64)
def _chamber(pressure: float, end_volume: float, end_exponent: float, fmu_dir: Path):
    common = {"T_air": TEMPERATURE, "air_viscosity": VISCOSITY}
    return linearize(fmu_dir / "chamber.fmu", ["port.m_flow"], ["port.p"],
                     parameters={**common, "chamber_heat_model": 0 if end_exponent == 1.0 else 1,
                                 "chamber_polytropic_exponent": end_exponent, "p_initial": pressure},
                     input_values={"port.m_flow": 0.0, "V": end_volume, "der_V": 0.0})


class _Line:
    """Frequency response of one linearized line, with any end volume."""

    def __init__(self, diameter, length, pressure, segments, line_model, fmu_dir):
        self.pressure, self.fmu_dir = pressure, fmu_dir
        self.space = linearize_line(length, diameter, pressure, segments=segments, temperature=TEMPERATURE,
                                    viscosity=VISCOSITY, line_model=line_model, fmu_dir=fmu_dir)

    def ratio(self, f, end_volume, end_exponent):
        G = self.space.frequency_response(f)
        g11, g12, g21, g22 = G[:, 0, 0], G[:, 0, 1], G[:, 1, 0], G[:, 1, 1]
        if end_volume > 0:
            H = _chamber(self.pressure, end_volume, end_exponent, self.fmu_dir).frequency_response(f)[:, 0, 0]
            pb = H * g21 / (1.0 - H * g22)
        else:
            pb = -g21 / g22
        return pb / (g11 + g12 * pb)


def _peaks(response, f: np.ndarray, count: int = 2) -> list[tuple[float, float]]:
    """The first `count` local maxima of |response| on the grid f, each zoomed by resampling its bracket."""
    g = np.abs(response(f))
    idx = np.nonzero((g[1:-1] > g[:-2]) & (g[1:-1] >= g[2:]))[0][:count] + 1
    out = []
    for i in idx:
        lo, hi = f[i - 1], f[i + 1]
        for _ in range(6):
            sub = np.linspace(lo, hi, 21)
            gs = np.abs(response(sub))
            m = int(np.clip(np.argmax(gs), 1, sub.size - 2))
            lo, hi = sub[m - 1], sub[m + 1]
        out.append(bergh_tijdeman._parabolic_vertex(sub[m - 1], sub[m], sub[m + 1], gs[m - 1], gs[m], gs[m + 1]))
    return out


def evaluate_case(case: dict, line: _Line) -> dict:
    """Errors of one case (see the module docstring); NaN where a criterion does not apply."""
    D, L, p, V, k = (case[x] for x in ("diameter", "length", "pressure", "end_volume", "end_exponent"))
    R = constant("AIR_GAS_CONSTANT")  # models/air.h
    gas = bergh_tijdeman.Gas(viscosity=VISCOSITY, gas_constant=R)
    c0 = np.sqrt(gas.gamma * R * TEMPERATURE)
    f0 = c0 / (4 * L)

    def bt(f):
        return bergh_tijdeman.pressure_ratio(f, L, D, V, p, TEMPERATURE, gas=gas, end_polytropic_exponent=k)

    def model(f):
        return line.ratio(f, V, k)

    f = np.linspace(0.002, 3.6, 1800) * f0
    bt_peaks, model_peaks = _peaks(bt, f), _peaks(model, f)
    row = dict(case)
    clear = bool(bt_peaks) and bt_peaks[0][1] >= CLEAR_PEAK
    row.update(clear_peak=clear, bt_f1=np.nan, bt_g1=np.nan, f1=np.nan, g1=np.nan, f2=np.nan)
    if clear:
        row.update(bt_f1=bt_peaks[0][0], bt_g1=bt_peaks[0][1])
        if model_peaks:
            row.update(f1=model_peaks[0][0] / bt_peaks[0][0] - 1, g1=model_peaks[0][1] / bt_peaks[0][1] - 1)
        else:
            row.update(f1=np.inf, g1=np.inf)
        if len(bt_peaks) > 1:
            row["f2"] = model_peaks[1][0] / bt_peaks[1][0] - 1 if len(model_peaks) > 1 else np.inf

    # low-frequency band: up to the lowest of f1/2, |BT| = 0.1 and BT phase = -360 deg
    gain, phase = bergh_tijdeman.gain_phase(bt(f))
    edges = [f[-1]]
    if clear:
        edges.append(0.5 * bt_peaks[0][0])
    below = np.nonzero(gain < 0.1)[0]
    if below.size:
        edges.append(f[below[0]])
    past = np.nonzero(phase <= -360.0)[0]
    if past.size:
        edges.append(f[past[0]])
    f_lf = min(edges)
    band = np.linspace(f_lf / 400, f_lf, 400)
    bt_gain, bt_phase = bergh_tijdeman.gain_phase(bt(band))
    gain, phase = bergh_tijdeman.gain_phase(model(band))
    rel = gain / bt_gain - 1
    dphi = phase - bt_phase
    row.update(f_lf=f_lf, lf_gain=float(rel[np.argmax(np.abs(rel))]), lf_phase_deg=float(dphi[np.argmax(np.abs(dphi))]))
    return row


def passes(df: pd.DataFrame) -> pd.DataFrame:
    """Boolean pass columns for each target (criteria that do not apply pass)."""
    out = pd.DataFrame(index=df.index)
    for name, bound in TARGETS.items():
        out[name] = ~(np.abs(df[name]) > bound)  # NaN (not applicable) passes
    out["all"] = out.all(axis=1)
    return out


def run_grid(cases: list[dict] | None = None, segments: int = 24, line_model: int = 1, fmu_dir: Path = FMU_DIR,
             progress=None) -> pd.DataFrame:
    """Evaluate the cases (default: the whole grid); one row per case with the signed errors and pass flags."""
    cases = grid_cases() if cases is None else cases
    rows = []
    lines = {}
    for i, case in enumerate(cases):
        key = (case["diameter"], case["length"], case["pressure"])
        if key not in lines:
            lines.clear()
            lines[key] = _Line(*key, segments=segments, line_model=line_model, fmu_dir=fmu_dir)
        rows.append(evaluate_case(case, lines[key]))
        if progress:
            progress(i + 1, len(cases))
    df = pd.DataFrame(rows)
    ok = passes(df)
    for name in ok:
        df[f"pass_{name}"] = ok[name]
    df["segments"], df["line_model"] = segments, line_model
    return df


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Pass rate (%) and worst signed error of each criterion."""
    rows = []
    for name, bound in TARGETS.items():
        values = df[name].dropna()
        worst = values.iloc[int(np.argmax(np.abs(values.values)))] if len(values) else np.nan
        case = df.loc[values.index[int(np.argmax(np.abs(values.values)))]] if len(values) else None
        where = (f"{case.diameter * 1e3:g} mm / {case.length:g} m / {case.pressure / 1e5:g} bar / "
                 f"{case.end_volume * 1e6:g} cm3 / k {case.end_exponent:g}") if case is not None else ""
        rows.append(dict(criterion=name, bound=bound, cases=len(values),
                         pass_percent=100.0 * np.mean(np.abs(values) <= bound) if len(values) else np.nan,
                         worst=worst, worst_case=where))
    rows.append(dict(criterion="all", bound=np.nan, cases=len(df), pass_percent=100.0 * df.pass_all.mean(),
                     worst=np.nan, worst_case=""))
    return pd.DataFrame(rows)


def plot_errors(df: pd.DataFrame, path: Path, title: str = "") -> None:
    """One PNG: the distribution of each error over the grid, with the target bounds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(TARGETS)
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.6))
    for ax, name in zip(axes, names):
        values = df[name].replace([np.inf, -np.inf], np.nan).dropna()
        scale = 1.0 if name.endswith("deg") else 100.0
        unit = "deg" if name.endswith("deg") else "%"
        ax.hist(values * scale, bins=30, color="tab:blue", alpha=0.8)
        for sign in (-1, 1):
            ax.axvline(sign * TARGETS[name] * scale, color="tab:red", ls="--")
        ax.set_title(f"{name} ({len(values)} cases)")
        ax.set_xlabel(f"error ({unit})")
    axes[0].set_ylabel("cases")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def bode_comparison(path: Path, lengths=(2.0, 5.0, 10.0), diameter: float = 0.004, pressure: float = 5e5,
                    end_volume: float = 20e-6, end_exponent: float = 1.4, segments: int = 24,
                    fmu_dir: Path = FMU_DIR) -> pd.DataFrame:
    """Bode plot (one PNG, one column per length) of BT and both line models, and the table of their first-peak
    errors (f1, g1 relative to BT) for the README."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    R = constant("AIR_GAS_CONSTANT")
    gas = bergh_tijdeman.Gas(viscosity=VISCOSITY, gas_constant=R)
    fig, axes = plt.subplots(2, len(lengths), figsize=(4.2 * len(lengths), 6), sharex="col")
    rows = []
    for col, L in enumerate(lengths):
        f = np.linspace(0.2, 3.2, 1500) * np.sqrt(1.4 * R * TEMPERATURE) / (4 * L)
        bt = bergh_tijdeman.pressure_ratio(f, L, diameter, end_volume, pressure, TEMPERATURE, gas=gas,
                                           end_polytropic_exponent=end_exponent)
        curves = {"Bergh-Tijdeman": bt}
        for model, label in ((1, "line_model 1 (new)"), (0, "line_model 0 (old)")):
            line = _Line(diameter, L, pressure, segments, model, fmu_dir)
            curves[label] = line.ratio(f, end_volume, end_exponent)
            case = dict(diameter=diameter, length=L, pressure=pressure, end_volume=end_volume,
                        end_exponent=end_exponent)
            row = evaluate_case(case, line)
            rows.append(dict(length=L, line_model=model, bt_f1=row["bt_f1"], bt_g1=row["bt_g1"],
                             f1=row["f1"], g1=row["g1"], f2=row["f2"]))
        for (label, r), style in zip(curves.items(), ("k-", "C0-", "C3--")):
            gain, phase = bergh_tijdeman.gain_phase(r)
            axes[0, col].semilogy(f, gain, style, label=label, lw=1.4 if label.startswith("B") else 1.1)
            axes[1, col].plot(f, phase, style, lw=1.1)
        axes[0, col].set_title(f"{L:g} m x {diameter * 1e3:g} mm, {pressure / 1e5:g} bar, {end_volume * 1e6:g} cm3")
        axes[1, col].set_xlabel("frequency (Hz)")
        for ax in axes[:, col]:
            ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].set_ylabel("gain |p_end / p_inlet|")
    axes[1, 0].set_ylabel("phase (deg)")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return pd.DataFrame(rows)
