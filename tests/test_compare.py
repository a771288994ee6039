"""The tube comparison (cosim/compare.py): its bounds against hand results, and every way a trace can fail."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from cosim.compare import (CompareError, Tolerance, compare_signal, compare_traces, load_tolerances, read_trace,
                           tube_bounds)
from cosim.master import write_csv

from conftest import ROOT


def trace(t, **signals) -> pd.DataFrame:
    df = pd.DataFrame(signals, index=pd.Index(np.asarray(t, float), name="time"))
    df.attrs["units"] = {k: "N" for k in signals}
    return df


T = np.linspace(0.0, 1.0, 501)
REF = trace(T, F=np.sin(2 * np.pi * 2 * T), p=1e5 + 1e4 * T)


def test_tube_of_a_ramp_is_the_ramp_shifted_by_both_half_sizes():
    # y = 3 t: the window maximum over |s - t| <= dt is 3 (t + dt), so upper = 3 t + 3 dt + dy (interior points)
    t = np.linspace(0, 1, 11)
    lo, hi = tube_bounds(t, 3 * t, np.array([0.3, 0.5, 0.7]), dt=0.01, dy=0.02)
    np.testing.assert_allclose(hi, 3 * np.array([0.3, 0.5, 0.7]) + 0.03 + 0.02, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lo, 3 * np.array([0.3, 0.5, 0.7]) - 0.03 - 0.02, rtol=0, atol=1e-12)


def test_tube_of_a_step_spans_both_levels_within_dt_of_the_edge():
    t = np.array([0.0, 0.5, 0.5, 1.0])  # a jump from 0 to 1 at t = 0.5 (repeated time point)
    y = np.array([0.0, 0.0, 1.0, 1.0])
    lo, hi = tube_bounds(t, y, np.array([0.2, 0.49, 0.51, 0.8]), dt=0.02, dy=0.1)
    np.testing.assert_allclose(hi, [0.1, 1.1, 1.1, 1.1])
    np.testing.assert_allclose(lo, [-0.1, -0.1, -0.1, 0.9])


def test_window_extremes_equal_brute_force_on_random_data():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 10, 400))
    y = np.cumsum(rng.normal(size=t.size))
    q = rng.uniform(1, 9, 300)  # windows inside the record (beyond it the end segments are continued)
    dt, dy = 0.37, 0.05
    lo, hi = tube_bounds(t, y, q, dt, dy)
    s = np.linspace(-2, 12, 200001)  # dense evaluation of the piecewise-linear reference
    ys = np.interp(np.clip(s, t[0], t[-1]), t, y)
    slack = np.max(np.abs(np.diff(y) / np.diff(t))) * (s[1] - s[0])  # what the dense grid can miss
    for k in range(q.size):
        w = (s >= q[k] - dt) & (s <= q[k] + dt)
        assert ys[w].max() + dy - 1e-12 <= hi[k] <= ys[w].max() + dy + slack
        assert ys[w].min() - dy - slack <= lo[k] <= ys[w].min() - dy + 1e-12


def test_identical_and_slightly_perturbed_traces_pass():
    assert compare_traces(REF, REF).ok
    noisy = REF.copy()
    noisy["F"] += 1e-4 * np.cos(37 * T)  # well inside dy = 2e-3 * range (range 2)
    assert compare_traces(REF, noisy).ok


def test_value_deviation_fails_with_signal_and_time():
    bad = REF.copy()
    bad.loc[bad.index > 0.6, "F"] += 0.05  # 12x dy
    res = compare_traces(REF, bad)
    assert not res.ok and [s.name for s in res.failed] == ["F"]
    s = res.signals["F"]
    assert 0.6 <= s.first_outside <= 0.61 and s.excess == pytest.approx(0.05 / s.dy - 1, rel=0.2)
    # the message names the signal, the time and the size (0.05 minus the band; the window may add up to
    # dt * max slope = 2e-3 * 4 pi = 0.025 of envelope at the sine's flanks, so between 0.021 and 0.046 N)
    msg = s.message()
    assert msg.startswith("F: outside its tube by ") and " N at t = " in msg and "200 of 501 points outside" in msg
    assert 0.021 < s.worst_beyond < 0.05 - s.dy + 1e-12 and s.worst_time >= 0.6
    assert res.signals["p"].ok and res.signals["p"].ratio < 1e-9


def test_time_shift_within_dt_passes_and_beyond_fails():
    dt = 2e-3 * 1.0  # default time_rel of a 1 s trace
    early = trace(T, F=np.sin(2 * np.pi * 2 * (T + 0.5 * dt)))
    late = trace(T, F=np.sin(2 * np.pi * 2 * (T - 10 * dt)))
    assert compare_traces(REF, early, signals=["F"]).ok
    res = compare_traces(REF, late, signals=["F"])
    s = res.signals["F"]
    # the shift is 10 dt: at the sine's zero crossings (slope 4 pi / s) the run is 9 dt * 4 pi = 0.23 beyond the
    # window envelope, 56 dy
    assert not res.ok and s.ratio > 40 and s.message().startswith("F: outside its tube by 0.2")


def test_missing_signal_fails():
    res = compare_traces(REF, REF[["p"]])
    assert not res.ok and res.signals["F"].message() == "F: missing from the run (it has: p)"
    assert res.signals["p"].ok


def test_different_length_fails():
    res = compare_traces(REF, REF.iloc[:400])
    assert not res.ok and res.signals["F"].message() == ("F: the run ends at t = 0.798 s, the reference at 1 s "
                                                         "(different length: more than dt = 0.002 s shorter)")
    longer = trace(np.linspace(0, 1.01, 506), F=np.sin(2 * np.pi * 2 * np.linspace(0, 1.01, 506)))
    assert "longer" in compare_traces(REF, longer, signals=["F"]).signals["F"].problem
    later = trace(T + 0.01, F=REF["F"].to_numpy())
    assert "starts at t = 0.01 s" in compare_traces(REF, later, signals=["F"]).signals["F"].problem


def test_nan_in_run_fails_and_nan_in_reference_is_refused():
    bad = REF.copy()
    bad.iloc[100, 0] = np.nan
    res = compare_traces(REF, bad)
    assert not res.ok and res.signals["F"].message() == "F: the run is nan at t = 0.2 s (1 non-finite samples)"
    with pytest.raises(CompareError, match="not finite at sample 101"):
        compare_traces(bad, REF)


def test_a_run_that_leaves_the_tube_between_its_own_samples_fails():
    # the run is sampled coarsely but its straight segment cuts a reference peak: caught at the reference's samples
    t_ref = np.linspace(0, 1, 101)
    y_ref = np.where(np.abs(t_ref - 0.5) < 0.1, 1.0, 0.0)
    res = compare_signal("y", t_ref, y_ref, [0.0, 1.0], [0.0, 0.0])
    assert not res.ok and 0.39 < res.first_outside < 0.5


def test_tolerance_file_and_bad_values(tmp_path):
    f = tmp_path / "tol.toml"
    f.write_text("[default]\nvalue_rel = 1e-2\n[signals.F]\nvalue_abs = 0.5\n")
    tol = load_tolerances(f)
    assert tol["*"].value_rel == 1e-2 and tol["F"].value_abs == 0.5 and tol["F"].value_rel == 1e-2
    f.write_text("[signals.F]\nvalue_abs = -1\n")
    with pytest.raises(CompareError, match=r"\[signals.F\]: tolerance value_abs = -1"):
        load_tolerances(f)
    f.write_text("[default]\nvalu_rel = 1\n")
    with pytest.raises(CompareError, match="unknown key"):
        load_tolerances(f)


def test_reads_plain_and_unit_row_csv(tmp_path):
    a = tmp_path / "a.csv"
    write_csv(REF, a)
    b = tmp_path / "b.csv"
    REF.to_csv(b)
    da, db = read_trace(a), read_trace(b)
    pd.testing.assert_frame_equal(da, db, check_exact=False)
    assert da.attrs["units"]["F"] == "N" and db.attrs["units"] == {}


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "cosim", "compare", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_cli_exit_status_and_png(tmp_path):
    ref, good, bad = tmp_path / "ref.csv", tmp_path / "good.csv", tmp_path / "bad.csv"
    write_csv(REF, ref)
    write_csv(REF, good)
    shifted = REF.copy()
    shifted["p"] *= 1.01
    write_csv(shifted, bad)
    r = run_cli(ref, good)
    assert r.returncode == 0, r.stderr
    assert "PASS: 2 of 2 signals" in r.stderr
    r = run_cli(ref, bad, "--plot", tmp_path / "where.png")
    assert r.returncode == 1 and "FAIL p: outside its tube by " in r.stdout and " N at t = 1 s" in r.stdout
    assert (tmp_path / "where.png").stat().st_size > 1000
    r = run_cli(ref, bad, "--value-abs", "p=2000")  # a floor of 2 kPa covers the 1 % (<= 1.1 kPa) change
    assert r.returncode == 0, r.stdout
    r = run_cli(ref, bad, "--value-abs", "1100")  # for every signal: also enough
    assert r.returncode == 0, r.stdout
    r = run_cli(ref, bad, "--value-rel", "0.12")  # 1.1 kPa is 11 % of p's range (1e4 Pa)
    assert r.returncode == 0, r.stdout
    r = run_cli(ref, bad, "--signals", "F")
    assert r.returncode == 0, r.stdout
    r = run_cli(ref, tmp_path / "nope.csv")
    assert r.returncode == 2 and "cannot read" in r.stderr
    r = run_cli(ref, good, "--time-tol", "-1")
    assert r.returncode == 2 and "--time-tol" in r.stderr


def test_cli_time_tolerance_in_seconds(tmp_path):
    # a ramp 1e4 Pa/s shifted by 5 ms: dy = 2e-3 * 1e4 = 20 Pa, 50 Pa apart: fails with the default dt (2 ms), passes
    # with --time-tol 0.006 (6 ms * 1e4 Pa/s = 60 Pa of window)
    ref, run = tmp_path / "ref.csv", tmp_path / "run.csv"
    write_csv(REF[["p"]], ref)
    write_csv(trace(T, p=1e5 + 1e4 * (T - 0.005)), run)
    assert run_cli(ref, run).returncode == 1
    r = run_cli(ref, run, "--time-tol", "0.006")
    assert r.returncode == 0, r.stdout


def test_tolerance_sizes_are_the_larger_of_relative_and_absolute():
    t, y = np.linspace(0, 2, 5), np.array([0.0, 1.0, 3.0, 1.0, 0.0])  # span 2 s, range 3
    assert Tolerance(value_rel=0.1, time_rel=0.01).sizes(t, y) == pytest.approx((0.02, 0.3))
    assert Tolerance(value_rel=0.1, value_abs=1.0, time_rel=0.01, time_abs=0.5).sizes(t, y) == (0.5, 1.0)
    with pytest.raises(CompareError, match="time_abs = -1 must be a finite number >= 0"):
        Tolerance(time_abs=-1)


def _files(directory) -> list[str]:
    return sorted(p.name for p in directory.rglob("*"))


@pytest.mark.parametrize("where, words", [
    ("dir", ["is a directory"]),
    ("missing/x.png", ["the directory", "missing", "does not exist"]),
    ("afile/x.png", ["afile is a file, not a directory"]),
    ("", ["empty path"]),
])
def test_cli_plot_path_is_checked_before_comparing(tmp_path, where, words):
    """Issue 9: --plot DIR was an IsADirectoryError traceback after the comparison, leaving a 507 kB .DIR.part;
    a missing directory a FileNotFoundError traceback; --plot '' silently ignored."""
    ref, run = tmp_path / "ref.csv", tmp_path / "run.csv"
    write_csv(REF, ref)
    write_csv(REF, run)
    (tmp_path / "dir").mkdir()
    (tmp_path / "afile").write_text("a file")
    before = _files(tmp_path)
    plot = tmp_path / where if where else ""
    r = run_cli(ref, run, "--plot", plot)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("error: --plot"), r.stderr
    assert all(w in r.stderr for w in words), r.stderr
    assert r.stdout == ""  # refused before the comparison
    assert _files(tmp_path) == before  # nothing written, no temporary


def test_failed_plot_write_leaves_no_temporary(tmp_path):
    """The PNG is written to a temporary and renamed; when the rename fails the temporary is removed."""
    from cosim.compare import plot_comparison

    target = tmp_path / "k"
    target.mkdir()
    (target / "inside").write_text("x")  # a non-empty directory: os.replace cannot put a file there
    with pytest.raises(OSError):
        plot_comparison(compare_traces(REF, REF), target, REF, REF)
    assert _files(tmp_path) == ["inside", "k"]


def test_messages_show_plain_numbers(tmp_path):
    """Issue 9: `(t = np.float64(0.008) s)`; numbers in messages are plain floats, numpy's too."""
    bad = REF.copy()
    bad.iloc[4, 0] = np.nan
    ref, run = tmp_path / "ref.csv", tmp_path / "run.csv"
    write_csv(bad, ref)
    write_csv(REF, run)
    r = run_cli(ref, run)
    assert r.returncode == 2 and "not finite at sample 5 (t = 0.008 s)" in r.stderr and "np." not in r.stderr
    res = compare_signal("F", T, REF["F"].to_numpy(), T, bad["F"].to_numpy())
    assert res.message() == "F: the run is nan at t = 0.008 s (1 non-finite samples)"
    with pytest.raises(CompareError) as e:
        Tolerance(value_rel=np.float64(-0.5))
    assert str(e.value) == "tolerance value_rel = -0.5 must be a finite number >= 0"
