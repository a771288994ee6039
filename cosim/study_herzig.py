"""``python -m cosim study herzig --out DIR``: Herzig et al. (2018) on the robot2dof FMU, both controllers.

* Section 7.2 / Table 4, disturbance rejection: constant reference (0.35, -0.005) m, K_pneu = (6000, 3000) N/m,
  a 50 N load up (+y), left (-x) and on the paper's diagonal (-50, +50) N (ERRATA: its "↘" is (-x, +y)), applied from
  rest and held; K_cl = 1500 / 2250 / 3000 N/m, B_cl = (250, 500) N s/m and doubled. The measured Cartesian
  stiffness is the force over the steady displacement (cosim.metrics.disturbance_metrics), settling the time into
  a 5 % band of it.
* Section 7.1, tracking: x_cd = 0.3 + 0.004 t, y_cd = -0.03 + 0.025 sin(500 x_cd), K_cl = 2000 N/m,
  B_cl = (300, 400) N s/m, pneumatic stiffness references stepping at random (seeded) with tanh-smoothed steps,
  from x_c(0) = 0.281 m, y_c(0) = -0.010 m with the chambers at 1 bar (K_pneu(0) = 1091, 540 N/m).
* Section 8.1, the experiment's circle (radius 40 mm, period 6 s, K_cl = 3000 N/m, B_cl = 300 N s/m), simulated.
  Its centre (0.45, 0.025) m is outside the simulation model's workspace (Table 3: cylinder 2 would need
  y2 = 0.24 m at (0.49, 0.025) m, beyond its 0.2 m half stroke; the rig's frame is not Table 3's), so the circle is
  run about the section 7.2 pose (0.35, -0.005) m, where rest pressures exist all around it.

Every case is one scenario (scenarios/herzig_disturbance.toml plus overrides) in a sweep file DIR/sweeps/*.toml
run by the sweep engine (:func:`cosim.sweep.run_sweep`: resumable, so a second run into DIR reruns nothing); the
report DIR/report.html (cosim.report_html) holds the Table 4 analogue with the paper's numbers alongside, the
figures and a verdict per claim.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Mapping


__all__ = ["PAPER_TABLE4", "DIRECTIONS", "run_study", "add_arguments", "main"]

BASE = "scenarios/herzig_disturbance.toml"
STIFFNESSES = (1500.0, 2250.0, 3000.0)  # N/m, K_clx = K_cly (section 7.2)
DAMPING = (250.0, 500.0)  # N s/m, B_cl1, B_cl2 (section 7.2); doubled in its second half
CONTROLLERS = ("backstepping", "impedance")
DIRECTIONS = {"up": (90.0, 50.0), "left": (180.0, 50.0), "diagonal": (135.0, 50.0 * math.sqrt(2.0))}
"""name: (direction_deg from +x counter-clockwise, magnitude N); the diagonal is (-50, +50) N (ERRATA)."""

# Table 4 of the paper: (controller, direction) -> {K_cl: {axis: (displacement mm, measured stiffness N/m)}}
_BS_LEFT = {1500: {"x": (-33.0, 1515)}, 2250: {"x": (-22.0, 2273)}, 3000: {"x": (-16.6, 3012)}}
PAPER_TABLE4: dict[tuple[str, str], dict[int, dict[str, tuple[float, float]]]] = {
    ("backstepping", "up"): {1500: {"y": (33.08, 1511)}, 2250: {"y": (22.29, 2243)}, 3000: {"y": (16.58, 3001)}},
    ("backstepping", "left"): _BS_LEFT,
    ("backstepping", "diagonal"): {1500: {"x": (-32.8, 1524), "y": (36.75, 1361)},
                                   2250: {"x": (-22.1, 2262), "y": (23.64, 2115)},
                                   3000: {"x": (-16.4, 3049), "y": (17.5, 2857)}},
    ("impedance", "up"): {1500: {"y": (33.7, 1483)}, 2250: {"y": (22.29, 2243)}, 3000: {"y": (16.66, 3001)}},
    ("impedance", "left"): _BS_LEFT,  # the paper prints the same row for both controllers
    ("impedance", "diagonal"): {1500: {"x": (-32.8, 1524), "y": (37.06, 1349)},
                                2250: {"x": (-22.0, 2273), "y": (23.85, 2096)},
                                3000: {"x": (-16.4, 3049), "y": (17.5, 2857)}},
}

AXIS_TOLERANCE = 0.03
"""Claim (1), "within a few %": 3 %, three times the paper's own worst along-axis error (1.01 %, Table 4)."""
STIFFNESS_UNCHANGED = 0.01
"""Claim (2), "leaves K_cl unchanged": < 1 % (issue 12), the paper's Table 4 rounding."""

WAVE_SEED = 2018  # the random stiffness steps of section 7.1 (the paper does not give its levels)


def _wave_task(duration: float) -> dict[str, Any]:
    """Section 7.1's task: the wave and pneumatic stiffness steps every 2 s from 1 s, levels drawn uniformly from
    [2500, 5500] N/m (cylinder 1) and [1000, 2800] N/m (cylinder 2) — inside the range where rest pressures
    exist along the whole path (p_atm .. p_supply; K_pneu1 < 2500 N/m is not reachable at its low end) — each step
    blended by tanh over 0.15 s (C^1, section 5)."""
    import numpy as np

    rng = np.random.default_rng(WAVE_SEED)
    times = np.arange(1.0, duration - 0.5, 2.0)
    steps = lambda lo, hi: [[float(t), float(round(rng.uniform(lo, hi)))] for t in times]  # noqa: E731
    return {"position": {"type": "wave", "x0": 0.3, "rate": 0.004, "y0": -0.03, "amplitude": 0.025,
                         "wavenumber": 500.0},
            "stiffness": 2000.0, "damping": [300.0, 400.0],
            "stiffness_pneu": [{"initial": 1091.0, "steps": steps(2500.0, 5500.0), "width": 0.15},
                               {"initial": 540.0, "steps": steps(1000.0, 2800.0), "width": 0.15}]}


CIRCLE_CENTRE = (0.35, -0.005)  # m, the section 7.2 pose (module docstring: why not the paper's (0.45, 0.025))
CIRCLE_STIFFNESS_PNEU = (4000.0, 2000.0)  # N/m: section 8.1 gives none; rest pressures exist all around the circle


def _circle_task() -> dict[str, Any]:
    return {"position": {"type": "circle", "x0": CIRCLE_CENTRE[0], "y0": CIRCLE_CENTRE[1], "radius": 0.04,
                         "period": 6.0},
            "stiffness": 3000.0, "damping": [300.0, 300.0], "stiffness_pneu": list(CIRCLE_STIFFNESS_PNEU)}


def _tracking_overrides(name: str, quick: bool) -> tuple[dict[str, Any], dict[str, Any]]:
    """(scenario overrides, the task) of a tracking study: ``wave`` (7.1) or ``circle`` (8.1)."""
    from controllers.robot2dof.loop import rest_pressures

    if name == "wave":
        duration = 7.0 if quick else 15.0
        task = _wave_task(duration)
        plant = {"x_c_initial": 0.281, "y_c_initial": -0.010, "p_initial": 1e5}  # section 7.1's initial state
        window = [3.0, duration]  # after the initial transient from 1 bar
    else:
        duration = 8.0 if quick else 12.0
        task = _circle_task()
        start = (CIRCLE_CENTRE[0] + 0.04, CIRCLE_CENTRE[1])
        plant = {"x_c_initial": start[0], "y_c_initial": start[1],
                 **rest_pressures({}, start, CIRCLE_STIFFNESS_PNEU)}
        window = [2.0, duration]
    overrides = {"name": f"herzig_{name}", "duration": duration, "window": window,
                 "plant": {"parameters": plant}, "controller": task, "disturbance": {"magnitude": 0.0}}
    return overrides, task


RAN = ("ok", "flagged")
"""Statuses of a case that ran to the end (a flagged run has its metrics and a flag, cosim.metrics.status_flags)."""


def _run_sweep(out: Path, name: str, overrides: Mapping[str, Any], grid: Mapping[str, list], workers: int | None):
    """The sweep file DIR/sweeps/<name>.toml through cosim.sweep.run_sweep into DIR/<name>/, traces kept; its
    table with a ``trace`` column (the case's trace.csv)."""
    from .sweep import run_sweep
    from .toml_writer import dumps_toml

    path = out / "sweeps" / f"{name}.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dumps_toml({"base": BASE, **overrides, "grid": dict(grid)}), encoding="utf-8")
    df = run_sweep(path, out / name, workers=workers, traces=True, progress=True)
    df["trace"] = [str(out / name / c / "trace.csv") for c in df["case"]]
    return df


def run_disturbance(out: Path, workers: int | None, stiffnesses=STIFFNESSES):
    """Section 7.2: every case, one row each (columns of run_sweep plus ``controller``, ``direction``,
    ``stiffness``, ``doubled``)."""
    import pandas as pd

    frames = []
    doubled = [list(DAMPING), [2.0 * b for b in DAMPING]]
    for group, names in (("axes", ("up", "left")), ("diagonal", ("diagonal",))):
        magnitude = DIRECTIONS[names[0]][1]
        grid = {"controller.kind": list(CONTROLLERS), "disturbance.direction_deg": [DIRECTIONS[n][0] for n in names],
                "controller.stiffness": list(stiffnesses), "controller.damping": doubled}
        frames.append(_run_sweep(out, group, {"disturbance": {"magnitude": magnitude}}, grid, workers))
    df = pd.concat(frames, ignore_index=True)
    by_angle = {a: n for n, (a, _) in DIRECTIONS.items()}
    df["controller"] = df["controller.kind"]
    df["direction"] = df["disturbance.direction_deg"].map(lambda a: by_angle[float(a)])
    df["stiffness"] = df["controller.stiffness"].astype(float)
    # the swept array comes back as its TOML literal "[500.0, 1000.0]": doubled when B_cl1 is above the base's
    df["doubled"] = df["controller.damping"].map(lambda v: float(str(v).strip("[] ").split(",")[0]) > DAMPING[0])
    return df


GRAVITY_VARIANT = "backstepping + G2"
"""The backstepping law with the option gravity_joint2 (controllers/robot2dof/backstepping.py: the joint-2 gravity
that eq. 27 leaves out), run beside the paper's law in the tracking studies."""


def run_tracking(out: Path, workers: int | None, quick: bool):
    """Sections 7.1 and 8.1, both controllers and :data:`GRAVITY_VARIANT`: {task name: (table with rms_* columns,
    the task, the RMS window)}."""
    import pandas as pd

    from controllers.robot2dof.loop import tracking_metrics
    from controllers.robot2dof.references import task_reference

    from .trace_csv import read_csv

    results = {}
    for name in ("wave", "circle"):
        overrides, task = _tracking_overrides(name, quick)
        frames = []
        for tag, extra, grid in (("", {}, {"controller.kind": list(CONTROLLERS)}),
                                 ("_g2", {"controller": {**task, "kind": "backstepping"}},
                                  {"controller.gains.gravity_joint2": [1.0]})):
            df = _run_sweep(out, f"{name}{tag}", {**overrides, **extra}, grid, workers)
            df["controller"] = df["controller.kind"] if not tag else GRAVITY_VARIANT
            frames.append(df)
        df = pd.concat(frames, ignore_index=True)
        rms = [tracking_metrics(read_csv(p), task_reference(task), tuple(overrides["window"])) if s in RAN else {}
               for p, s in zip(df["trace"], df["status"])]
        for key in ("rms_x", "rms_y", "rms_position", "rms_stiffness_pneu1", "rms_stiffness_pneu2"):
            df[key] = [r.get(key, math.nan) for r in rms]
        results[name] = (df, task, overrides["window"])
    return results


# --- the report --------------------------------------------------------------------------------------------------

def table4(df):
    """The Table 4 analogue: one row per (controller, direction, loaded axis, K_cl) with B_cl as set, the paper's
    displacement, stiffness and error beside ours."""
    import pandas as pd

    rows = []
    base = df[~df["doubled"]]
    for (kind, direction), paper in PAPER_TABLE4.items():
        for K, axes in paper.items():
            hit = base[(base["controller"] == kind) & (base["direction"] == direction) & (base["stiffness"] == K)]
            if not len(hit):
                continue  # not run (--quick)
            for axis, (d_mm, K_m) in axes.items():
                ours, disp = hit[f"stiffness_{axis}"].iloc[0], hit[f"displacement_{axis}"].iloc[0] * 1e3
                rows.append({"controller": kind, "load": direction, "axis": axis, "K_cl (N/m)": K,
                             "paper: displacement (mm)": d_mm, "paper: K_clm (N/m)": K_m,
                             "paper: error (%)": 100.0 * (K_m - K) / K, "ours: displacement (mm)": disp,
                             "ours: K_clm (N/m)": ours, "ours: error (%)": 100.0 * (ours - K) / K,
                             "ours vs paper (%)": 100.0 * (ours - K_m) / K_m})
    return pd.DataFrame(rows)


def damping_table(df):
    """Doubling B_cl: per (controller, load, axis, K_cl) the stiffness and settling time with B_cl and 2 B_cl."""
    import pandas as pd

    rows = []
    for (kind, direction, K), g in df.groupby(["controller", "direction", "stiffness"], sort=False):
        one, two = g[~g["doubled"]], g[g["doubled"]]
        if not len(one) or not len(two):
            continue
        for axis in "xy":
            k1, k2 = one[f"stiffness_{axis}"].iloc[0], two[f"stiffness_{axis}"].iloc[0]
            if k1 is None or (isinstance(k1, float) and math.isnan(k1)):
                continue
            s1, s2 = one[f"settling_{axis}"].iloc[0], two[f"settling_{axis}"].iloc[0]
            rows.append({"controller": kind, "load": direction, "axis": axis, "K_cl (N/m)": K,
                         "K_clm, B_cl (N/m)": k1, "K_clm, 2 B_cl (N/m)": k2,
                         "change (%)": 100.0 * (k2 - k1) / k1, "settling, B_cl (s)": s1,
                         "settling, 2 B_cl (s)": s2, "settling ratio": s2 / s1 if s1 else math.nan})
    return pd.DataFrame(rows)


def tracking_table(results):
    import pandas as pd

    rows = []
    for name, (df, _, window) in results.items():
        label = {"wave": "7.1 wave", "circle": "8.1 circle"}[name]
        for _, r in df.iterrows():
            rows.append({"task": label, "controller": r["controller"], "window (s)": f"{window[0]:g}-{window[1]:g}",
                         "RMS x (mm)": 1e3 * r["rms_x"], "RMS y (mm)": 1e3 * r["rms_y"],
                         "RMS position (mm)": 1e3 * r["rms_position"],
                         "RMS K_pneu1 (N/m)": r["rms_stiffness_pneu1"], "RMS K_pneu2 (N/m)": r["rms_stiffness_pneu2"]})
    return pd.DataFrame(rows)


def verdicts(t4, damp, track):
    """The three claims of issue 12 as report_html.Verdict objects, with the numbers they rest on."""
    import numpy as np

    from .report_html import Verdict

    axes = t4[(t4["controller"] == "backstepping") & (t4["load"] != "diagonal")]
    err = axes["ours: error (%)"].to_numpy(float)
    diag = t4[(t4["controller"] == "backstepping") & (t4["load"] == "diagonal")]["ours: error (%)"].to_numpy(float)
    worst = float(np.nanmax(np.abs(err))) if err.size else math.nan
    v1 = Verdict("(1) The backstepping controller achieves the designed Cartesian stiffness within a few % along "
                 f"the axes (here: within {100 * AXIS_TOLERANCE:g} %).",
                 None if not err.size or np.isnan(err).any() else bool(worst <= 100 * AXIS_TOLERANCE),
                 f"Loads up and left, K_cl = {'/'.join(f'{k:g}' for k in sorted(set(axes['K_cl (N/m)'])))} N/m: errors {', '.join(f'{e:+.2f}' for e in err)} % "
                 f"(worst {worst:.2f} %; the paper's worst 1.01 %). On the diagonal load, which is not along an "
                 f"axis, {', '.join(f'{e:+.1f}' for e in diag)} % (paper: -9.3 to +1.6 %).")
    change = damp["change (%)"].to_numpy(float)
    ratio = damp["settling ratio"].to_numpy(float)
    unchanged = bool(np.nanmax(np.abs(change)) < 100 * STIFFNESS_UNCHANGED) if change.size else None
    slower = bool(np.nanmin(ratio) > 1.0) if ratio.size and not np.isnan(ratio).all() else None
    holds2 = None if unchanged is None or slower is None or np.isnan(ratio).any() else (unchanged and slower)
    shorter = damp[damp["settling ratio"] <= 1.0]
    exceptions = "; ".join(f"{r['controller']} {r['load']} {r['axis']} at {r['K_cl (N/m)']:g} N/m: "
                           f"{r['settling, B_cl (s)']:.2f} -> {r['settling, 2 B_cl (s)']:.2f} s"
                           for _, r in shorter.iterrows())
    v2 = Verdict(f"(2) Doubling B_cl leaves K_cl unchanged (< {100 * STIFFNESS_UNCHANGED:g} %) and lengthens the "
                 "settling.", holds2,
                 f"Over {len(damp)} loaded axes (both controllers, three loads, K_cl as in Table 4): stiffness changes "
                 f"{np.nanmin(change):+.2f} to {np.nanmax(change):+.2f} % (unchanged: "
                 f"{'yes' if unchanged else 'no'}); settling time into the 5 % band {np.nanmin(ratio):.2f} to "
                 f"{np.nanmax(ratio):.2f} times as long with 2 B_cl, longer in {int((ratio > 1.0).sum())} of "
                 f"{len(ratio)}"
                 + ("" if not np.isnan(ratio).any() else " (some case did not settle)")
                 + (f". Shorter: {exceptions} — with B_cl the backstepping's fast joint pole B_cl/m (250 1/s on "
                    "cylinder 2) is above its force loop (C3 = 150 1/s), presumably why the displacement overshoots the 5 % "
                    "band and returns (figure, left load); with 2 B_cl it does not overshoot" if len(shorter) else "") + ".")
    parts, better = [], []
    for task, g in track.groupby("task", sort=False):
        row = {kind: g[g["controller"] == kind] for kind in CONTROLLERS}
        if all(len(r) for r in row.values()):
            bs, imp = (row[k][["RMS position (mm)", "RMS x (mm)", "RMS y (mm)"]].to_numpy(float)[0]
                       for k in CONTROLLERS)
            better.append(None if np.isnan(bs[0]) or np.isnan(imp[0]) else bool(bs[0] < imp[0]))
            parts.append(f"{task}: RMS position error {bs[0]:.2f} mm (x {bs[1]:.2f}, y {bs[2]:.2f}) with "
                         f"backstepping vs {imp[0]:.2f} mm (x {imp[1]:.2f}, y {imp[2]:.2f}) with impedance")
    holds3 = None if not better or None in better else all(better)
    g2 = track[track["controller"] == GRAVITY_VARIANT]
    note = "; ".join(f"{r['task']}: {r['RMS position (mm)']:.2f} mm (x {r['RMS x (mm)']:.2f}, y {r['RMS y (mm)']:.2f})"
                     for _, r in g2.iterrows())
    v3 = Verdict("(3) The backstepping controller tracks better than the linear impedance controller.", holds3,
                 "; ".join(parts) + ". The paper's control model of cylinder 2 (eq. 27) has no gravity, but "
                 "gravity loads joint 2 on this linkage (-1.95 N at (0.3, -0.03) m), so its law holds x off by "
                 f"G2/K_cl; with that term added (option gravity_joint2) the backstepping's RMS is {note}.")
    return [v1, v2, v3]


def _plots(out: Path, dist, results) -> dict[str, Path]:
    """The report's figures (PNG in ``out``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from controllers.robot2dof.references import task_reference

    from .trace_csv import read_csv

    figs = {}
    # Fig. 9(b) analogue: the displacement under the upward (y) and the leftward (x) load
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    for row, (direction, axis) in enumerate((("up", "y"), ("left", "x"))):
        for ax, kind in zip(axes[row], CONTROLLERS):
            sel = dist[(dist["controller"] == kind) & (dist["direction"] == direction)]
            for _, r in sel.iterrows():
                tr = read_csv(r["trace"])
                y = tr[f"plant.{axis}_c"].to_numpy()
                ax.plot(tr.index, 1e3 * (y - y[tr.index < 1.0][-1]), ls="--" if r["doubled"] else "-",
                        label=f"K_cl {r['stiffness']:g} N/m, {'2 B_cl' if r['doubled'] else 'B_cl'}")
            ax.set_title(f"{kind}: 50 N {direction} from t = 1 s")
            ax.set_ylabel(f"displacement {axis}_c (mm)")
            ax.set_xlim(0.8, 4.0)
            ax.grid(alpha=0.3)
        axes[row, 1].legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    fig.tight_layout()
    figs["disturbance"] = out / "disturbance.png"
    fig.savefig(figs["disturbance"], dpi=110)
    plt.close(fig)

    for name, (df, task, window) in results.items():
        ref = task_reference(task)
        fig, axes = plt.subplots(2, 2, figsize=(11, 7))
        peak = 0.1  # mm, the error axis: 1.5 times the largest error in the RMS window (the start is off-scale)
        for _, r in df.iterrows():
            if r["status"] not in RAN:
                continue
            tr = read_csv(r["trace"])
            t = tr.index.to_numpy()
            values = [ref.values(float(x)) for x in t]
            xr, yr = [v[0] for v in values], [v[1] for v in values]
            k1r, k2r = [v[8] for v in values], [v[9] for v in values]
            kind = r["controller"]
            inside = (t >= window[0]) & (t <= window[1])
            peak = max(peak, 1e3 * float(np.max(np.hypot(tr["plant.x_c"] - xr, tr["plant.y_c"] - yr)[inside])))
            axes[0, 0].plot(tr["plant.x_c"], tr["plant.y_c"], label=kind)
            axes[0, 1].plot(t, 1e3 * (tr["plant.x_c"] - xr), label=f"x, {kind}")
            axes[0, 1].plot(t, 1e3 * (tr["plant.y_c"] - yr), label=f"y, {kind}")
            axes[1, 0].plot(t, tr["ctrl.K_pneu1"], label=f"K_pneu1, {kind}")
            axes[1, 0].plot(t, tr["ctrl.K_pneu2"], label=f"K_pneu2, {kind}")
        axes[0, 0].plot(xr, yr, "k--", lw=0.8, label="reference")
        axes[1, 0].plot(t, k1r, "k--", lw=0.8, label="references")
        axes[1, 0].plot(t, k2r, "k--", lw=0.8)
        axes[0, 0].set(xlabel="x_c (m)", ylabel="y_c (m)", title="end effector in the plane")
        axes[0, 1].set(xlabel="time (s)", ylabel="position error (mm)", title="position errors (window scale)",
                       ylim=(-1.5 * peak, 1.5 * peak))
        axes[1, 0].set(xlabel="time (s)", ylabel="N/m", title="pneumatic stiffness")
        for ax in (axes[0, 1], axes[1, 0]):
            ax.axvspan(window[0], window[1], color="0.9", zorder=0)
        axes[1, 1].axis("off")
        axes[1, 1].text(0.0, 0.5, "grey: the RMS window\n" + "\n".join(
            f"{r['controller']}: RMS position {1e3 * r['rms_position']:.2f} mm" for _, r in df.iterrows()),
            va="center")
        for ax in axes.flat[:3]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        fig.tight_layout()
        figs[name] = out / f"tracking_{name}.png"
        fig.savefig(figs[name], dpi=110)
        plt.close(fig)
    return figs


def report(out: Path, dist, results, elapsed: float):
    """DIR/report.html."""
    from .report_html import Report, Section, write_report

    t4, damp, track = table4(dist), damping_table(dist), tracking_table(results)
    for name, table in (("table4", t4), ("damping", damp), ("tracking", track)):
        table.to_csv(out / f"{name}.csv", index=False)
    figs = _plots(out, dist, results)
    frames = [dist, *(d for d, _, _ in results.values())]
    failed = [f"{r['case']} ({r['error']})" for f in frames for _, r in f.iterrows() if r["status"] not in RAN]
    flagged = [f"{r['case']} ({r['flags']})" for f in frames for _, r in f.iterrows() if r["status"] == "flagged"]
    verdict = verdicts(t4, damp, track)
    sections = [
        Section("Verdicts", paragraphs=[f"{len(dist)} disturbance cases and {len(track)} tracking runs on the "
                                        f"robot2dof FMU (1 kHz controllers) in {elapsed:.0f} s."
                                        + (f" Failed: {'; '.join(failed)}." if failed else "")
                                        + (f" Flagged: {'; '.join(flagged)}." if flagged else "")],
                verdicts=verdict),
        Section("Section 7.2: closed-loop stiffness (Table 4)",
                paragraphs=["Constant reference (0.35, -0.005) m, K_pneu = (6000, 3000) N/m, B_cl = (250, 500) N s/m; "
                            "one load from rest at 1 s, held 5 s; stiffness = force / steady displacement (mean of "
                            "the last second minus the mean of the half second before the load). The paper's "
                            "diagonal load is (-50, +50) N (ERRATA)."],
                tables=[("Table 4 analogue: the paper's numbers beside ours", t4)],
                figures=[("Displacement under the 50 N loads up and left (Fig. 9(b) analogue); dashed: B_cl doubled",
                          figs["disturbance"].name)], float_format="{:.4g}"),
        Section("Doubling the closed-loop damping",
                tables=[("Stiffness and settling time (5 % band) with B_cl and 2 B_cl", damp)]),
        Section("Sections 7.1 and 8.1: tracking",
                paragraphs=["7.1: x_cd = 0.3 + 0.004 t, y_cd = -0.03 + 0.025 sin(500 x_cd), K_cl = 2000 N/m, "
                            "B_cl = (300, 400) N s/m, random smoothed pneumatic stiffness steps (seed "
                            f"{WAVE_SEED}), from (0.281, -0.010) m with the chambers at 1 bar. 8.1: the "
                            "experiment's circle (40 mm, 6 s, K_cl = 3000 N/m, B_cl = 300 N s/m) simulated about "
                            f"{CIRCLE_CENTRE} m, because its printed centre (0.45, 0.025) m is beyond cylinder 2's "
                            "stroke in the simulation model. 'backstepping + G2': the paper's law with the "
                            "linkage's gravity on joint 2 added to F*_pneu2 (option gravity_joint2), which eq. 27 "
                            "leaves out; it is not part of the verdict on the paper's law."],
                tables=[("RMS tracking errors over the window", track)],
                figures=[("Section 7.1 tracking", figs["wave"].name), ("Section 8.1 circle", figs["circle"].name)]),
    ]
    return write_report(Report("Herzig et al. (2018): 2-DOF pneumatic robot, backstepping vs impedance",
                               sections, subtitle="python -m cosim study herzig"), out / "report.html"), verdict


def run_study(out: str | Path, workers: int | None = None, quick: bool = False):
    """Run every case and write ``out/report.html``; returns (report path, verdicts). ``quick``: K_cl = 1500 N/m
    only and shorter tracking runs (the report's test)."""
    import time

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    print("section 7.2: disturbance cases", file=sys.stderr)
    dist = run_disturbance(out, workers, STIFFNESSES[:1] if quick else STIFFNESSES)
    print("sections 7.1, 8.1: tracking", file=sys.stderr)
    results = run_tracking(out, workers, quick)
    return report(out, dist, results, time.perf_counter() - start)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="result directory (report.html, tables, one directory per case)")
    p.add_argument("--workers", type=int, default=None, help="parallel cases (default: the CPUs)")
    p.add_argument("--quick", action="store_true", help="K_cl = 1500 N/m only, shorter tracking runs")


def main(args) -> int:
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers = {args.workers} must be >= 1")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"--out = {args.out} is a file; the study writes a directory")
    page, verdict = run_study(args.out, args.workers, args.quick)
    for v in verdict:
        print(f"{v.label.upper():>14}: {v.claim}\n{'':>16}{v.evidence}")
    print(f"wrote {page}", file=sys.stderr)
    return 0
