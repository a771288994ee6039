"""What happens when things go wrong (issue 9, "Runs and files"): every case through ``python -m cosim`` in a
subprocess, with the real controllers, as a user would hit it.

Guarantees: a failed run never replaces a good result; a result directory is committed as a whole (SIGKILL at
any point leaves one complete run); two runs into one --out: the second is refused; leftovers of killed runs are
removed on the next run; bad input (NaN in a reference table, an unusable --out, a broken FMU, a too small step,
a non-UTF-8 scenario, a negative --jobs) is refused with one line naming the thing, before the simulation.
"""
from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from test_scenario import MINIMAL

ROOT = Path(__file__).resolve().parents[1]
ACTUATOR = ROOT / "fmus" / "build" / "actuator.fmu"

SCENARIO = MINIMAL  # 0.3 s of the 10 m actuator, SMC, a 2 Hz sine


@pytest.fixture(autouse=True)
def _needs_fmu():
    if not ACTUATOR.exists():
        pytest.fail(f"{ACTUATOR} is missing: run `make fmus` (make test does)")


@pytest.fixture
def scenario(tmp_path) -> Path:
    p = tmp_path / "sc.toml"
    p.write_text(SCENARIO)
    return p


def _env(tmpdir: Path | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    if tmpdir is not None:
        tmpdir.mkdir(exist_ok=True)
        env["TMPDIR"] = str(tmpdir)
    return env


def cosim(*args, tmpdir: Path | None = None, cwd: Path = ROOT, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m cosim ARGS`` in a subprocess."""
    return subprocess.run([sys.executable, "-m", "cosim", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=_env(tmpdir))


def error_lines(p: subprocess.CompletedProcess) -> list[str]:
    return [line for line in p.stderr.splitlines() if line.startswith("error:")]


def assert_one_line_refusal(p: subprocess.CompletedProcess, *words: str) -> str:
    """Exit status 2, no traceback, no crash, exactly one error line, holding every word."""
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr, p.stderr
    lines = error_lines(p)
    assert len(lines) == 1 and p.stderr.strip() == lines[0], p.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def hidden(directory: Path) -> list[str]:
    return sorted(p for p in os.listdir(directory) if p.startswith("."))


def metrics(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text())


# ---------------------------------------------------------------------------
# A failed run never replaces a good result
# ---------------------------------------------------------------------------

def test_failed_run_keeps_the_previous_good_result(tmp_path, scenario):
    out = tmp_path / "run"
    assert cosim("run", scenario, "--out", out, "--no-plots").returncode == 0
    good = {p: (out / p).read_bytes() for p in os.listdir(out)}
    assert metrics(out)["status"] == "ok"
    # x_initial = 0.5 m is beyond the 0.16 m stroke: the FMU rejects it at initialization
    p = cosim("run", scenario, "--out", out, "--no-plots", "--set", "x_initial=0.5")
    assert p.returncode == 1, p.stderr
    assert {q: (out / q).read_bytes() for q in os.listdir(out)} == good  # untouched
    failed = tmp_path / "run.failed"
    assert metrics(failed)["status"] == "failed" and "x_initial" in metrics(failed)["error"]["message"]
    assert f"kept the previous result in {out}" in p.stderr and str(failed) in p.stderr
    # a second failure replaces the first failure, still not the good result
    p = cosim("run", scenario, "--out", out, "--no-plots", "--set", "x_initial=0.6")
    assert p.returncode == 1 and "x_initial = 0.6" in metrics(failed)["error"]["message"]
    assert {q: (out / q).read_bytes() for q in os.listdir(out)} == good
    # a good run replaces the result and removes the stale failure next to it
    assert cosim("run", scenario, "--out", out, "--no-plots", "--set", "reference.amplitude=5").returncode == 0
    assert metrics(out)["reference"]["amplitude"] == 5.0 and not failed.exists()
    assert hidden(tmp_path) == []


def test_failure_without_a_good_result_goes_into_out(tmp_path, scenario):
    out = tmp_path / "run"
    p = cosim("run", scenario, "--out", out, "--no-plots", "--set", "x_initial=0.5")
    assert p.returncode == 1 and metrics(out)["status"] == "failed"
    assert not (tmp_path / "run.failed").exists() and "partial trace (0 points)" in p.stderr


# ---------------------------------------------------------------------------
# The commit is atomic as a whole
# ---------------------------------------------------------------------------

KILLER = r"""
import os, signal, sys
when, n = sys.argv[1], int(sys.argv[2])
calls = [0]

def killing(f):
    def call(*a, **k):
        calls[0] += 1
        if when == "before" and calls[0] == n:
            os.kill(os.getpid(), signal.SIGKILL)
        r = f(*a, **k)
        if when == "after" and calls[0] == n:
            os.kill(os.getpid(), signal.SIGKILL)
        return r
    return call

# every rename the run does, whatever module does it: SIGKILL just before or just after the n-th
os.replace, os.rename = killing(os.replace), killing(os.rename)
try:
    import cosim.result_dir
    cosim.result_dir._exchange = killing(cosim.result_dir._exchange)
except ImportError:
    pass
from cosim.__main__ import main
sys.exit(main(sys.argv[3:]))
"""


def _which_run(out: Path) -> set[str]:
    """The run each file of ``out`` comes from (by the reference amplitude it holds): one element when whole."""
    import tomllib

    from cosim.trace_csv import read_csv

    amplitudes = {
        "metrics.json": metrics(out)["reference"]["amplitude"],
        "scenario.toml": tomllib.loads((out / "scenario.toml").read_text())["reference"]["amplitude"],
        "trace.csv": round(float(read_csv(out / "trace.csv")["ref.F_ref"].abs().max())),
    }
    from cosim.result_dir import RESULT_MARKER

    assert sorted(os.listdir(out)) == sorted([*amplitudes, RESULT_MARKER]), os.listdir(out)
    assert (out / RESULT_MARKER).read_text().splitlines() == sorted(amplitudes)
    return {f"amplitude {a:g}" for a in amplitudes.values()}


@pytest.mark.parametrize("when, n", [("before", 1), ("before", 2), ("before", 3), ("before", 4), ("after", 1),
                                     ("after", 2)])
def test_sigkill_during_the_commit_leaves_one_whole_run(tmp_path, scenario, when, n):
    out = tmp_path / "run"
    assert cosim("run", scenario, "--out", out, "--no-plots", "--set", "reference.amplitude=10").returncode == 0
    assert _which_run(out) == {"amplitude 10"}
    p = subprocess.run([sys.executable, "-c", KILLER, when, str(n), "run", str(scenario), "--out", str(out),
                        "--no-plots", "--set", "reference.amplitude=5"], cwd=ROOT, capture_output=True, text=True,
                       timeout=300, env=_env())
    assert p.returncode in (0, -signal.SIGKILL), p.stderr
    assert len(_which_run(out)) == 1, f"files of two runs in {out} after SIGKILL {when} rename {n}"
    # the next run cleans up what the killed one left next to the directory
    assert cosim("run", scenario, "--out", out, "--no-plots", "--set", "reference.amplitude=7").returncode == 0
    assert _which_run(out) == {"amplitude 7"} and hidden(tmp_path) == []


# ---------------------------------------------------------------------------
# Two runs into one --out; leftovers of killed runs
# ---------------------------------------------------------------------------

def _wait_for(condition, timeout: float = 120.0, what: str = "") -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def test_second_run_into_the_same_out_is_refused_and_killed_runs_leave_nothing(tmp_path, scenario):
    tmpdir = tmp_path / "tmp"  # the runs' $TMPDIR, where FMUs are unpacked
    out = tmp_path / "run"
    first = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(scenario), "--out", str(out), "--no-plots",
                              "--set", "duration=600"], cwd=ROOT, env=_env(tmpdir), stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
    try:
        # running: its staging directory is next to --out and its FMU is unpacked in $TMPDIR
        _wait_for(lambda: hidden(tmp_path) and os.listdir(tmpdir), what="the first run to start")
        p = cosim("run", scenario, "--out", out, "--no-plots", tmpdir=tmpdir)
        assert_one_line_refusal(p, f"--out {out}", "another run is writing there", f"process {first.pid}")
        assert first.poll() is None  # the first run goes on
    finally:
        first.kill()
        first.wait()
    assert hidden(tmp_path) and os.listdir(tmpdir)  # what a killed run leaves behind
    # more leftovers: a staging directory and an unpacked FMU of processes that are gone
    (tmp_path / ".run.99999-abcdefgh.tmp").mkdir()
    stale = tmpdir / "pneumatic-lines-fmu-zzzzzzzz"
    stale.mkdir()
    (stale / ".owner").write_text("")
    # ... and an unpacked FMU in use by a live process (this one): left alone
    live = tmpdir / "pneumatic-lines-fmu-livelive"
    live.mkdir()
    fd = os.open(live / ".owner", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        assert cosim("run", scenario, "--out", out, "--no-plots", tmpdir=tmpdir).returncode == 0
        assert hidden(tmp_path) == [] and os.listdir(tmpdir) == [live.name]
    finally:
        os.close(fd)
    assert metrics(out)["status"] == "ok"


# ---------------------------------------------------------------------------
# Bad input refused with one line, before the simulation
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("row, column, text", [(2, "value", "nan"), (3, "time", "inf"), (1, "value", "-Infinity")])
def test_csv_reference_with_non_finite_values_is_refused(tmp_path, scenario, row, column, text):
    lines = ["time,value", "0,0", "0.1,1", "0.3,3"]
    cells = lines[row].split(",")
    cells[0 if column == "time" else 1] = text
    lines[row] = ",".join(cells)
    ref = tmp_path / "ref.csv"
    ref.write_text("\n".join(lines) + "\n")
    p = cosim("run", scenario, "--out", tmp_path / "o", "--set", "reference.type=csv", "--set",
              f'reference.path="{ref}"')
    assert_one_line_refusal(p, "reference.path", str(ref), f"row {row} (line {row + 1})", f"column {column!r}",
                            text, "not a finite number")
    assert not (tmp_path / "o").exists()


def test_out_refusals(tmp_path, scenario):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    assert_one_line_refusal(cosim("run", scenario, "--out", "", cwd=cwd), "--out", "empty path")
    assert os.listdir(cwd) == []  # nothing written into the current directory
    afile = tmp_path / "afile"
    afile.write_text("not a directory")
    assert_one_line_refusal(cosim("run", scenario, "--out", afile), f"--out {afile}", "is a file")
    assert_one_line_refusal(cosim("run", scenario, "--out", afile / "sub" / "dir"), f"{afile} is a file")
    assert afile.read_text() == "not a directory"
    assert_one_line_refusal(cosim("demo", "--out", afile), f"--out {afile}", "is a file")


def _read_only_mount(directory: Path) -> list[str] | None:
    """A command prefix that runs the rest with a read-only tmpfs on ``directory`` (a private mount namespace),
    or None where this machine does not allow it."""
    if shutil.which("unshare") is None:
        return None
    for flags in (["-m"], ["-r", "-m"]):
        probe = subprocess.run(["unshare", *flags, "sh", "-c", f"mount -t tmpfs -o ro none '{directory}' && "
                                                               f"! touch '{directory}/x' 2>/dev/null"],
                               capture_output=True)
        if probe.returncode == 0:
            return ["unshare", *flags, "sh", "-c", f'mount -t tmpfs -o ro none "{directory}" && exec "$@"', "sh"]
    return None


def test_out_on_a_read_only_filesystem(tmp_path, scenario):
    ro = tmp_path / "ro"
    ro.mkdir()
    prefix = _read_only_mount(ro)
    if prefix is None:
        pytest.skip("no mount namespace here (unshare -m / -r -m refused); the in-process test below covers it")
    for out, words in ((ro / "run", ["cannot create the directory", "Read-only file system"]),
                       (ro, ["is a mount point"])):
        p = subprocess.run([*prefix, sys.executable, "-m", "cosim", "run", str(scenario), "--out", str(out)],
                           cwd=ROOT, capture_output=True, text=True, timeout=300, env=_env())
        assert_one_line_refusal(p, f"--out {out}", *words)


def test_out_not_writable_is_refused_before_the_simulation(tmp_path, scenario, monkeypatch, capsys):
    """In process: the staging directory cannot be created (a read-only filesystem) -> one line, exit 2, and no
    controller or FMU was even built."""
    import tempfile

    import cosim.run
    from cosim.__main__ import main

    def refuse(*a, **k):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    def never(*a, **k):
        raise AssertionError("the loop was built before --out was checked")

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    monkeypatch.setattr(cosim.run, "build_loop", never, raising=False)
    assert main(["run", str(scenario), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: --out {tmp_path / 'o'}: cannot write in {tmp_path}: Read-only file system"
    assert not (tmp_path / "o").exists()


def _broken_fmu(tmp_path: Path, how: str) -> Path:
    path = tmp_path / f"{how}.fmu"
    with zipfile.ZipFile(ACTUATOR) as src, zipfile.ZipFile(path, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if how == "no_binaries" and item.filename.startswith("binaries/"):
                continue
            if how == "truncated" and item.filename.endswith(".so"):
                data = data[: len(data) // 2]
            if how == "guid" and item.filename == "modelDescription.xml":
                data = re.sub(rb'guid="\{[0-9a-f-]+\}"', b'guid="{00000000-0000-0000-0000-000000000000}"', data, 1)
            dst.writestr(item, data)
    return path


@pytest.mark.parametrize("how, words", [
    ("no_binaries", ["no binary for this platform", "binaries/linux64/actuator.so is missing",
                     "binaries in the FMU: none"]),
    ("truncated", ["binaries/linux64/actuator.so", "is truncated", "but the file has"]),
    ("guid", ["fmi2Instantiate failed", "does not match this binary's", "from different builds"]),
])
def test_unusable_fmu_one_clear_line(tmp_path, scenario, how, words):
    fmu = _broken_fmu(tmp_path, how)
    p = cosim("run", scenario, "--out", tmp_path / "o", "--set", f'plant.fmu="{fmu}"')
    assert p.returncode >= 0, f"the process died of signal {-p.returncode}"
    assert_one_line_refusal(p, f"FMU {fmu}", *words)
    assert not (tmp_path / "o").exists()


def test_too_small_step_blames_step(tmp_path, scenario):
    p = cosim("run", scenario, "--out", tmp_path / "o", "--set", "step=1e-9")
    line = assert_one_line_refusal(p, "sample_time = 1e-09 s is outside the valid range")
    assert line.startswith("error: --set: step: "), line
    assert not (tmp_path / "o").exists()


def test_non_utf8_scenario_names_the_file(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(SCENARIO.encode() + 'description = "Düsseldorf"\n'.encode("latin-1"))
    assert_one_line_refusal(cosim("run", bad, "--out", tmp_path / "o"), str(bad), "not UTF-8 text", "0xfc")


@pytest.mark.parametrize("jobs", ["-3", "0", "two"])
def test_demo_jobs_must_be_positive(tmp_path, jobs):
    p = cosim("demo", "--jobs", jobs, "--out", tmp_path / "out")
    assert p.returncode == 2 and "--jobs" in p.stderr and jobs in p.stderr, p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "out").exists()


def test_demo_refuses_a_bad_step_before_running_as_run_does(tmp_path):
    """Issue 9: `demo --set step=1e-9` ran all four cases as FAILED and wrote them, exit 1; `run` refuses it (2)."""
    out = tmp_path / "out"
    demo = cosim("demo", "--set", "step=1e-9", "--out", out)
    line = assert_one_line_refusal(demo, "--set: step:", "sample_time = 1e-09 s is outside the valid range")
    assert not out.exists()
    run = cosim("run", "scenarios/turkseven_smc.toml", "--out", tmp_path / "o", "--set", "step=1e-9")
    assert assert_one_line_refusal(run) == line  # the demo's first case is the SMC's


@pytest.mark.parametrize("times, row", [(("0", "0.2", "0.1"), 3), (("0", "0.1", "0.1"), 3), (("0.1", "0"), 2)])
def test_csv_reference_with_times_not_increasing_is_refused(tmp_path, scenario, times, row):
    """Issue 9: `TableReference: times must be finite and strictly increasing`, with no file, row or column."""
    ref = tmp_path / "ref.csv"
    ref.write_text("time,value\n" + "".join(f"{t},{i}\n" for i, t in enumerate(times)))
    p = cosim("run", scenario, "--out", tmp_path / "o", "--set", "reference.type=csv", "--set",
              f'reference.path="{ref}"')
    assert_one_line_refusal(p, "reference.path", str(ref), f"row {row} (line {row + 1})", "column 'time'",
                            f"{times[row - 1]} is not above the row before", "strictly increasing")
    assert not (tmp_path / "o").exists()


def test_set_typo_of_a_plant_key_gets_the_files_answer(tmp_path, scenario):
    """Issue 9: `--set plant.adress=...` was blamed on plant.parameters.adress (no such FMU parameter), while the
    same typo in the file gets `did you mean 'address'?`."""
    typo = tmp_path / "typo.toml"
    typo.write_text(SCENARIO.replace("[plant]\n", '[plant]\nadress = "127.0.0.1:5000"\n'))
    in_file = assert_one_line_refusal(cosim("run", typo, "--out", tmp_path / "o"), f"{typo}: plant.adress: ")
    by_set = assert_one_line_refusal(cosim("run", scenario, "--out", tmp_path / "o", "--set",
                                           "plant.adress=127.0.0.1:5000"), "error: --set: plant.adress: ")
    for line in (in_file, by_set):
        assert "unknown key in [plant]" in line and line.endswith("did you mean 'address'?"), line
    assert "parameters" not in by_set
    line = assert_one_line_refusal(cosim("run", scenario, "--out", tmp_path / "o", "--set", "plant.line_lenght=3"),
                                   "error: --set: plant.line_lenght: ")
    assert "did you mean 'line_length'" in line  # a typo of a parameter: the parameter offered
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("sets, expected", [
    (["plant.kind=rig"], 'error: --set: plant.address: required for plant.kind = "rig"'),
    (["plant.kind=rig", "plant.address=50555"], "error: --set: plant.address: expected a string, got integer 50555"),
])
def test_set_rig_address_one_clean_message(tmp_path, scenario, sets, expected):
    """Issue 9: `--set plant.kind=rig` without an address blamed the scenario file and said the key twice;
    `--set plant.address=50555` said `--set: plant.address:` twice."""
    args = [a for s in sets for a in ("--set", s)]
    line = assert_one_line_refusal(cosim("run", scenario, "--out", tmp_path / "o", *args))
    assert line.startswith(expected) and line.count("plant.address") == 1 and line.count("--set") == 1, line
    assert str(scenario) not in line


def test_rig_without_an_address_in_the_file_blames_the_file(tmp_path):
    rig = tmp_path / "rig.toml"
    rig.write_text(SCENARIO.replace("[plant]\n", '[plant]\nkind = "rig"\n'))
    line = assert_one_line_refusal(cosim("run", rig, "--out", tmp_path / "o"))
    assert line.startswith(f'error: {rig}: plant.address: required for plant.kind = "rig"'), line


def test_set_with_a_non_utf8_byte_names_set_and_the_key(tmp_path, scenario):
    """Issue 9: `--set $'name="\\xff"'` gave `'utf-8' codec can't encode character '\\udcff'`, no key named."""
    arg = os.fsdecode(b'name="\xff"')  # the byte as the command line hands it to Python
    p = cosim("run", scenario, "--out", tmp_path / "o", "--set", arg)
    line = assert_one_line_refusal(p, "error: --set: name: ", "not UTF-8", "0xff")
    assert "codec" not in line
    assert not (tmp_path / "o").exists()
    p = cosim("demo", "--out", tmp_path / "d", "--set", arg)
    assert_one_line_refusal(p, "--set: name: ", "not UTF-8", "0xff")
    assert not (tmp_path / "d").exists()
