"""The frequency-response command: CSV columns, plot, blocked end, line model, and errors that name the parameter."""
import os
import subprocess
import sys

import pandas as pd
import pytest

from conftest import ROOT


def run(*args):
    return subprocess.run([sys.executable, "-m", "cosim", "freqresp", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)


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


@pytest.mark.parametrize("line_model", ["0", "1"])
def test_freqresp_blocked_end_and_line_model(tmp_path, line_model):
    out = tmp_path / "blocked.csv"
    r = run("--line-length", "2", "--end-volume", "0", "--pressure", "3e5", "--line-model", line_model,
            "--frequencies", "1,5,20", "--out", str(out))
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(out)
    # 2 m blocked tube, first resonance near c / 4L = 43 Hz: below it the gain rises above 1
    assert (df.gain.iloc[-1] > 1.05) and (df.bt_gain.iloc[-1] > 1.05)


def test_freqresp_rejects_bad_input_by_name(tmp_path):
    r = run("--line-length", "10", "--end-volume", "2e-5", "--segments", "100", "--frequencies", "1",
            "--out", str(tmp_path / "x.csv"))
    assert r.returncode == 2
    assert "--segments = 100 is outside the allowed range [1, 64]" in r.stderr
    assert not (tmp_path / "x.csv").exists()
    r = run("--line-length", "-3", "--end-volume", "2e-5", "--frequencies", "1")
    assert r.returncode == 2 and "--line-length" in r.stderr
    r = run("--line-length", "10", "--end-volume", "-1e-6", "--frequencies", "1")
    assert r.returncode == 2 and "--end-volume" in r.stderr


@pytest.mark.parametrize("value", ["1", "5e6"])
def test_freqresp_pressure_out_of_range_blames_pressure(value):
    """Issue 9: `--pressure 1` used to blame p_atm (derived from the pressure inside the command)."""
    r = run("--line-length", "10", "--end-volume", "2e-5", "--pressure", value, "--frequencies", "1")
    assert r.returncode == 2
    assert f"--pressure = {float(value):g} Pa is outside the allowed range" in r.stderr
    assert "p_atm" not in r.stderr


def test_freqresp_rejects_unknown_line_model():
    r = run("--line-length", "10", "--end-volume", "2e-5", "--line-model", "3", "--frequencies", "1")
    assert r.returncode == 2 and "--line-model = 3" in r.stderr


def test_freqresp_needs_the_case_or_grid():
    r = run("--end-volume", "2e-5", "--frequencies", "1")
    assert r.returncode == 2 and "--line-length" in r.stderr and "--grid" in r.stderr


def _one_error_line(r, *words):
    assert r.returncode == 2 and "Traceback" not in r.stderr and "Warning" not in r.stderr, r.stderr
    errors = [line for line in r.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and all(w in errors[0] for w in words), r.stderr
    return errors[0]


def test_freqresp_empty_out_is_refused(tmp_path):
    """Issue 9: `--out ''` was accepted (exit 0, nothing written); refused naming --out, as `cosim run` does."""
    r = subprocess.run([sys.executable, "-m", "cosim", "freqresp", "--line-length", "2", "--end-volume", "0",
                        "--frequencies", "1", "--out", ""], capture_output=True, text=True, cwd=tmp_path,
                       timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    _one_error_line(r, "--out", "empty path")
    assert r.stdout == "" and list(tmp_path.iterdir()) == []
    (tmp_path / "adir").mkdir()
    _one_error_line(run("--line-length", "2", "--end-volume", "0", "--frequencies", "1", "--out",
                        str(tmp_path / "adir")), f"--out {tmp_path / 'adir'}", "is a directory")
    _one_error_line(run("--grid", "--out", ""), "--out", "empty path")
    # the plot goes next to the CSV as .png: an --out ending in .png would be both, the CSV overwritten
    _one_error_line(run("--line-length", "2", "--end-volume", "0", "--frequencies", "1", "--out",
                        str(tmp_path / "bode.png")), f"--out {tmp_path / 'bode.png'}", "give the CSV's path")
    assert not (tmp_path / "bode.png").exists()


@pytest.mark.parametrize("text", ["nan", "1,inf", "-inf"])
def test_freqresp_non_finite_frequency_names_the_option(text):
    """Issue 9: `--frequencies nan` printed numpy RuntimeWarnings, then `... got np.float64(nan)`."""
    line = _one_error_line(run("--line-length", "2", "--end-volume", "0", f"--frequencies={text}"),
                           "--frequencies", repr(text), "finite")
    assert "np." not in line


def test_freqresp_frequencies_must_be_positive():
    _one_error_line(run("--line-length", "2", "--end-volume", "0", "--frequencies", "1,-2"),
                    "--frequencies = 1,-2", "> 0 Hz")


@pytest.mark.parametrize("segments", ["0", "65"])
def test_freqresp_segments_names_the_option(segments):
    """Issue 9: `--segments 0` was blamed on the FMU's `line_segments`."""
    line = _one_error_line(run("--line-length", "2", "--end-volume", "0", "--frequencies", "1", "--segments",
                               segments), f"--segments = {segments} is outside the allowed range [1, 64]")
    assert line.startswith("error: --segments")
