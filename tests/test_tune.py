"""The tuning command (cosim.tune): the rule's judgement of a run, the seeded search, what it writes.

The search tests replace the sweep engine by a stand-in whose metrics are a known function of the gains (the real
simulations are covered by the sweep's own tests and by tests/test_study.py); so they check the search itself:
same seed, same evaluations; the chosen point respects every constraint of the rule; the gains written are those of
the chosen point; the written scenario runs with them.
"""

from __future__ import annotations

import math

import pandas as pd
import pytest

from controllers.tuning import tuning_report
from cosim import tune as tune_mod
from cosim.scenario import REPO, load_scenario
from cosim.tune import PARAMETERS, RULE, gains_for, judge, load_tuned, tune, tuned_gains

BASE = REPO / "scenarios" / "turkseven_mss.toml"
GOOD_STEP = {"status": "ok", "flags": "", "mse_force": 3.0, "overshoot_percent": 5.0, "settling_time": 0.5,
             "saturation_fraction": 0.0}
GOOD_SINE = {"status": "ok", "flags": "", "mse_force_whole_periods": 1.0, "tracking_gain": 1.0,
             "tracking_phase_deg": -10.0, "saturation_fraction": 0.01}


def test_judge_feasible_run():
    j, v, m = judge(GOOD_STEP, GOOD_SINE)
    assert j == 4.0 and v == 0.0 and m["phase_lag_deg"] == 10.0


@pytest.mark.parametrize("step,sine,expected", [
    ({"overshoot_percent": 30.0}, {}, 0.5),  # 10 points over 20 %
    ({"settling_time": 0.9}, {}, 0.5),  # 0.3 s over 0.6 s
    ({"settling_time": math.nan}, {}, 1.0),  # never settles
    ({}, {"tracking_gain": 1.2}, 0.5),  # 0.1 over 1.1, per 0.2 of band
    ({}, {"tracking_gain": 0.8}, 0.5),
    ({}, {"tracking_phase_deg": -45.0}, 0.5),
    ({}, {"saturation_fraction": 0.1}, 1.0),
    ({"flags": "oscillation"}, {}, 1.0),
])
def test_judge_counts_each_violation(step, sine, expected):
    _, v, _ = judge({**GOOD_STEP, **step}, {**GOOD_SINE, **sine})
    assert v == pytest.approx(expected)


def test_judge_failed_run_is_infeasible():
    j, v, _ = judge({**GOOD_STEP, "status": "failed"}, GOOD_SINE)
    assert math.isnan(j) and v > 0


def test_gains_for_is_the_rule_with_the_search_entries():
    plant = {"line_length": 10.0}
    g = gains_for("mss", plant, {"pole_scale": 1.5, "pole_ratio": 2.0, "volume_scale": 0.8}, 1e-3)
    base = tuning_report(plant, 1e-3)
    a = base["a"] * 1.5
    assert g["kp1"] == pytest.approx(3 * a) and g["ki1"] == pytest.approx(2 * a * a)
    assert g["volume_scale"] == 0.8 and g["kp2"] == base["mss"]["kp2"]
    s = gains_for("smc", plant, {"pole_scale": 1.5, "pole_ratio": 2.0, "volume_scale": 0.8}, 1e-3)
    assert s["lambda"] == pytest.approx(a) and s["k"] == pytest.approx(2 * a * s["phi"])


def _fake_sweep(calls):
    """run_sweep's stand-in: a step and a sine per point whose metrics depend on the gains: overshoot grows with
    the force pole, the 2 Hz ratio with volume_scale; J is smallest at a fast pole (so the constraint binds)."""
    def run_sweep(sweep, out, **kw):
        calls.append(len(sweep.cases))
        rows = []
        for case in sweep.cases:
            o = dict(case.overrides)
            lam = o.get("controller.gains.lambda", o.get("controller.gains.kp1", 0.0) / 2)
            vol = o["controller.gains.volume_scale"]
            if o["reference.type"] == "step":
                rows.append({"status": "ok", "flags": "", "mse_force": 40.0 / lam, "overshoot_percent": 2.0 * lam,
                             "settling_time": 3.0 / lam, "saturation_fraction": 0.0})
            else:
                rows.append({"status": "ok", "flags": "", "mse_force_whole_periods": 1.0, "tracking_gain": vol + 0.1,
                             "tracking_phase_deg": -5.0, "saturation_fraction": 0.0})
        return pd.DataFrame(rows)
    return run_sweep


def _tune(tmp_path, monkeypatch, name, seed=0):
    calls = []
    monkeypatch.setattr("cosim.sweep.run_sweep", _fake_sweep(calls))
    results = tune(BASE, tmp_path / name, line_lengths=[10.0], kinds=["smc", "mss"], seed=seed, log=lambda s: None)
    return results, calls


def test_search_is_reproducible_and_parallel_by_generation(tmp_path, monkeypatch):
    first, calls = _tune(tmp_path, monkeypatch, "a")
    again, _ = _tune(tmp_path, monkeypatch, "b")
    other, _ = _tune(tmp_path, monkeypatch, "c", seed=1)
    points = lambda rs: [[e.parameters for e in r.evaluations] for r in rs]  # noqa: E731
    assert points(first) == points(again)
    assert points(first) != points(other)
    # one sweep per generation: the start and maxiter generations of popsize x dimensions points, 2 runs each
    population = tune_mod.SEARCH["popsize"] * len(PARAMETERS)
    assert calls == [2 * population] * (tune_mod.SEARCH["maxiter"] + 1) * 2
    # the analytic rule is evaluated (the start's first member)
    assert first[0].evaluations[0].parameters == {k: tune_mod._rule_value(k) for k in PARAMETERS}
    assert (tmp_path / "a" / "tuned.toml").read_text() == (tmp_path / "b" / "tuned.toml").read_text()


def test_chosen_gains_respect_the_rule(tmp_path, monkeypatch):
    results, _ = _tune(tmp_path, monkeypatch, "a")
    for r in results:
        lo, hi = RULE["tracking_gain_range"]
        m = r.chosen.metrics
        assert r.chosen.feasible
        assert m["overshoot_percent"] <= RULE["max_overshoot_percent"]
        assert m["settling_time_s"] <= RULE["max_settling_time_s"]
        assert lo <= m["tracking_gain"] <= hi
        # the best feasible point: no feasible evaluation has a lower objective
        assert r.chosen.objective == min(e.objective for e in r.evaluations if e.feasible)
        for k, (low, high) in PARAMETERS.items():
            assert low <= r.chosen.parameters[k] <= high
        assert r.gains == gains_for(r.kind, {**load_scenario(BASE).controller_plant_dict(), "line_length": 10.0},
                                    r.chosen.parameters, 1e-3)


def test_tuned_file_and_scenarios_are_loadable(tmp_path, monkeypatch):
    results, _ = _tune(tmp_path, monkeypatch, "a")
    doc = load_tuned(tmp_path / "a" / "tuned.toml")
    assert doc["rule"]["max_overshoot_percent"] == RULE["max_overshoot_percent"]
    assert set(doc["search"]["parameters"]) == set(PARAMETERS)
    gains = tuned_gains(doc)
    for r in results:
        assert gains[(r.kind, 10.0)] == pytest.approx(r.gains)
        sc = load_scenario(tmp_path / "a" / "scenarios" / f"{r.kind}_10m.toml")
        assert sc.controller_kind == r.kind and sc.gains == pytest.approx(r.gains)
        assert sc.plant_parameters["line_length"] == 10.0
        assert len(doc["evaluations"][r.kind]["10"]["points"]) == len(r.evaluations)


def test_load_tuned_names_the_file(tmp_path):
    bad = tmp_path / "x.toml"
    bad.write_text("a = 1\n")
    with pytest.raises(ValueError, match="x.toml: not a tuned-gains file"):
        load_tuned(bad)
