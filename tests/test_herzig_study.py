"""``python -m cosim study herzig``: the report a person opens (headless Chromium: every figure shown, every table
cell filled), its Table 4 analogue beside the paper's numbers, and a verdict with numbers per claim."""
import re
import subprocess
import sys

import pandas as pd
import pytest

from browser import dump_dom
from conftest import ROOT
from cosim.report_html import read_render_check


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The quick study (K_cl = 1500 N/m, shorter tracking runs) through the command line."""
    out = tmp_path_factory.mktemp("herzig")
    run = subprocess.run([sys.executable, "-m", "cosim", "study", "herzig", "--out", str(out), "--quick",
                          "--workers", "2"], capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    return out, run.stdout


def test_the_report_shows_every_figure_and_fills_every_table(study):
    out, _ = study
    seen = read_render_check(dump_dom(out / "report.html"))
    assert seen["checked"] == "yes"
    assert seen["figures"] == 3 and seen["figures-shown"] == 3  # disturbance, 7.1, 8.1
    assert seen["tables"] == 3 and seen["cells"] > 0 and seen["cells-empty"] == 0
    assert "n/a" not in (out / "report.html").read_text()  # no case missing, no metric NaN


def test_table4_sits_beside_the_papers_numbers(study):
    """Quick: K_cl = 1500 N/m, three loads, both controllers: 8 loaded axes (the diagonal loads two). The
    backstepping's along-axis stiffness is the paper's within the 2 % of issue 12."""
    t4 = pd.read_csv(study[0] / "table4.csv")
    assert len(t4) == 8 and t4["ours: K_clm (N/m)"].notna().all()
    bs = t4[(t4["controller"] == "backstepping") & (t4["load"] != "diagonal")]
    assert (bs["ours vs paper (%)"].abs() < 2.0).all(), bs


def test_every_claim_gets_a_verdict_with_numbers(study):
    """Three verdicts, each holds / does not hold (no case failed), each with numbers."""
    _, stdout = study
    verdicts = re.findall(r"^\s*(HOLDS|DOES NOT HOLD|UNDECIDED): \((\d)\)", stdout, re.M)
    assert [n for _, n in verdicts] == ["1", "2", "3"], stdout
    assert all(label != "UNDECIDED" for label, _ in verdicts), stdout
    page = (study[0] / "report.html").read_text()
    for evidence in re.findall(r'class="verdict [a-z]+">.*?<br>(.*?)</div>', page, re.S):
        assert re.search(r"\d+\.\d+", evidence), evidence


def test_claims_1_and_2_hold_at_1500_N_per_m(study):
    """Physics, not the report: at K_cl = 1500 N/m (the quick study) the designed stiffness along the axes (within
    3 %) and the doubled damping (stiffness < 1 %, settling 2x longer: the slow pole K_cl/B_cl halves) hold for
    both controllers (test_robot_closed_loop holds the stiffness at every K_cl). At 2250 N/m the backstepping's x
    settles sooner with 2 B_cl (README): the full study reports that claim as not holding."""
    _, stdout = study
    assert re.search(r"HOLDS: \(1\)", stdout) and re.search(r"HOLDS: \(2\)", stdout), stdout


def test_a_bad_worker_count_is_refused():
    run = subprocess.run([sys.executable, "-m", "cosim", "study", "herzig", "--out", "x", "--workers", "0"],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 2 and "--workers = 0" in run.stderr


def test_settling_is_the_time_into_the_5_percent_band():
    """A first-order response d (1 - exp(-(t - t0)/tau)) enters the 5 % band at tau ln 20 after the load."""
    import numpy as np

    from cosim.metrics import disturbance_metrics

    t = np.arange(0.0, 8.0, 1e-3)
    tau, d = 0.4, 0.03
    y = np.where(t < 1.0, 0.0, d * (1.0 - np.exp(-(t - 1.0) / tau)))
    m, units = disturbance_metrics(t, {"x": 0.0, "y": 50.0}, {"x": np.zeros_like(t), "y": y}, 1.0)
    assert m["settling_y"] == pytest.approx(tau * np.log(20.0), abs=2e-3) and units["settling_y"] == "s"
    assert m["settling_x"] is None  # an unloaded axis has no settling

