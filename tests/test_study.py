"""The Turkseven study (cosim.study_turkseven): the verdicts follow the numbers, and the report a person opens
shows every figure and fills every table (headless Chromium, tests/browser.py)."""

from __future__ import annotations

import pandas as pd
import pytest

from browser import dump_dom
from cosim.report_html import read_render_check
from cosim.study_turkseven import CACHED_GAINS, KINDS, LENGTHS, run_study, verdicts
from cosim.tune import load_tuned, tuned_gains


def _table(mse):
    """A study table with MSE_F = mse(kind, L, f) for every sine case."""
    rows = []
    for kind in KINDS:
        for L in LENGTHS:
            for f in (0.5, 1.0, 2.0):
                v = mse(kind, L, f)
                rows.append({"kind": kind, "line_length": L, "reference": f"{f:g} Hz", "status": "ok",
                             "mse_force": v, "mse_force_whole_periods": v, "mse_virtual": 1.0})
    return pd.DataFrame(rows)


def _by_claim(vs):
    return {v.claim[:3]: v for v in vs}


def test_verdicts_when_the_paper_is_right():
    # the MSS's advantage grows with length and frequency; similar at 2 m; estimator 10x better
    def mse(kind, L, f):
        return 2.0 if kind == "smc" else 2.0 * (1.0 - 0.03 * L * f) if L >= 5 else 1.9
    est = {L: {"standard": 10.0, ("line", 1): 1.0} for L in LENGTHS}
    v = _by_claim(verdicts(_table(mse), est))
    assert all(x.holds is True for x in v.values()), v


def test_a_claim_that_does_not_hold_is_reported_as_not_holding():
    # the SMC is better at 10 m / 2 Hz; 2 m differs by 3x; the estimators are equal
    def mse(kind, L, f):
        if L == 2.0:
            return 1.0 if kind == "smc" else 3.0
        return 2.0 if kind == "smc" else (2.5 if (L, f) == (10.0, 2.0) else 1.0)
    est = {L: {"standard": 1.0, ("line", 1): 1.0} for L in LENGTHS}
    v = _by_claim(verdicts(_table(mse), est))
    assert v["(1)"].holds is False and "10 m 2 Hz: -25 %" in v["(1)"].evidence
    assert v["(2)"].holds is False
    assert v["(3)"].holds is False and "3.00" in v["(3)"].evidence
    assert v["(4)"].holds is False and "1.0x" in v["(4)"].evidence


def test_a_failed_case_leaves_the_claim_undecided():
    t = _table(lambda kind, L, f: 1.0 if kind == "mss" else 2.0)
    t.loc[(t["kind"] == "mss") & (t["line_length"] == 5.0) & (t["reference"] == "1 Hz"), "status"] = "failed"
    v = _by_claim(verdicts(t, None))
    assert v["(1)"].holds is None and v["(2)"].holds is None and "(4)" not in v


def test_cached_gains_cover_the_study():
    doc = load_tuned(CACHED_GAINS)
    assert set(tuned_gains(doc)) == {(k, L) for k in KINDS for L in LENGTHS}
    assert doc["rule"] and doc["search"]["seed"] == 0


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    """The study on 2 and 10 m, step and 2 Hz, with one sensitivity variant besides the default and the shaping
    table's first row (18 runs)."""
    out = tmp_path_factory.mktemp("study")
    return run_study(out, lengths=(2.0, 10.0), references=("step", 2.0),
                     variants={"default": {}, "old line model": {"line_model": 0}},
                     shaping={"none (the tuned gains)": {}})


def test_report_shows_every_figure_and_fills_every_table(small_study):
    assert small_study.failed == 0
    page = small_study.report
    text = page.read_text()
    seen = read_render_check(dump_dom(page))
    assert seen["checked"] == "yes"
    # Fig. 6, 7 (step), 9 (2 Hz), 10a, 10b: every figure the subset makes, and every one renders
    assert seen["figures"] == seen["figures-shown"] == 5, seen
    assert seen["cells-empty"] == 0 and seen["tables"] >= 6, seen
    for needle in ("Table I analogue", "paper MSS MSE_F / MSE_V", "5 + 15 sin(2 pi f t) N", "Sensitivity",
                   "old line model", "replayed on the same recorded"):
        assert needle in text, needle
    assert len(small_study.verdicts) == 4
    assert all(v.evidence for v in small_study.verdicts)


def test_the_cli_lists_both_studies_and_refuses_bad_workers(tmp_path):
    import subprocess
    import sys

    from conftest import ROOT

    r = subprocess.run([sys.executable, "-m", "cosim", "study", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "turkseven" in r.stdout and "herzig" in r.stdout
    r = subprocess.run([sys.executable, "-m", "cosim", "study", "turkseven", "--out", str(tmp_path / "x"),
                        "--workers", "0"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "--workers = 0" in r.stderr and not (tmp_path / "x").exists()
