"""Fair tuning: ``python -m cosim tune SCENARIO --out DIR`` and :func:`tune` -- one stated rule, the same for every
controller of the plant, searched with scipy.optimize and evaluated in parallel through the sweep engine.

**The rule** (:data:`RULE`, written out with every result).  For each controller and plant configuration (the
scenario's plant at each line length asked for), minimise

    J = MSE_F(step 5 -> 20 N) + MSE_F(2 Hz sine 5 + 15 sin N, whole periods)                     (N^2)

subject to, on those two runs: step overshoot <= 20 %, 2 % settling <= 0.6 s, no sustained oscillation (the sweep's
``oscillation`` flag: a component above max(5 Hz, 5 f_ref) larger than 2 % of the reference span in the last half
of the window), the command saturated < 5 % of the time (``saturation_fraction``), the 2 Hz amplitude ratio within
0.9-1.1 and its phase lag <= 30 degrees: the targets of issue 8.  The search minimises the penalised objective
``J + penalty * sum(normalised violations)`` (a violation of 20 % overshoot by 2 points is 0.1); a case that fails
counts as infeasible with the largest penalty.  The chosen point is the feasible evaluation with the lowest J, or,
when none is feasible, the one with the smallest violation (reported as infeasible).

**The search space** is the same for both controllers: the analytic rule of :mod:`controllers.tuning` with four of
its entries free: ``pole_scale`` (the force pole a, times), ``pole_ratio`` (the second force pole at r a: both
design models get the closed loop (p + a)(p + r a)) and ``volume_scale`` (the option both controllers have).  Every other gain follows from the rule as before (the MSS inner loop from the line, the
filters, the preview).

**The search**: :func:`scipy.optimize.differential_evolution` with a fixed ``seed`` (reproducible: the
simulations are deterministic), Latin-hypercube start with the analytic rule (every parameter at its rule value)
as one member, ``updating="deferred"`` so that a whole generation is one sweep (:func:`cosim.sweep.run_sweep`
into ``DIR/runs``, resumable: a rerun reuses every case already simulated), no gradient polish.

**Output** ``DIR/tuned.toml`` (:func:`load_tuned` reads it): the rule, the search settings, every evaluation and,
per controller and line length, the chosen parameters, their metrics and the full gain set; and one scenario per
configuration, ``DIR/scenarios/<kind>_<length>m.toml``, the given scenario with that line length and the chosen
``[controller.gains]`` (``python -m cosim run DIR/scenarios/mss_10m.toml --out ...`` runs it).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

import numpy as np

from .result_dir import ResultDir
from .scenario import Scenario, load_scenario
from .toml_writer import dumps_toml

__all__ = ["RULE", "SEARCH", "PARAMETERS", "Evaluation", "Tuned", "tune", "load_tuned", "tuned_gains",
           "gains_for", "judge", "main"]

RULE: dict[str, Any] = {
    "objective": "mse_force(step) + mse_force_whole_periods(2 Hz sine), N^2",
    "step": {"initial": 5.0, "final": 20.0, "time": 1.0, "duration": 3.0, "window": [1.0, 3.0]},
    "sine": {"offset": 5.0, "amplitude": 15.0, "frequency_hz": 2.0, "duration": 3.0, "window": [1.5, 3.0]},
    "max_overshoot_percent": 20.0,
    "max_settling_time_s": 0.6,
    "max_saturation_fraction": 0.05,
    "tracking_gain_range": [0.9, 1.1],
    "max_phase_lag_deg": 30.0,
    "no_oscillation": True,
    "penalty_N2": 100.0,
}
"""The tuning rule (module docstring); the step and the sine are the runs it is judged on (N, s): the step's window
is 2 s so that its last half holds the 5 periods of the 5 Hz cut-off the oscillation metric needs; the sine's 3
periods start once the start-up transient is over (1.5 s)."""

PARAMETERS: dict[str, tuple[float, float]] = {
    "pole_scale": (0.5, 2.5),
    "pole_ratio": (0.25, 4.0),
    "volume_scale": (0.6, 1.2),
}
"""The free entries of controllers.tuning.TUNING_RULE and their bounds (the same for every controller).  The
bounds: the force pole from half to 2.5 times the analytic one (the line-mode margin of item 2 of the rule is a
factor 6, so 2.5 a still leaves 2.4); the second pole from 4 times slower to 4 times faster; the volume term's
scale (the 2 Hz amplitude ratio is most sensitive to it, controllers.tuning item 8) around its rule value 0.95 by
-35..+25 %.  feedforward_scale stays at the rule's 0.9: a fourth dimension doubles the search (measured cost:
about 1.5 s of CPU per simulated second on the default line, so one evaluation is ~8 CPU-s)."""

SEARCH: dict[str, Any] = {"method": "scipy.optimize.differential_evolution", "seed": 0, "popsize": 2,
                          "maxiter": 1, "init": "latinhypercube", "mutation": [0.5, 1.0], "recombination": 0.7,
                          "updating": "deferred", "polish": False}
"""The search settings: population popsize x 3 parameters = 6 per generation, the start and 1 generation: 12
evaluations (24 runs, 72 simulated seconds) per configuration, so that 8 configurations (2 controllers x 4 lengths)
take about 1000 s of CPU on the default line, the 10 min of issue 8 on 2 cores."""

CASE_TIMEOUT_S = 600.0
"""Per-case wall-time limit of the tuning runs (s): a 3 s case is hanging after 10 min even on a shared machine
(the sweep's default, 60 s + 10 s per simulated second, killed healthy cases at a load of 9 on 2 cores)."""


@dataclass
class Evaluation:
    parameters: dict[str, float]
    objective: float  # J, N^2 (nan: a run failed)
    violation: float  # sum of normalised violations (0: feasible)
    metrics: dict[str, Any]

    @property
    def feasible(self) -> bool:
        return self.violation == 0.0 and math.isfinite(self.objective)

    @property
    def penalised(self) -> float:
        j = self.objective if math.isfinite(self.objective) else 1e3
        return j + RULE["penalty_N2"] * self.violation


@dataclass
class Tuned:
    """One configuration's result: the chosen evaluation and the gains it gives."""

    kind: str
    line_length: float
    chosen: Evaluation
    gains: dict[str, float]
    evaluations: list[Evaluation] = field(default_factory=list)


def _num(v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return math.nan
    return x


def judge(step: Mapping[str, Any], sine: Mapping[str, Any], rule: Mapping[str, Any] = RULE) -> tuple[float, float, dict]:
    """(J, violation, metrics) of one evaluation from its two runs' result rows (the sweep table's columns)."""
    m = {"step_mse_force": _num(step.get("mse_force")), "sine_mse_force": _num(sine.get("mse_force_whole_periods")),
         "overshoot_percent": _num(step.get("overshoot_percent")), "settling_time_s": _num(step.get("settling_time")),
         "saturation_fraction": max(_num(step.get("saturation_fraction")), _num(sine.get("saturation_fraction"))),
         "tracking_gain": _num(sine.get("tracking_gain")), "phase_lag_deg": -_num(sine.get("tracking_phase_deg")),
         "flags": ";".join(str(f) for f in (step.get("flags"), sine.get("flags")) if isinstance(f, str) and f),
         "status": f"{step.get('status')}/{sine.get('status')}"}
    if "failed" in m["status"]:
        return math.nan, 10.0, m
    lo, hi = rule["tracking_gain_range"]
    parts = [
        (m["overshoot_percent"] - rule["max_overshoot_percent"]) / rule["max_overshoot_percent"],
        (m["settling_time_s"] - rule["max_settling_time_s"]) / rule["max_settling_time_s"],
        (m["saturation_fraction"] - rule["max_saturation_fraction"]) / rule["max_saturation_fraction"],
        (lo - m["tracking_gain"]) / (hi - lo), (m["tracking_gain"] - hi) / (hi - lo),
        (m["phase_lag_deg"] - rule["max_phase_lag_deg"]) / rule["max_phase_lag_deg"],
    ]
    # a metric that could not be computed (a step that never settles: NaN) counts as one unit of violation
    violation = sum(1.0 if not math.isfinite(p) else max(0.0, p) for p in parts)
    if rule["no_oscillation"] and "oscillation" in m["flags"]:
        violation += 1.0
    return m["step_mse_force"] + m["sine_mse_force"], float(violation), m


def gains_for(kind: str, plant: Mapping[str, Any], parameters: Mapping[str, float], sample_time: float) -> dict:
    """The full gain set of ``kind`` for the search point ``parameters`` (controllers.tuning with those entries)."""
    from controllers.tuning import tuning_report

    return dict(tuning_report(plant, sample_time, rule=dict(parameters))[kind])


def _controller_plant(scenario_path: Path, line_length: float) -> dict:
    """The plant data the controller's tuning rule sees at ``line_length`` (as cosim.loop hands it over)."""
    return load_scenario(scenario_path, [f"line_length={line_length!r}"]).controller_plant_dict()


def _reference_cases(rule: Mapping[str, Any]) -> dict[str, dict]:
    s, w = rule["step"], rule["sine"]
    return {
        "step": {"reference": {"type": "step", "initial": s["initial"], "final": s["final"], "time": s["time"]},
                 "duration": s["duration"], "window": list(s["window"])},
        "sine": {"reference": {"type": "sine", "offset": w["offset"], "amplitude": w["amplitude"],
                               "frequency_hz": w["frequency_hz"]},
                 "duration": w["duration"], "window": list(w["window"])},
    }


class _Evaluator:
    """The map-like ``workers`` of differential_evolution: one sweep per generation of search points."""

    def __init__(self, scenario_path: Path, sc: Scenario, kind: str, line_length: float, runs: Path,
                 workers: int | None, rule: Mapping[str, Any], log):
        self.path, self.sc, self.kind, self.line_length = scenario_path, sc, kind, line_length
        self.runs, self.workers, self.rule, self.log = runs, workers, rule, log
        self.plant = _controller_plant(scenario_path, line_length)
        self.evaluations: list[Evaluation] = []
        self.generation = 0

    def points(self, xs: Sequence[np.ndarray]) -> list[dict[str, float]]:
        return [{k: float(v) for k, v in zip(PARAMETERS, x)} for x in xs]

    def __call__(self, func, xs):
        from .sweep import run_sweep
        from .sweep_file import sweep_from_dict

        xs = list(xs)
        points = self.points(xs)
        refs = _reference_cases(self.rule)
        cases = []
        for p in points:
            gains = gains_for(self.kind, self.plant, p, self.sc.step)
            for name, ref in refs.items():
                cases.append({"controller.kind": self.kind, "line_length": self.line_length,
                              "controller.gains": gains, **ref})
        sweep = sweep_from_dict({"base": str(self.path), "cases": cases}, source=f"tune {self.kind} "
                                f"{self.line_length:g} m generation {self.generation}")
        t0 = time.monotonic()
        df = run_sweep(sweep, self.runs, workers=self.workers, progress=False, stream=sys.stderr,
                       timeout_s=CASE_TIMEOUT_S)
        rows = df.to_dict("records")
        out = []
        for i, p in enumerate(points):
            j, v, m = judge(rows[2 * i], rows[2 * i + 1], self.rule)
            ev = Evaluation(p, j, v, m)
            self.evaluations.append(ev)
            out.append(ev.penalised)
        best = min(self.evaluations, key=lambda e: e.penalised)
        self.log(f"tune {self.kind} {self.line_length:g} m: generation {self.generation}, {len(points)} points in "
                 f"{time.monotonic() - t0:.1f} s; best so far J = {best.objective:.3g} N^2, violation "
                 f"{best.violation:.3g}")
        self.generation += 1
        return out


def _choose(evaluations: Sequence[Evaluation]) -> Evaluation:
    feasible = [e for e in evaluations if e.feasible]
    if feasible:
        return min(feasible, key=lambda e: e.objective)
    return min(evaluations, key=lambda e: (e.violation, e.penalised))


def tune(scenario: str | Path, out: str | Path, *, line_lengths: Sequence[float] | None = None,
         kinds: Sequence[str] | None = None, workers: int | None = None, seed: int = SEARCH["seed"],
         popsize: int = SEARCH["popsize"], maxiter: int = SEARCH["maxiter"], log=None) -> list[Tuned]:
    """Tune every controller ``kinds`` (default: every one registered for the scenario's plant) at every
    ``line_lengths`` (m, default: the scenario's) by :data:`RULE`; write ``out/tuned.toml`` and
    ``out/scenarios/*.toml``; return the results.  The simulations go to ``out/runs`` (resumable)."""
    from scipy.optimize import differential_evolution

    from .registry import kinds as registered

    log = log or (lambda text: print(text, file=sys.stderr))
    path = Path(scenario)
    sc = load_scenario(path)
    kinds = list(kinds or registered(sc.plant_name))
    if line_lengths is None:
        from controllers.common import plant_from_dict

        line_lengths = [plant_from_dict(sc.controller_plant_dict())["line_a_length"]]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    search = dict(SEARCH, seed=int(seed), popsize=int(popsize), maxiter=int(maxiter))
    results = []
    rule_values = {k: _rule_value(k) for k in PARAMETERS}
    for kind in kinds:
        for length in line_lengths:
            ev = _Evaluator(path, sc, kind, float(length), out / "runs", workers, RULE, log)
            x0 = np.array([rule_values[k] for k in PARAMETERS])
            differential_evolution(lambda x: 0.0, list(PARAMETERS.values()), seed=search["seed"],
                                   popsize=search["popsize"], maxiter=search["maxiter"], init=search["init"],
                                   mutation=tuple(search["mutation"]), recombination=search["recombination"],
                                   updating=search["updating"], polish=search["polish"], workers=ev, x0=x0, tol=0)
            chosen = _choose(ev.evaluations)
            results.append(Tuned(kind, float(length), chosen, gains_for(kind, ev.plant, chosen.parameters, sc.step),
                                 ev.evaluations))
            log(f"tune {kind} {length:g} m: chose {_fmt(chosen.parameters)}: J = {chosen.objective:.3g} N^2, "
                f"{'feasible' if chosen.feasible else f'INFEASIBLE (violation {chosen.violation:.3g})'}")
    command = (f"python -m cosim tune {_relative(path)} --line-lengths {','.join(f'{x:g}' for x in line_lengths)} "
               f"--kinds {','.join(kinds)} --seed {search['seed']} --popsize {search['popsize']} "
               f"--maxiter {search['maxiter']}")
    _write(out, path, sc, dict(search, command=command), results)
    return results


def _rule_value(name: str) -> float:
    from controllers.tuning import TUNING_RULE

    return float(TUNING_RULE[name])


def _fmt(p: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:.4g}" for k, v in p.items())


def _write(out: Path, scenario_path: Path, sc: Scenario, search: Mapping[str, Any], results: Sequence[Tuned]) -> None:
    tuned: dict[str, dict] = {}
    evaluations: dict[str, dict] = {}
    for r in results:
        key = f"{r.line_length:g}"
        tuned.setdefault(r.kind, {})[key] = {
            "line_length": r.line_length, "feasible": r.chosen.feasible, "objective": r.chosen.objective,
            "violation": r.chosen.violation, "parameters": r.chosen.parameters, "metrics": r.chosen.metrics,
            "gains": r.gains}
        evaluations.setdefault(r.kind, {})[key] = {
            "points": [[e.parameters[k] for k in PARAMETERS] for e in r.evaluations],
            "objective": [e.objective for e in r.evaluations], "violation": [e.violation for e in r.evaluations]}
    doc = {
        "about": ("Gains chosen by the tuning rule of cosim.tune (python -m cosim tune). [rule]: the objective and "
                  "the constraints; [search]: the optimizer, its parameters' bounds and start; [tuned.KIND.LENGTH]: "
                  "the chosen search point, its metrics and the full gain set ([tuned.KIND.LENGTH.gains], as "
                  "[controller.gains] of a scenario); [evaluations.KIND.LENGTH]: every point evaluated (columns "
                  "as search.parameters), its objective J (N^2) and violation."),
        "scenario": _relative(scenario_path),
        "rule": RULE,
        "search": dict(search, parameters={k: list(b) for k, b in PARAMETERS.items()},
                       start={k: _rule_value(k) for k in PARAMETERS}),
        "tuned": tuned,
        "evaluations": evaluations,
    }
    with ResultDir(out / "scenarios") as rd:
        for r in results:
            d = sc.to_dict()
            d["name"] = f"{sc.name}_{r.kind}_{r.line_length:g}m"
            d["description"] = (f"{sc.description} -- {r.kind} with the gains chosen by the tuning rule at "
                                f"{r.line_length:g} m (cosim.tune)")
            params = d.setdefault("plant", {}).setdefault("parameters", {})
            for k in ("line_a_length", "line_b_length", "line_length"):
                params.pop(k, None)
            params["line_length"] = r.line_length
            d["controller"] = {"kind": r.kind, "gains": r.gains}
            (rd.staging / f"{r.kind}_{r.line_length:g}m.toml").write_text(dumps_toml(d))
        rd.commit()
    tmp = out / "tuned.toml.part"
    tmp.write_text(dumps_toml(doc))
    tmp.replace(out / "tuned.toml")


def load_tuned(path: str | Path) -> dict:
    """``tuned.toml`` as written by :func:`tune` (a dict); ValueError naming the file when it is not one."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"{path}: cannot read the tuned gains: {e}") from None
    if not isinstance(doc.get("tuned"), dict) or "rule" not in doc:
        raise ValueError(f"{path}: not a tuned-gains file of cosim.tune (no [rule] and [tuned])")
    return doc


def tuned_gains(doc: Mapping[str, Any]) -> dict[tuple[str, float], dict]:
    """{(kind, line_length): gains} of a :func:`load_tuned` document."""
    return {(kind, float(t["line_length"])): dict(t["gains"]) for kind, by_length in doc["tuned"].items()
            for t in by_length.values()}


def main(args) -> int:
    """``python -m cosim tune`` (argparse namespace: scenario, out, line_lengths, kinds, workers, seed, popsize,
    maxiter)."""
    from .result_dir import OutputError, check_output_path

    try:
        check_output_path(args.out)
    except OutputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    results = tune(args.scenario, args.out, line_lengths=args.line_lengths, kinds=args.kinds, workers=args.workers,
                   seed=args.seed, popsize=args.popsize, maxiter=args.maxiter)
    for r in results:
        m = r.chosen.metrics
        print(f"{r.kind:4s} {r.line_length:5g} m  {'ok        ' if r.chosen.feasible else 'INFEASIBLE'}  "
              f"J = {r.chosen.objective:7.3g} N^2  overshoot {m['overshoot_percent']:5.1f} %  settling "
              f"{m['settling_time_s']:.3g} s  2 Hz ratio {m['tracking_gain']:.3f}  lag {m['phase_lag_deg']:.1f} deg  "
              f"({_fmt(r.chosen.parameters)})")
    print(f"wrote {args.out}/tuned.toml and {args.out}/scenarios/ in {time.monotonic() - t0:.0f} s", file=sys.stderr)
    return 0 if all(r.chosen.feasible for r in results) else 1


def _relative(path: Path) -> str:
    from .schema import REPO

    try:
        return str(Path(path).resolve().relative_to(REPO))
    except ValueError:
        return str(path)
