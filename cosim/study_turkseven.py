"""The Turkseven & Ueda (2017) study: ``python -m cosim study turkseven --out DIR [--retune]`` / ``make study``.

What it does, in order:

1. **Gains.** The cached gains of the tuning rule (:data:`CACHED_GAINS`, shipped with the repository and written by
   ``python -m cosim tune scenarios/turkseven_mss.toml --line-lengths 2,5,7.25,10``, :mod:`cosim.tune`; the rule and
   search that produced them are in the same file), or with ``retune`` the same tuning from scratch into
   ``DIR/tune``.  One gain set per controller and line length, fixed across references (the paper's protocol).
2. **The 32 cases** (2 controllers x 2/5/7.25/10 m x step, 0.5, 1, 2 Hz; the reference 5 + 15 sin(2 pi f t) N, the
   step 5 -> 20 N: the built-in presets of :mod:`cosim.sweep_file`) through :func:`cosim.sweep.run_sweep` into
   ``DIR/runs`` (resumable; traces kept for the figures).
3. **Figures and tables**: Table I analogue with the paper's MSS values beside, Fig. 6 (MSE_F per length and
   frequency), Fig. 7-9 (10 m step, 1 Hz, 2 Hz traces with F_Vd), Fig. 10 (chamber pressures at 10 m / 2 Hz and the
   estimation MSE per length, the standard model and the line observer *replayed on the same recorded data*: the
   MSS run's sensors and commands, :mod:`controllers.estimators`).
4. **Verdicts** on the four claims (:func:`verdicts`; each with the numbers and the criterion it was judged by).
5. **Sensitivity** (:data:`SENSITIVITY`): the claims' cases (2 and 10 m, 2 Hz) again under the old line model, the
   line grid, the gains +-30 % and, for the MSS, the observer's friction law; the estimators replayed with eq. 16
   and with the plant's law.
6. ``DIR/report.html`` (:mod:`cosim.report_html`) with its PNGs in ``DIR/figures`` and ``DIR/results.csv``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from .metrics import FlagThresholds
from .report_html import Report, Section, Verdict, write_report
from .result_dir import ResultDir
from .schema import REPO
from .signals import SENSOR_BLOCK
from .tune import CASE_TIMEOUT_S

__all__ = ["PAPER_TABLE_I", "CACHED_GAINS", "BASE", "LENGTHS", "REFERENCES", "SENSITIVITY", "StudyError",
           "StudyResult", "study_cases", "verdicts", "replay_estimators", "run_study"]

BASE = REPO / "scenarios" / "turkseven_mss.toml"
CACHED_GAINS = REPO / "scenarios" / "tuned" / "turkseven.toml"
LENGTHS = (2.0, 5.0, 7.25, 10.0)
REFERENCES: tuple[str | float, ...] = ("step", 0.5, 1.0, 2.0)
KINDS = ("smc", "mss")
LABEL = {"smc": "standard SMC", "mss": "MSS (line model)"}

PAPER_TABLE_I = {  # Turkseven & Ueda 2017, Table I: the MSS on the rig, (MSE_F, MSE_V) in N^2
    2.0: {0.5: (0.74, 0.82), 1.0: (0.66, 1.20), 2.0: (2.63, 8.26)},
    5.0: {0.5: (0.26, 1.25), 1.0: (0.70, 4.78), 2.0: (3.04, 15.70)},
    7.25: {0.5: (0.32, 2.0), 1.0: (0.82, 7.68), 2.0: (3.51, 19.35)},
    10.0: {0.5: (0.74, 1.35), 1.0: (0.95, 5.07), 2.0: (4.02, 12.27)},
}

FEEDBACK_GAINS = {"smc": ("lambda", "k"), "mss": ("kp1", "ki1", "kp2", "ki2")}
"""The gains scaled by the +-30 % sensitivity: every feedback gain of each law (the feed-forward, the filters and
the options stay)."""

SENSITIVITY: dict[str, dict[str, Any]] = {
    "default": {},
    "old line model (line_model = 0: steady friction, isothermal)": {"line_model": 0},
    "line_segments = 12": {"line_segments": 12},
    "line_segments = 48": {"line_segments": 48},
    "feedback gains x 0.7": {"gain_scale": 0.7},
    "feedback gains x 1.3": {"gain_scale": 1.3},
    "MSS observer with the plant's friction law (observer_friction = -1)": {"observer_friction": -1},
}
"""Variants of the sensitivity section: plant parameters, ``gain_scale`` (FEEDBACK_GAINS) or the MSS's
``observer_friction``."""
SENSITIVITY_LENGTHS = (2.0, 10.0)
SENSITIVITY_RUN = {"duration": 4.0, "window": [1.5, 4.0], "reference.frequency_hz": 2.0}
"""The sensitivity runs: 2 Hz sines, 5 whole periods after a 1.5 s start (shorter than the main grid's: there are
7 variants)."""


class StudyError(ValueError):
    """The study cannot start (e.g. no cached gains for a configuration); nothing is written."""


@dataclass
class StudyResult:
    report: Path
    table: pd.DataFrame
    verdicts: list[Verdict]
    failed: int


# ---------------------------------------------------------------------------------------------------------------
# cases
# ---------------------------------------------------------------------------------------------------------------

def _ref_label(ref: str | float) -> str:
    return "step" if ref == "step" else f"{float(ref):g} Hz"


SINE_RUN = {"duration": 6.0, "window": [2.0, 6.0]}
"""The sines of the main grid: evaluated over [2, 6] s, whole periods of 0.5, 1 and 2 Hz (2, 4, 8), once the
start from the charged lines is over (the scenarios' 8 s runs with [3, 8] cost a third more for the same
periodic state)."""


def _reference_overrides(ref: str | float) -> dict:
    if ref == "step":
        return {"reference": "step"}
    return {"reference": "sine", "reference.frequency_hz": float(ref), **SINE_RUN}


def study_cases(gains: Mapping[tuple[str, float], Mapping[str, float]], lengths: Sequence[float] = LENGTHS,
                references: Sequence[str | float] = REFERENCES, kinds: Sequence[str] = KINDS
                ) -> tuple[list[dict], list[dict]]:
    """(sweep cases, labels): every controller x length x reference with that configuration's gains."""
    cases, labels = [], []
    for kind in kinds:
        for L in lengths:
            g = _gains(gains, kind, L)
            for ref in references:
                cases.append({"controller.kind": kind, "line_length": float(L), "controller.gains": g,
                              **_reference_overrides(ref)})
                labels.append({"kind": kind, "line_length": float(L), "reference": _ref_label(ref)})
    return cases, labels


def _gains(gains, kind: str, L: float) -> dict:
    try:
        return dict(gains[(kind, float(L))])
    except KeyError:
        have = ", ".join(f"{k} {length:g} m" for k, length in sorted(gains))
        raise StudyError(f"no tuned gains for {kind} at {L:g} m (have: {have or 'none'}); run with --retune or "
                         f"python -m cosim tune {BASE.relative_to(REPO)} --line-lengths "
                         f"{','.join(f'{x:g}' for x in LENGTHS)} --out DIR and copy DIR/tuned.toml to "
                         f"{CACHED_GAINS.relative_to(REPO)}") from None


def _run(cases: list[dict], labels: list[dict], out: Path, workers: int | None, traces: bool) -> pd.DataFrame:
    """Run the cases (each distinct case once) through the sweep engine; one row per label."""
    import json

    from .sweep import run_sweep
    from .sweep_file import sweep_from_dict

    keys = [json.dumps(c, sort_keys=True) for c in cases]
    unique = list(dict.fromkeys(keys))
    df = run_sweep(sweep_from_dict({"base": str(BASE), "cases": [json.loads(k) for k in unique]},
                                   source="study turkseven"), out, workers=workers, traces=traces,
                   timeout_s=CASE_TIMEOUT_S)
    keep = [c for c in df.columns if not c.startswith(("controller.gains", "controller.kind", "line_length",
                                                       "reference"))]
    rows = df[keep].reset_index(drop=True).iloc[[unique.index(k) for k in keys]].reset_index(drop=True)
    return pd.concat([pd.DataFrame(labels), rows], axis=1)


def _load_gains(out: Path, retune: bool, workers: int | None, path: Path) -> tuple[dict, dict, Path]:
    from .tune import load_tuned, tune, tuned_gains

    if retune:
        tune(BASE, out / "tune", line_lengths=LENGTHS, kinds=KINDS, workers=workers)
        path = out / "tune" / "tuned.toml"
    elif not Path(path).is_file():
        raise StudyError(f"{path} is missing: run with --retune")
    doc = load_tuned(path)
    return tuned_gains(doc), doc, path


# ---------------------------------------------------------------------------------------------------------------
# estimators replayed (Fig. 10)
# ---------------------------------------------------------------------------------------------------------------

def _signals(sc):
    from .signals import trace_signals

    return trace_signals(sc.contract)


def _trace(case_dir: Path) -> pd.DataFrame:
    from .trace_csv import read_csv

    return read_csv(case_dir / "trace.csv")


def replay_estimators(case_dir: Path, frictions: Sequence[int] = (1,)) -> dict[str, Any]:
    """Both estimators on one recorded run (its ``trace.csv``: the sensors the controller read, the commands it
    sent): the standard model and the line observer with each friction law of ``frictions`` (models/line.h
    LineFriction; -1: the plant's own), over the run's evaluation window.  Returns {"standard": MSE, ("line", law):
    MSE} in Pa^2 (both chambers, :func:`cosim.metrics.mse_chamber_pressure_estimate`) and the estimated traces."""
    from controllers.common import ACTUATOR_INPUTS, plant_from_dict
    from controllers.estimators import LineObserver, StandardModelEstimator

    from .metrics import mse_chamber_pressure_estimate
    from .scenario import load_scenario

    sc = load_scenario(case_dir / "scenario.toml")
    plant = plant_from_dict(sc.controller_plant_dict())
    sig = _signals(sc)
    df = _trace(case_dir)
    t = df.index.to_numpy()
    h = sc.step
    u = df[sig.commands[0]].to_numpy()
    # the estimators read what the controllers read: the valve-port pressures and the position (ACTUATOR_INPUTS
    # after the reference: both valve ports, the position, the load cell), as the sensors delivered them
    pva, pvb, x = (df[f"{SENSOR_BLOCK}.{n}"].to_numpy() for n in ACTUATOR_INPUTS[1:4])
    true_a, true_b = (df[plant_col].to_numpy() for _, est, plant_col in sig.estimates if est in df.columns)
    substeps = int((sc.gains or {}).get("observer_substeps", 4))
    std = StandardModelEstimator(plant)
    laws = {law: (int(plant["line_a_friction"]) if law == -1 else int(law)) for law in frictions}
    observers = {law: LineObserver(plant, substeps, resolved) for law, resolved in laws.items()}
    S = np.empty((len(t), 2))
    O = {law: np.empty((len(t), 2)) for law in observers}
    for k in range(len(t)):
        S[k] = std.advance(u[k - 1] if k else 0.0, pva[k], pvb[k], x[k], h)
        for law, obs in observers.items():
            obs.advance(pva[k], pvb[k], x[k], h)
            O[law][k] = obs.pressures(x[k])
    out: dict[Any, Any] = {"t": t, "true": np.c_[true_a, true_b], "standard_trace": S, "window": sc.window}
    out["standard"] = mse_chamber_pressure_estimate(t, S[:, 0], S[:, 1], true_a, true_b, sc.window)
    for law, est in O.items():
        out[("line", law)] = mse_chamber_pressure_estimate(t, est[:, 0], est[:, 1], true_a, true_b, sc.window)
        out[("line_trace", law)] = est
    return out


# ---------------------------------------------------------------------------------------------------------------
# verdicts
# ---------------------------------------------------------------------------------------------------------------

def _mse(table: pd.DataFrame, kind: str, L: float, ref: str, column: str = "mse_force") -> float:
    row = table[(table["kind"] == kind) & (table["line_length"] == L) & (table["reference"] == ref)]
    if row.empty or row.iloc[0]["status"] == "failed":
        return math.nan
    col = "mse_force_whole_periods" if column == "mse_force" and ref != "step" else column
    return float(row.iloc[0][col])


def _reduction(table, L, ref) -> float:
    """1 - MSE_F(MSS) / MSE_F(SMC): the MSS's error reduction (the paper's "up to 75 % lower")."""
    return 1.0 - _mse(table, "mss", L, ref) / _mse(table, "smc", L, ref)


SIMILAR_FACTOR = 1.5
"""Claim 3's "similar": the two MSE_F within a factor 1.5 of each other (Fig. 6 at 2 m shows them within about
that; an error 50 % larger is a difference a reader of Fig. 6 would see)."""
ORDER_FACTOR = 10 ** 0.5
"""Claim 4's "about an order of magnitude": the standard model's MSE at least 10^0.5 (~3.2) times the line model's,
i.e. nearer to a factor 10 than to 1 on Fig. 10b's log axis."""


def verdicts(table: pd.DataFrame, estimation: Mapping[float, Mapping[Any, float]] | None,
             lengths: Sequence[float] = LENGTHS) -> list[Verdict]:
    """The four claims judged on the study's table (and the replayed estimators' MSE per length)."""
    long = [L for L in lengths if L >= 5.0]
    out = []
    pairs = [(L, f) for L in long for f in ("1 Hz", "2 Hz")]
    red = {p: _reduction(table, *p) for p in pairs}
    finite = {p: r for p, r in red.items() if math.isfinite(r)}
    text = "; ".join(f"{L:g} m {f}: {_pct(r)}" for (L, f), r in red.items())
    if not finite:
        out.append(Verdict("(1) The proposed method beats the SMC for >= 5 m at 1-2 Hz, up to 75 % lower MSE_F.",
                           None, "no case at >= 5 m and 1-2 Hz finished"))
    else:
        beats = all(r > 0 for r in finite.values())
        best = max(finite.values())
        holds = (None if len(finite) < len(red) else True) if beats else False
        out.append(Verdict(
            "(1) The proposed method beats the SMC for >= 5 m at 1-2 Hz, up to 75 % lower MSE_F.", holds,
            f"MSE_F reduction 1 - MSS/SMC: {text}. Criterion: lower in every one of these cases; largest reduction "
            f"{100 * best:.0f} % (paper: up to 75 %)."))
    # (2) grows with length (at 1 and 2 Hz) and with frequency (at each length >= 5 m)
    checks = []
    for f in ("1 Hz", "2 Hz"):
        seq = [_reduction(table, L, f) for L in long]
        checks.append((f"with length at {f}", seq, [f"{L:g} m" for L in long]))
    for L in long:
        seq = [_reduction(table, L, f) for f in ("0.5 Hz", "1 Hz", "2 Hz")]
        checks.append((f"with frequency at {L:g} m", seq, ["0.5", "1", "2 Hz"]))
    grows = [all(b > a for a, b in zip(s, s[1:])) for _, s, _ in checks]
    detail = "; ".join(f"{name}: " + " -> ".join(_pct(r) for r in seq) + (" (grows)" if g else
                                                                                      " (does not grow)")
                       for (name, seq, _), g in zip(checks, grows))
    undecided = any(not math.isfinite(r) for _, s, _ in checks for r in s)
    out.append(Verdict("(2) The advantage grows with line length and with reference frequency.",
                       None if undecided else all(grows),
                       f"MSE_F reduction 1 - MSS/SMC {detail}. Criterion: strictly increasing in every sequence "
                       f"({sum(grows)} of {len(grows)} are)."))
    # (3) at 2 m similar
    if 2.0 in lengths:
        ratios = {f: _mse(table, "mss", 2.0, f) / _mse(table, "smc", 2.0, f) for f in ("0.5 Hz", "1 Hz", "2 Hz")}
        ok = all(1 / SIMILAR_FACTOR <= r <= SIMILAR_FACTOR for r in ratios.values())
        out.append(Verdict("(3) At 2 m both controllers perform similarly.",
                           None if any(not math.isfinite(r) for r in ratios.values()) else ok,
                           "MSE_F(MSS)/MSE_F(SMC) at 2 m: " + ", ".join(f"{f} {r:.2f}" for f, r in ratios.items())
                           + f". Criterion: within a factor {SIMILAR_FACTOR:g} either way."))
    if estimation:
        ratios = {L: e["standard"] / e[("line", 1)] for L, e in estimation.items()}
        ok = all(r >= ORDER_FACTOR for r in ratios.values())
        out.append(Verdict(
            "(4) The line model estimates the chamber pressures about an order of magnitude better than the standard "
            "model.", ok,
            "MSE(standard) / MSE(line observer, eq. 16) on the same recorded MSS run at 2 Hz: "
            + ", ".join(f"{L:g} m {r:.1f}x" for L, r in ratios.items())
            + f". Criterion: at least {ORDER_FACTOR:.2g}x (10^0.5) at every length."))
    return out


# ---------------------------------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------------------------------

def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _fig6(table: pd.DataFrame, lengths, frequencies, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, len(frequencies), figsize=(4.3 * len(frequencies) + 0.5, 4), sharey=True,
                             squeeze=False)
    axes = axes[0]
    for ax, f in zip(axes, frequencies):
        ref = _ref_label(f)
        for kind, style in (("smc", "s--"), ("mss", "o-")):
            ax.plot(lengths, [_mse(table, kind, L, ref) for L in lengths], style, label=LABEL[kind])
        ax.plot(lengths, [PAPER_TABLE_I.get(L, {}).get(f, (math.nan,))[0] for L in lengths], "k^:",
                label="paper's MSS (rig, Table I)")
        ax.set_yscale("log")
        ax.set_title(f"{ref} sine")
        ax.set_xlabel("line length (m)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("MSE_F (N$^2$)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _fig_traces(runs: Mapping[str, Path], title: str, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    from .scenario import load_scenario

    for ax, kind in zip(axes, KINDS):
        df = _trace(runs[kind])
        sig = _signals(load_scenario(runs[kind] / "scenario.toml"))
        t = df.index.to_numpy()
        ax.plot(t, df[sig.reference], "k--", lw=1, label="reference F_D")
        ax.plot(t, df[sig.tracked], lw=1.2, label="F_E (load cell)")
        virtual = sig.virtual(df.columns)
        if virtual:
            ax.plot(t, df[virtual[0]], lw=0.9, label="F_Vd (desired valve force)")
            ax.plot(t, df[virtual[1]], lw=0.7, alpha=0.7, label="F_V (valve force)")
        lo, hi = float(df[sig.reference].min()), float(df[sig.reference].max())
        ax.set_ylim(lo - 15.0, hi + 15.0)  # the force range; F_Vd's spike at a step would squash it
        ax.set_title(f"({'ab'[KINDS.index(kind)]}) {LABEL[kind]}")
        ax.set_ylabel("force (N)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[1].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _fig10(replay10: Mapping[Any, Any], estimation: Mapping[float, Mapping[Any, float]], path_a: Path,
           path_b: Path) -> None:
    plt = _plt()
    t = replay10["t"]
    m = (t >= replay10["window"][0]) & (t <= replay10["window"][0] + 1.0)
    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    for i, (ax, side) in enumerate(zip(axes, "ab")):
        ax.plot(t[m], replay10["true"][m, i] / 1e5, "k", lw=1.4, label="true (plant)")
        ax.plot(t[m], replay10[("line_trace", 1)][m, i] / 1e5, lw=1, label="line model (eq. 16)")
        ax.plot(t[m], replay10["standard_trace"][m, i] / 1e5, "--", lw=1, label="standard model")
        ax.set_ylabel(f"P_c{i + 1} chamber {side} (bar)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[1].set_xlabel("time (s)")
    fig.suptitle("Fig. 10a analogue: chamber pressures at 10 m / 2 Hz, both estimators on the MSS run's data")
    fig.tight_layout()
    fig.savefig(path_a, dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    Ls = sorted(estimation)
    ax.plot(Ls, [estimation[L]["standard"] / 1e6 for L in Ls], "s--", label="standard model")
    ax.plot(Ls, [estimation[L][("line", 1)] / 1e6 for L in Ls], "o-", label="line model, eq. 16")
    if all(("line", -1) in estimation[L] for L in Ls):
        ax.plot(Ls, [estimation[L][("line", -1)] / 1e6 for L in Ls], "d:", label="line model, plant's friction law")
    ax.set_yscale("log")
    ax.set_xlabel("line length (m)")
    ax.set_ylabel("MSE of P_c (kPa$^2$)")
    ax.set_title("Fig. 10b analogue: estimation MSE at 2 Hz (same recorded data)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path_b, dpi=90)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------------------------
# tables
# ---------------------------------------------------------------------------------------------------------------

def table_i(table: pd.DataFrame, lengths=LENGTHS, references=REFERENCES) -> pd.DataFrame:
    """Table I analogue: per length, MSE_F of both controllers and the MSS's MSE_V per reference, the paper's MSS
    MSE_F / MSE_V beside (sines only: the paper's table has no step column)."""
    rows = []
    for L in lengths:
        row: dict[str, Any] = {"line length (m)": L}
        for ref in references:
            r = _ref_label(ref)
            row[f"{r} SMC MSE_F"] = _mse(table, "smc", L, r)
            row[f"{r} MSS MSE_F"] = _mse(table, "mss", L, r)
            row[f"{r} MSS MSE_V"] = _mse(table, "mss", L, r, "mse_virtual")
            if ref != "step":
                paper = PAPER_TABLE_I.get(L, {}).get(float(ref))
                row[f"{r} paper MSS MSE_F / MSE_V"] = f"{paper[0]:g} / {paper[1]:g}" if paper else "-"
        rows.append(row)
    return pd.DataFrame(rows)


def _flags(row) -> str:
    f = row.get("flags")
    return f if isinstance(f, str) and f else ("failed" if row.get("status") == "failed" else "-")


def _pct(r: float) -> str:
    return f"{100 * r:+.0f} %" if math.isfinite(r) else "n/a"


def targets_table(table: pd.DataFrame, lengths=LENGTHS) -> pd.DataFrame:
    """The control targets of issue 8 per controller and length: step overshoot, 2 % settling, oscillation; 2 Hz
    amplitude ratio, phase lag, MSE_F; MSE_V of the MSS."""
    rows = []
    for kind in KINDS:
        for L in lengths:
            sel = table[(table["kind"] == kind) & (table["line_length"] == L)].set_index("reference")
            if "step" not in sel.index or "2 Hz" not in sel.index:
                continue
            step, sine = sel.loc["step"], sel.loc["2 Hz"]
            rows.append({
                "controller": kind, "line length (m)": L,
                "step overshoot (%) [<= 20]": float(step["overshoot_percent"]),
                f"step undershoot (%) [<= {FlagThresholds().undershoot_percent:g}]":
                    float(step["undershoot_percent"]),
                "2 % settling (s) [<= 0.6]": float(step["settling_time"]),
                "flags (step; 2 Hz)": f"{_flags(step)}; {_flags(sine)}",
                "2 Hz amplitude ratio [0.9-1.1]": float(sine["tracking_gain"]),
                "2 Hz phase lag (deg) [<= 30]": -float(sine["tracking_phase_deg"]),
                "2 Hz MSE_F (N^2) [<= 4 at 10 m]": float(sine["mse_force_whole_periods"]),
                "2 Hz MSE_V (N^2)": float(sine["mse_virtual"]) if kind == "mss" else "-",
            })
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------------------------
# sensitivity
# ---------------------------------------------------------------------------------------------------------------

def _variant_cases(gains, variants: Mapping[str, Mapping[str, Any]]) -> tuple[list[dict], list[dict]]:
    cases, labels = [], []
    for name, v in variants.items():
        for kind in KINDS:
            if "observer_friction" in v and kind != "mss":
                continue
            for L in SENSITIVITY_LENGTHS:
                g = _gains(gains, kind, L)
                if "gain_scale" in v:
                    g.update({k: g[k] * v["gain_scale"] for k in FEEDBACK_GAINS[kind]})
                if "observer_friction" in v:
                    g["observer_friction"] = v["observer_friction"]
                plant = {k: x for k, x in v.items() if k not in ("gain_scale", "observer_friction")}
                cases.append({"controller.kind": kind, "line_length": L, "controller.gains": g, "reference": "sine",
                              **SENSITIVITY_RUN, **plant})
                labels.append({"variant": name, "kind": kind, "line_length": L, "reference": "2 Hz"})
    return cases, labels


SHAPING = {"none (the tuned gains)": {}, "prefilter_hz = 3": {"prefilter_hz": 3.0},
           "reference_rate_limit = 400 N/s": {"reference_rate_limit": 400.0}}
"""The reference-shaping options both controllers have, tried on the 10 m step and 2 Hz sine: the evidence for the
settling target (a prefilter slow enough to spare the environment's mode costs the sine its amplitude; a rate limit
fast enough for the sine turns the step into a ramp that rings the environment)."""
SHAPING_STEP = {"reference": {"type": "step", "initial": 5.0, "final": 20.0, "time": 1.0}, "duration": 3.0,
                "window": [1.0, 3.0]}


def _shaping_cases(gains, shaping: Mapping[str, Mapping[str, float]]) -> tuple[list[dict], list[dict]]:
    cases, labels = [], []
    L = max(SENSITIVITY_LENGTHS)
    for name, opt in shaping.items():
        for kind in KINDS:
            g = {**_gains(gains, kind, L), **opt}
            for ref, run in (("step", SHAPING_STEP), ("2 Hz", {"reference": "sine", **SENSITIVITY_RUN})):
                cases.append({"controller.kind": kind, "line_length": L, "controller.gains": g, **run})
                labels.append({"variant": name, "kind": kind, "line_length": L, "reference": ref})
    return cases, labels


def _shaping_table(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (name, kind), d in df.groupby(["variant", "kind"], sort=False):
        st, sn = d[d["reference"] == "step"].iloc[0], d[d["reference"] == "2 Hz"].iloc[0]
        rows.append({"option": name, "controller": kind, "step overshoot (%)": float(st["overshoot_percent"]),
                     "step undershoot (%)": float(st["undershoot_percent"]),
                     "2 % settling (s)": float(st["settling_time"]), "step MSE_F (N^2)": float(st["mse_force"]),
                     "2 Hz amplitude ratio": float(sn["tracking_gain"]),
                     "2 Hz MSE_F (N^2)": float(sn["mse_force_whole_periods"])})
    return pd.DataFrame(rows)


def _sensitivity_table(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for name in dict.fromkeys(df["variant"]):
        d = df[df["variant"] == name]

        def get(kind, L):
            r = d[(d["kind"] == kind) & (d["line_length"] == L)]
            if r.empty:  # a variant of the MSS only: the SMC as by default
                r = df[(df["variant"] == next(iter(df["variant"]))) & (df["kind"] == kind) & (df["line_length"] == L)]
            return float(r.iloc[0]["mse_force_whole_periods"]) if len(r) and r.iloc[0]["status"] != "failed" \
                else math.nan
        row = {"variant": name}
        for L in SENSITIVITY_LENGTHS:
            s, m = get("smc", L), get("mss", L)
            row[f"{L:g} m SMC MSE_F"] = s
            row[f"{L:g} m MSS MSE_F"] = m
            row[f"{L:g} m MSS/SMC"] = m / s if s == s and m == m else math.nan
        long, short = row[f"{SENSITIVITY_LENGTHS[-1]:g} m MSS/SMC"], row[f"{SENSITIVITY_LENGTHS[0]:g} m MSS/SMC"]
        row["claim 1 at 10 m (MSS lower)"] = "n/a" if long != long else ("holds" if long < 1 else "does not hold")
        row[f"claim 3 at 2 m (within {SIMILAR_FACTOR:g}x)"] = "n/a" if short != short else (
            "holds" if 1 / SIMILAR_FACTOR <= short <= SIMILAR_FACTOR else "does not hold")
        rows.append(row)
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------------------------
# the study
# ---------------------------------------------------------------------------------------------------------------

def run_study(out: str | os.PathLike, *, retune: bool = False, workers: int | None = None, sensitivity: bool = True,
              lengths: Sequence[float] = LENGTHS, references: Sequence[str | float] = REFERENCES,
              variants: Mapping[str, Mapping[str, Any]] | None = None,
              shaping: Mapping[str, Mapping[str, float]] | None = None, gains_file: str | os.PathLike = CACHED_GAINS) -> StudyResult:
    """Run the study into ``out`` (module docstring) and write ``out/report.html``.  ``lengths``, ``references``
    ``variants`` and ``shaping`` (default :data:`SENSITIVITY`, :data:`SHAPING`) narrow it (the tests run a subset); ``gains_file``: a ``tuned.toml`` of :func:`cosim.tune.tune`
    other than the cached one.  A case that fails is reported, not fatal."""
    from .result_dir import check_output_path

    out = check_output_path(out)
    out.mkdir(parents=True, exist_ok=True)
    gains, doc, gains_path = _load_gains(out, retune, workers, Path(gains_file))
    cases, labels = study_cases(gains, lengths, references)
    table = _run(cases, labels, out / "runs", workers, traces=True)
    case_dir = {(r["kind"], r["line_length"], r["reference"]): out / "runs" / r["case"] for r in
                table.to_dict("records")}
    failed = int((table["status"] == "failed").sum())

    def ok(key):
        return key in case_dir and (case_dir[key] / "trace.csv").is_file()

    estimation = {}
    replay10 = None
    for L in lengths:
        key = ("mss", L, "2 Hz")
        if ok(key):
            r = replay_estimators(case_dir[key], frictions=(1, -1))
            estimation[L] = r
            if L == max(lengths):
                replay10 = r
    vs = verdicts(table, estimation, lengths)

    sens_table = shaping_table = None
    if sensitivity:
        variants = SENSITIVITY if variants is None else variants
        scases, slabels = _variant_cases(gains, variants)
        hcases, hlabels = _shaping_cases(gains, SHAPING if shaping is None else shaping)
        sdf = _run(scases + hcases, slabels + hlabels, out / "sensitivity", workers, traces=False)
        failed += int((sdf["status"] == "failed").sum())
        sens_table = _sensitivity_table(sdf.iloc[:len(scases)])
        shaping_table = _shaping_table(sdf.iloc[len(scases):])

    with ResultDir(out / "figures") as rd:
        figs = rd.staging
        figures: dict[str, tuple[str, Path]] = {}
        sine_refs = [float(r) for r in references if r != "step"]
        if sine_refs:
            _fig6(table, lengths, sine_refs, figs / "fig6.png")
            figures["fig6"] = (f"Fig. 6 analogue: MSE_F per line length at {', '.join(f'{f:g}' for f in sine_refs)} "
                               "Hz, both controllers, with the paper's MSS values (rig) for comparison",
                               Path("figures/fig6.png"))
        L = max(lengths)
        for fig, ref, what in (("fig7", "step", "a 5 -> 20 N step"), ("fig8", "1 Hz", "the 1 Hz sine"),
                               ("fig9", "2 Hz", "the 2 Hz sine")):
            if all(ok((k, L, ref)) for k in KINDS):
                _fig_traces({k: case_dir[(k, L, ref)] for k in KINDS},
                            f"{fig.replace('fig', 'Fig. ')} analogue: {what} at {L:g} m", figs / f"{fig}.png")
                figures[fig] = (f"{fig.replace('fig', 'Fig. ')} analogue: {what} at {L:g} m; (a) standard SMC, "
                                f"(b) MSS with the desired valve force F_Vd", Path(f"figures/{fig}.png"))
        if replay10 is not None:
            _fig10(replay10, estimation, figs / "fig10a.png", figs / "fig10b.png")
            figures["fig10a"] = (f"Fig. 10a analogue: true and estimated chamber pressures, {L:g} m, 2 Hz, one "
                                 "second of the evaluation window", Path("figures/fig10a.png"))
            figures["fig10b"] = ("Fig. 10b analogue: MSE of the chamber-pressure estimate per length at 2 Hz; both "
                                 "estimators replayed on the same recorded MSS run", Path("figures/fig10b.png"))
        rd.commit()

    report = _report(table, vs, figures, estimation, sens_table, shaping_table, doc, gains_path, lengths,
                     references, failed)
    table.to_csv(out / "results.csv.part", index=False)
    os.replace(out / "results.csv.part", out / "results.csv")
    page = write_report(report, out / "report.html")
    return StudyResult(page, table, vs, failed)


def _fmt(v: float) -> str:
    return "n/a" if not (isinstance(v, (int, float)) and math.isfinite(v)) else f"{v:.3g}"


def _report(table, vs, figures, estimation, sens_table, shaping_table, doc, gains_path, lengths, references,
            failed) -> Report:
    rule = doc["rule"]
    search = doc["search"]
    try:
        gains_name = str(Path(gains_path).resolve().relative_to(REPO))
    except ValueError:
        gains_name = str(gains_path)
    intro = Section("What was run", paragraphs=[
        f"Plant: actuator.fmu with the defaults of the repository (line model and grid as built; lines of 4 mm, "
        f"1000 N/m spring-mass environment, lines charged to the valve's null pressure), "
        f"{BASE.relative_to(REPO)}. Cases: {len(table)} = 2 controllers x {len(lengths)} line lengths x "
        f"{len(references)} references, each through the sweep engine; {failed} failed.",
        "Reference amplitude (the paper does not state its own): the force reference 5 + 15 sin(2 pi f t) N, i.e. -10 to 20 N, "
        f"at f = 0.5, 1, 2 Hz, evaluated over whole periods of [{SINE_RUN['window'][0]:g}, "
        f"{SINE_RUN['window'][1]:g}] s; the step is 5 -> 20 N at 1.5 s, evaluated over [1.5, 4] s. Ideal sensors. "
        "Controller rate 1 kHz.",
        f"Gains: {gains_name}, one set per controller and line length, fixed across references (the paper's "
        f"protocol). The rule (cosim.tune): minimise {rule['objective']} subject to overshoot <= "
        f"{rule['max_overshoot_percent']:g} %, 2 % settling <= {rule['max_settling_time_s']:g} s, saturation < "
        f"{100 * rule['max_saturation_fraction']:g} % of the time, no sustained oscillation, 2 Hz amplitude ratio "
        f"{rule['tracking_gain_range'][0]:g}-{rule['tracking_gain_range'][1]:g}, phase lag <= "
        f"{rule['max_phase_lag_deg']:g} deg; searched by {search['method']} (seed {search['seed']}, popsize "
        f"{search['popsize']}, {search['maxiter']} generations) over "
        + ", ".join(f"{k} in [{b[0]:g}, {b[1]:g}]" for k, b in search["parameters"].items())
        + " -- the same parameters for both controllers."])
    tuned_rows = []
    for kind, by_len in doc["tuned"].items():
        for t in by_len.values():
            m = t["metrics"]
            tuned_rows.append({"controller": kind, "line length (m)": t["line_length"],
                               "feasible": "yes" if t["feasible"] else "no",
                               **{k: v for k, v in t["parameters"].items()},
                               "J (N^2)": t["objective"], "violation": t["violation"],
                               "overshoot (%)": m["overshoot_percent"], "settling (s)": m["settling_time_s"],
                               "2 Hz ratio": m["tracking_gain"]})
    intro.tables = [("The tuning rule's choice per configuration (on the rule's own short runs)",
                     pd.DataFrame(tuned_rows))]
    sections = [intro,
                Section("Verdicts on the paper's claims", verdicts=vs),
                Section("Table I analogue", tables=[("MSE_F and MSE_V (N^2); the paper's MSS on the rig beside "
                                                     "(Table I has no step column)", table_i(table, lengths,
                                                                                              references))]),
                Section("Control targets of issue 8", tables=[(
                    "Step and 2 Hz sine per controller and length; the bracket is the target",
                    targets_table(table, lengths))], paragraphs=[_targets_text(table, lengths)])]
    if shaping_table is not None:
        sections[-1].tables = [*sections[-1].tables, (
            f"Evidence for the step targets: the reference-shaping options both controllers have, at "
            f"{max(SENSITIVITY_LENGTHS):g} m (step 5 -> 20 N evaluated over [1, 3] s; 2 Hz sine as in the "
            "sensitivity section)", shaping_table)]
        sections[-1].paragraphs = [*sections[-1].paragraphs, (
            "What limits the step: the environment is a spring-mass of about 6.6 Hz with little damping, and the "
            "force is measured on its spring. A step asks the actuator for a force jump that rings that mode; the "
            "feed-forward of the reference's rate (eqs. 12, 30) is an impulse for a step. A prefilter slow enough "
            "to spare the mode makes the step smooth but costs the 2 Hz sine its amplitude; a rate limit fast "
            "enough for the 2 Hz sine (188 N/s) turns the step into a ramp that rings the environment. The table "
            "above gives the numbers for both controllers."), (
            "Why the steps go the wrong way first (undershoot, flagged): the feed-forward rate is extrapolated "
            "by the line's delay (prediction_s, a Taylor series of the filtered rate); after a step's rate pulse "
            "that extrapolation swings negative for tens of ms, and the valve, saturated on the pulse, is not on "
            "the negative lobe, so the command reverses. The MSS adds its two-segment observer, which has no "
            "transport delay: its force estimate arrives before the force. The prefilter removes the first cause "
            "(undershoot ~0 %) at the cost of the 2 Hz amplitude; a reference preview (preview_s) removes it for "
            "the SMC without that cost (README, \"The main job\").")]
    traces = [figures[k] for k in ("fig6", "fig7", "fig8", "fig9") if k in figures]
    sections.append(Section("Figures 6-9", figures=[(c, p) for c, p in traces]))
    if estimation:
        est = pd.DataFrame([{"line length (m)": L, "standard model (kPa^2)": e["standard"] / 1e6,
                             "line model eq. 16 (kPa^2)": e[("line", 1)] / 1e6,
                             "line model, plant's law (kPa^2)": e.get(("line", -1), math.nan) / 1e6,
                             "standard / eq. 16": e["standard"] / e[("line", 1)],
                             "standard / plant's law": e["standard"] / e.get(("line", -1), math.nan)}
                            for L, e in sorted(estimation.items())])
        sections.append(Section("Figure 10: chamber-pressure estimation", figures=[
            figures[k] for k in ("fig10a", "fig10b") if k in figures], tables=[(
                "Chamber-pressure estimation MSE at 2 Hz, both estimators replayed on the same recorded MSS run", est)],
            paragraphs=["The line observer runs eq. 16's friction (laminar + turbulent added, the paper's) by default; "
                        "the plant's line has its own friction law. The third column replays the observer with the "
                        "plant's steady law instead (observer_friction = -1)."]))
    if sens_table is not None:
        sections.append(Section("Sensitivity", tables=[(
            f"2 Hz sine, {SENSITIVITY_RUN['window'][1] - SENSITIVITY_RUN['window'][0]:g} s of whole periods after "
            f"{SENSITIVITY_RUN['window'][0]:g} s; MSE_F (N^2) per variant", sens_table)], paragraphs=[
            "Each row changes one thing against the default: the plant's line model (line_model 0: steady friction, "
            "isothermal; the default 1: unsteady friction and wall heat transfer) or grid, every feedback gain of "
            "both laws by -30 % / +30 % (SMC lambda, k; MSS kp1, ki1, kp2, ki2), the MSS observer's friction law. "
            "Claim 4 under the friction law is in the table of Figure 10."]))
    return Report("Turkseven & Ueda (2017) on the simulated rig: force control with long lines", sections,
                  subtitle="python -m cosim study turkseven (cosim/study_turkseven.py)")


def _targets_text(table, lengths) -> str:
    tt = targets_table(table, lengths)
    if tt.empty:
        return ""
    bad = []
    for r in tt.to_dict("records"):
        for col, ok in (("step overshoot (%) [<= 20]", lambda v: v <= 20), ("2 % settling (s) [<= 0.6]",
                                                                             lambda v: v <= 0.6),
                        ("2 Hz amplitude ratio [0.9-1.1]", lambda v: 0.9 <= v <= 1.1),
                        ("2 Hz phase lag (deg) [<= 30]", lambda v: v <= 30)):
            v = r[col]
            if not (isinstance(v, float) and math.isfinite(v) and ok(v)):
                bad.append(f"{r['controller']} {r['line length (m)']:g} m {col.split(' [')[0]} = {_fmt(v)}")
    return ("Targets missed: " + "; ".join(bad) + ".") if bad else "Every target in the table is met."
