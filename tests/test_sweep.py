"""The sweep engine (cosim.sweep*): sweep files, the results directory and table, resuming, failures that kill
or hang their worker, interruption, the lock, Dask, and a reused plant giving the same result as a fresh one."""
from __future__ import annotations

import ctypes
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from cosim.controller_factory import make_controller
from cosim.run import run_scenario
from cosim.scenario import REPO, load_scenario
from cosim.sweep import run_sweep
from cosim.sweep_file import SweepError, load_sweep
from cosim.sweep_pool import CaseRunner, Task

SWEEPS = REPO / "scenarios" / "sweeps"
BASE = REPO / "scenarios" / "turkseven_mss.toml"
CRASH, HANG = 1234.0, 1235.0
"""env_stiffness values at which :func:`faulty_controllers` segfaults or hangs in its first step after 0.1 s."""


def faulty_controllers(kind, plant, gains, sample_time):
    """The registered controller, except that at env_stiffness = CRASH it dereferences NULL (SIGSEGV) and at
    HANG it sleeps for an hour, both in a step after t = 0.1 s."""
    block = make_controller("actuator", kind, plant, gains, sample_time)
    stiffness = plant.get("env_stiffness")
    if stiffness in (CRASH, HANG):
        step = block.step

        def faulty(t, inputs):
            if t > 0.1:
                if stiffness == CRASH:
                    ctypes.string_at(0)
                time.sleep(3600)
            return step(t, inputs)
        block.step = faulty
    return block


def write_sweep(path: Path, body: str, duration: float = 1.0) -> Path:
    path.write_text(f'base = "{BASE}"\nduration = {duration}\nwindow = [0.5, {duration}]\n' + body)
    return path


def cosim(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, timeout=600, **kw)


# -- sweep files ---------------------------------------------------------------------------------------------------

def test_the_issue_example_works_as_written():
    sweep = load_sweep(SWEEPS / "turkseven_grid.toml")
    lines = [ln for ln in (SWEEPS / "turkseven_grid.toml").read_text().splitlines() if not ln.startswith("#")]
    assert "\n".join(lines) + "\n" == ISSUE_EXAMPLE
    assert sweep.swept_keys == ["line_length", "reference.frequency_hz", "controller.kind"]
    scenarios = sweep.scenarios()
    got = {(sc.plant_parameters["line_length"], sc.reference["frequency_hz"], sc.controller_kind) for sc in scenarios}
    assert got == {(L, f, k) for L in (2.0, 5.0) for f in (0.5, 2.0) for k in ("smc", "mss")}


ISSUE_EXAMPLE = """base = "scenarios/turkseven_mss.toml"
[grid]
line_length = [2.0, 5.0]
"reference.frequency_hz" = [0.5, 2.0]
"controller.kind" = ["smc", "mss"]
"""


def test_the_base_is_relative_to_the_sweep_file_before_the_repository(tmp_path):
    """The issue's file, verbatim, beside a scenarios/turkseven_mss.toml of its own: that one is the base (its
    duration differs from the repository's), and a top-level key overrides it for every case."""
    (tmp_path / "scenarios").mkdir()
    own = BASE.read_text().replace("duration = 8.0", "duration = 7.0").replace("window = [3.0, 8.0]", "window = [2.0, 6.0]")
    assert own != BASE.read_text()
    (tmp_path / "scenarios" / "turkseven_mss.toml").write_text(own)
    (tmp_path / "sweep.toml").write_text(ISSUE_EXAMPLE)
    sweep = load_sweep(tmp_path / "sweep.toml")
    assert sweep.base == tmp_path / "scenarios" / "turkseven_mss.toml"
    assert {sc.duration for sc in sweep.scenarios()} == {7.0} and len(sweep.cases) == 8
    (tmp_path / "sweep.toml").write_text("duration = 6.5\n" + ISSUE_EXAMPLE)
    assert {sc.duration for sc in load_sweep(tmp_path / "sweep.toml").scenarios()} == {6.5}


def test_the_paper_grid_has_32_cases_and_a_step_is_one_key():
    sweep = load_sweep(SWEEPS / "turkseven_paper.toml")
    scenarios = sweep.scenarios()
    assert len(scenarios) == 32
    steps = [sc for c, sc in zip(sweep.cases, scenarios) if c.values["reference"] == "step"]
    assert len(steps) == 8
    for sc in steps:  # the demo's step test: 5 -> 20 N at 1.5 s, evaluated from the step to 4 s
        assert sc.reference == {"type": "step", "initial": 5.0, "final": 20.0, "time": 1.5}
        assert sc.duration == 4.0 and sc.window == (1.5, 4.0)
    freqs = sorted({sc.reference.get("frequency_hz") for sc in scenarios if sc.reference["type"] == "sine"})
    assert freqs == [0.5, 1.0, 2.0]
    assert {sc.plant_parameters["line_length"] for sc in scenarios} == {2.0, 5.0, 7.25, 10.0}


def test_top_level_keys_and_tables_override_every_case(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path / "s.toml", '[controller.gains]\nkp1 = 9.0\n[grid]\n'
                                   '"controller.kind" = ["mss"]\nline_length = [3.0, 4.0]\n', duration=6.0))
    for sc in sweep.scenarios():
        assert sc.duration == 6.0 and sc.gains == {"kp1": 9.0} and sc.window == (0.5, 6.0)


@pytest.mark.parametrize("body, words", [
    ('[grid]\nline_lenght = [1.0]\n', ["grid.line_lenght", "did you mean", "line_length"]),
    ('[grid]\nline_length = 2.0\n', ["grid.line_length", "non-empty array", "float 2.0"]),
    ('[grid]\nline_length = [2.0, -1.0]\n', ["grid.line_length", "out of range"]),
    ('[grid]\n"reference.frequency_hz" = [0.5, 900.0]\n', ['grid."reference.frequency_hz"', "Nyquist"]),
    ('[[cases]]\nreference = "steep"\n', ["cases[0].reference", "'steep'", "no such reference preset", "'step'"]),
    ('[[cases]]\n"controller.kind" = "pid"\n', ['cases[0]."controller.kind"', "'pid' is not one of"]),
    ('[grid]\nline_length = [2.0, 2.0]\n', ["cases 0", "and 1", "same scenario"]),
    ('[presets.slow]\n', ["presets.slow", "expected a table"]),
    ('cases = 3\n', ["cases", "array of tables"]),
])
def test_bad_sweep_files_name_the_key(tmp_path, body, words):
    path = write_sweep(tmp_path / "bad.toml", body)
    with pytest.raises(SweepError) as e:
        sweep = load_sweep(path)
        run_sweep(sweep, tmp_path / "out")
    for w in words:
        assert w in str(e.value), str(e.value)
    assert str(path) in str(e.value) and not (tmp_path / "out").exists()


def test_a_missing_base_is_named(tmp_path):
    (tmp_path / "s.toml").write_text('base = "nowhere.toml"\n')
    with pytest.raises(SweepError, match=r"base: file not found: .*nowhere.toml"):
        load_sweep(tmp_path / "s.toml")


# -- running -------------------------------------------------------------------------------------------------------

def metrics_of(directory: Path) -> dict:
    return json.loads((directory / "metrics.json").read_text())


def test_results_table_resume_and_retry(tmp_path):
    path = write_sweep(tmp_path / "s.toml", '[grid]\n"controller.kind" = ["smc", "mss"]\n'
                                            f'env_stiffness = [1000.0, {CRASH}]\n')
    out = tmp_path / "out"
    df = run_sweep(path, out, workers=2, controller_factory=faulty_controllers, progress=False)
    assert len(df) == 4 and list(df.columns[:3]) == ["case", "controller.kind", "env_stiffness"]
    for col in ("status", "flags", "wall_time_s", "error", "mse_force", "saturation_fraction", "tracking_gain",
                "fmu_guid", "project_version", "key"):
        assert col in df.columns, col
    crashed = df["env_stiffness"] == CRASH
    assert set(df.loc[~crashed, "status"]) <= {"ok", "flagged"} and df.loc[~crashed, "mse_force"].notna().all()
    assert (df.loc[crashed, "status"] == "failed").all()
    assert df.loc[crashed, "error"].str.contains("died").all() and df.loc[crashed, "error"].str.contains("SIGSEGV").all()
    assert (df.loc[crashed, "wall_time_s"] > 0).all()
    assert df["fmu_guid"].str.startswith("{").all()
    # the table on disk is the same, as CSV and Parquet
    csv = pd.read_csv(out / "results.csv")
    parquet = pd.read_parquet(out / "results.parquet")
    assert list(csv.columns) == list(df.columns) == list(parquet.columns)
    assert list(csv["status"]) == list(df["status"]) == list(parquet["status"])
    pd.testing.assert_series_equal(csv["mse_force"], df["mse_force"], check_names=False)
    for case in df["case"]:
        assert metrics_of(out / case)["sweep_case"]["key"] == df.set_index("case").loc[case, "key"]
    # a rerun skips every case, failed ones included
    stamps = {c: (out / c / "metrics.json").stat().st_mtime_ns for c in df["case"]}
    again = run_sweep(path, out, workers=2, controller_factory=faulty_controllers, progress=False)
    assert {c: (out / c / "metrics.json").stat().st_mtime_ns for c in df["case"]} == stamps
    assert list(again["status"]) == list(df["status"])
    # --retry-failed reruns only the failures (now with a controller that does not crash)
    retried = run_sweep(path, out, workers=2, retry_failed=True, progress=False)
    for c in df["case"]:
        changed = (out / c / "metrics.json").stat().st_mtime_ns != stamps[c]
        assert changed == bool(df.set_index("case").loc[c, "status"] == "failed"), c
    assert set(retried["status"]) <= {"ok", "flagged"}


def test_a_hanging_case_times_out_and_the_others_finish(tmp_path):
    path = write_sweep(tmp_path / "s.toml", f'[grid]\nenv_stiffness = [{HANG}, 1000.0, 1100.0, 1200.0]\n')
    start = time.monotonic()
    df = run_sweep(path, tmp_path / "out", workers=1, timeout_s=8.0, controller_factory=faulty_controllers,
                   progress=False)
    assert time.monotonic() - start < 120
    hung = df["env_stiffness"] == HANG
    assert df.loc[hung, "status"].tolist() == ["failed"] and "timed out after 8 s" in df.loc[hung, "error"].iloc[0]
    assert set(df.loc[~hung, "status"]) <= {"ok", "flagged"}  # one worker, replaced after the hang


def test_traces_and_plots_are_written_when_asked(tmp_path):
    path = write_sweep(tmp_path / "s.toml", '[grid]\nline_length = [3.0]\n')
    out = tmp_path / "out"
    (case,) = run_sweep(path, out, progress=False)["case"]
    assert sorted(os.listdir(out / case)) == [".cosim-result", "metrics.json", "scenario.toml"]
    run_sweep(path, out, traces=True, progress=False)  # the earlier result lacks the trace: rerun
    assert "trace.csv" in os.listdir(out / case)


def test_a_reused_plant_gives_the_result_of_a_fresh_one(tmp_path):
    a = load_scenario(BASE, ["duration=1.0", "window=[0.5, 1.0]", "line_length=3.0"])
    b = load_scenario(BASE, ["duration=1.0", "window=[0.5, 1.0]", "line_length=8.0", "controller.kind=smc", "sensors.F_load.noise_std=0.1"])
    runner = CaseRunner()
    try:
        for i, (sc, name) in enumerate(((a, "a1"), (b, "b"), (a, "a2"))):
            assert runner.run(Task(i, sc, str(tmp_path / name))).written
    finally:
        runner.close()
    fresh = run_scenario(a, None, plots=False, trace=False)
    for name in ("a1", "a2"):
        assert metrics_of(tmp_path / name)["metrics"] == json.loads(json.dumps(fresh.summary["metrics"]))


def test_the_command_line_and_the_progress_bar(tmp_path):
    path = write_sweep(tmp_path / "s.toml", '[grid]\nline_length = [3.0, 4.0]\n')
    p = cosim("sweep", path, "--out", tmp_path / "out", "--workers", "2", "--progress")
    assert p.returncode == 0, p.stderr
    assert "2/2 cases, 0 failed" in p.stderr and "ETA" in p.stderr and "results.csv" in p.stderr
    p = cosim("sweep", path, "--out", tmp_path / "out", "--progress")
    assert "2 skipped (done before)" in p.stderr and p.returncode == 0
    bad = write_sweep(tmp_path / "bad.toml", '[grid]\nline_lenght = [1.0]\n')
    p = cosim("sweep", bad, "--out", tmp_path / "o2")
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "grid.line_lenght" in p.stderr, p.stderr


# -- interruption, killing, the lock ----------------------------------------------------------------------------------

def _start(path: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cosim", "sweep", str(path), "--out", str(out), "--workers", "2"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_cases(out: Path, n: int, proc: subprocess.Popen, limit: float = 300) -> None:
    start = time.monotonic()
    while sum((d / "metrics.json").exists() for d in out.glob("case-*")) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - start < limit
        time.sleep(0.05)


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(x) for x in out.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    status = Path(f"/proc/{pid}/stat")
    return status.exists() and status.read_text().split()[2] != "Z"


def test_sigkill_loses_nothing_finished_and_the_rerun_goes_on(tmp_path):
    path = write_sweep(tmp_path / "s.toml", '[grid]\nline_length = [2.0, 3.0, 4.0, 5.0, 6.0, 7.0]\n', duration=2.0)
    out = tmp_path / "out"
    proc = _start(path, out)
    _wait_for_cases(out, 1, proc)
    workers = _children(proc.pid)
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "the workers outlived the killed sweep"
    finished = {d.name for d in out.glob("case-*") if (d / "metrics.json").exists()}
    for d in finished:  # every case directory there is whole
        assert metrics_of(out / d)["status"] in ("ok", "flagged")
    df = run_sweep(path, out, progress=False)
    assert set(df["status"]) <= {"ok", "flagged"} and len(df) == 6
    assert not [p for p in os.listdir(out) if p.startswith(".") and p != ".sweep.lock"], os.listdir(out)
    assert finished <= set(df["case"])


def test_sigint_stops_and_writes_the_table_of_what_finished(tmp_path):
    path = write_sweep(tmp_path / "s.toml", '[grid]\nline_length = [2.0, 3.0, 4.0, 5.0, 6.0, 7.0]\n', duration=2.0)
    out = tmp_path / "out"
    proc = _start(path, out)
    _wait_for_cases(out, 1, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    df = pd.read_csv(out / "results.csv")
    assert len(df) == 6 and (df["status"].isin(["ok", "flagged"])).sum() >= 1 and "pending" in set(df["status"])


def test_a_second_sweep_into_the_same_directory_is_refused(tmp_path):
    path = write_sweep(tmp_path / "s.toml", '[grid]\nline_length = [2.0, 3.0, 4.0, 5.0]\n', duration=2.0)
    out = tmp_path / "out"
    proc = _start(path, out)
    try:
        while not (out / ".sweep.lock").exists() or not (out / ".sweep.lock").read_text().strip():
            assert proc.poll() is None
            time.sleep(0.05)
        p = cosim("sweep", path, "--out", out)
        assert p.returncode == 2 and "another sweep is writing there" in p.stderr
        assert f"process {proc.pid}" in p.stderr, p.stderr
    finally:
        proc.kill()
        proc.wait()


# -- Dask ------------------------------------------------------------------------------------------------------------

def test_dask_local_cluster_gives_the_local_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test module
    path = write_sweep(tmp_path / "s.toml", f'[grid]\n"controller.kind" = ["smc", "mss"]\n'
                                            f'env_stiffness = [1000.0, {CRASH}]\n')
    local = run_sweep(path, tmp_path / "local", workers=2, controller_factory=faulty_controllers, progress=False)
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        with distributed.Client(lc) as client:
            remote = run_sweep(path, tmp_path / "dask", scheduler=client, controller_factory=faulty_controllers,
                               progress=False)
    crashed = remote["env_stiffness"] == CRASH
    assert (remote.loc[crashed, "status"] == "failed").all()
    assert remote.loc[crashed, "error"].str.contains("killed its Dask worker").all(), remote["error"]
    ok = local[~crashed].set_index("key")
    pd.testing.assert_series_equal(remote[~crashed].set_index("key")["mse_force"].loc[ok.index], ok["mse_force"])


def test_dask_a_hanging_case_times_out_its_worker_is_restarted_and_the_others_finish(tmp_path):
    distributed = pytest.importorskip("distributed")
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    path = write_sweep(tmp_path / "s.toml", f'[grid]\nenv_stiffness = [{HANG}, 1000.0, 1100.0]\n')
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as lc:
        with distributed.Client(lc) as client:
            # 20 s: a case on a restarted worker loads its FMU anew, which takes seconds on a loaded machine
            df = run_sweep(path, tmp_path / "dask", scheduler=client, timeout_s=20.0,
                           controller_factory=faulty_controllers, progress=False)
    hung = df["env_stiffness"] == HANG
    assert df.loc[hung, "status"].tolist() == ["failed"], df
    assert "timed out after 20 s" in df.loc[hung, "error"].iloc[0]
    assert set(df.loc[~hung, "status"]) <= {"ok", "flagged"}, df[["env_stiffness", "status", "error"]].to_dict()


def test_the_case_key_changes_with_the_code_behind_the_numbers(tmp_path, monkeypatch):
    """A rebuilt controller library, an edited controller module or an edited metric reruns its cases (the key
    holds their digest)."""
    import cosim.sweep_results as results

    (tmp_path / "fmus" / "build").mkdir(parents=True)
    (tmp_path / "controllers").mkdir()
    (tmp_path / "cosim").mkdir()
    lib, module = tmp_path / "fmus" / "build" / "libcontrollers.so", tmp_path / "controllers" / "smc.py"
    metric = tmp_path / "cosim" / "metrics.py"
    lib.write_bytes(b"one")
    module.write_text("x = 1\n")
    metric.write_text("y = 1\n")
    monkeypatch.setattr(results, "_REPO", tmp_path)
    sc = load_scenario(REPO / "scenarios" / "turkseven_mss.toml")
    keys = [results.case_key(sc, "guid")]
    lib.write_bytes(b"two")
    keys.append(results.case_key(sc, "guid"))
    module.write_text("x = 22\n")
    keys.append(results.case_key(sc, "guid"))
    metric.write_text("y = 22\n")
    keys.append(results.case_key(sc, "guid"))
    assert len(set(keys)) == 4
    assert results.case_key(sc, "guid") == keys[-1]  # and stays put while nothing changes
