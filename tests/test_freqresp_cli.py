"""The frequency-response command: CSV columns, plot, and errors that name the parameter."""
import subprocess
import sys

import pandas as pd

from conftest import ROOT


def run(*args):
    return subprocess.run([sys.executable, "-m", "cosim", "freqresp", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


def test_freqresp_writes_csv_and_plot(tmp_path):
    out = tmp_path / "fr.csv"
    r = run("--line-length", "10", "--line-diameter", "0.004", "--end-volume", "2e-5", "--pressure", "5e5",
            "--segments", "20", "--frequencies", "1,2,5,10", "--out", str(out))
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(out)
    assert list(df.columns) == ["frequency_hz", "gain", "phase_deg", "bt_gain", "bt_phase_deg"]
    assert list(df.frequency_hz) == [1, 2, 5, 10]
    assert (tmp_path / "fr.png").stat().st_size > 10_000
    assert not list(tmp_path.glob("*.part"))


def test_freqresp_rejects_bad_input_by_name(tmp_path):
    r = run("--line-length", "10", "--end-volume", "2e-5", "--segments", "100", "--frequencies", "1",
            "--out", str(tmp_path / "x.csv"))
    assert r.returncode == 2
    assert "line_segments = 100 is outside the allowed range [1, 64]" in r.stderr
    assert not (tmp_path / "x.csv").exists()
    r = run("--line-length", "-3", "--end-volume", "2e-5", "--frequencies", "1")
    assert r.returncode == 2 and "--line-length" in r.stderr
