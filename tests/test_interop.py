"""Our FMUs in importers of other tools, as the README's "Use the FMUs in other tools" tells a user to run them:
FMI4j (Java, Maven Central) and the Rust fmi-sim (crates.io), against fmpy on the same experiment. fmpy itself is
checked on every FMU by `make crosscheck`, Ecos through the SSP package by tests/test_ssp.py.

A test whose tool is missing is skipped and says how to get it (`make interop-tools`, or Maven and a JDK)."""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest
from fmpy import simulate_fmu

from conftest import ROOT, fmu

STOP, STEP, COMMAND = 0.2, 1e-3, 0.4
FMI4J = ROOT / "tests" / "interop" / "fmi4j"
FMI_SIM = ROOT / ".tools" / "bin" / "fmi-sim"


def fmpy_run(columns) -> pd.DataFrame:
    r = simulate_fmu(str(fmu("actuator")), stop_time=STOP, output_interval=STEP, start_values={"u": COMMAND},
                     output=list(columns))
    return pd.DataFrame({c: r[c] for c in columns}, index=pd.Index(r["time"], name="time"))


def assert_same_run(theirs: pd.DataFrame, what: str):
    """``theirs`` (time index, outputs) is fmpy's run of the same experiment: same times, same outputs, values
    within 1e-6 of each output's range. Not bit for bit: the importers' communication points differ in their last
    bits (t_k = k h against t_{k-1} + h), the embedded solver's error control then takes other steps; 1e-6 is its
    relative tolerance (solver_tolerance)."""
    ours = fmpy_run(theirs.columns)
    assert len(theirs) == len(ours) == int(round(STOP / STEP)) + 1, what
    np.testing.assert_allclose(theirs.index.to_numpy(float), ours.index.to_numpy(float), rtol=0, atol=1e-12)
    for c in ours.columns:
        span = float(np.ptp(ours[c]))
        gap = float(np.max(np.abs(theirs[c].to_numpy(float) - ours[c].to_numpy(float))))
        assert gap <= 1e-6 * max(span, 1e-300) or gap == 0.0, (what, c, gap, span)
    assert np.ptp(ours["p_chamber_a"]) > 1e3  # the experiment moves the actuator


@pytest.mark.skipif(not (shutil.which("mvn") and shutil.which("java")),
                    reason="FMI4j needs Maven and a JDK 17 (apt-get install maven openjdk-17-jdk)")
def test_fmi4j_runs_the_actuator_as_fmpy_does(tmp_path):
    """tests/interop/fmi4j: FMI4j 0.38.0 from Maven Central, a 60-line Java runner (Fmi4jRun)."""
    subprocess.run(["mvn", "-q", "-f", str(FMI4J / "pom.xml"), "package"], check=True, timeout=900)
    out = tmp_path / "fmi4j.csv"
    cp = f"{FMI4J / 'target' / 'classes'}:{FMI4J / 'target' / 'lib'}/*"
    r = subprocess.run(["java", "-cp", cp, "Fmi4jRun", str(fmu("actuator")), repr(STOP), repr(STEP), str(out),
                        f"u={COMMAND!r}"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert_same_run(pd.read_csv(out, index_col=0), "FMI4j")


@pytest.mark.skipif(not FMI_SIM.is_file(), reason="the Rust fmi-sim is not installed: make interop-tools "
                                                  "(cargo install fmi-sim into .tools/, needs libclang)")
def test_fmi_sim_passes_the_cross_check_of_the_actuator(tmp_path):
    """fmi-sim 0.7.0 fed the actuator's cross-check inputs (actuator_in.csv) over the FMU's default experiment
    (1 s, 1 ms steps): inside the cross-check tube of actuator_ref.csv over the reference's 0.6 s."""
    from cosim import crosscheck
    from cosim.compare import compare_traces, read_trace

    files = crosscheck.cross_check_files(fmu("actuator"))
    out = tmp_path / "fmi_sim.csv"
    r = subprocess.run([str(FMI_SIM), "--model", str(fmu("actuator")), "-i", str(files.inputs), "-o", str(out),
                        "co-simulation"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    ref = read_trace(files.reference)
    run = read_trace(out)
    run = run[run.index <= ref.index[-1] + 1e-12]
    c = compare_traces(ref, run, crosscheck.TOLERANCE)
    assert c.ok, c.report()
