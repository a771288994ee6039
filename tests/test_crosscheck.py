"""The FMI cross-check files of every FMU (cosim/crosscheck.py, Makefile crosscheck_files): present, valid by the
community's own validator, a converged reference, and a check that fails when a run misses it."""
from __future__ import annotations

import shutil
import subprocess
import zipfile

import pytest

from cosim import crosscheck
from cosim.compare import compare_traces, read_trace

from conftest import ROOT

BUILD = ROOT / "fmus" / "build"
HOST = BUILD / "fmu_host"
FMUS = crosscheck.find_fmus(BUILD)
CHECKED = [f for f in FMUS if f.stem not in crosscheck.NOT_CROSS_CHECKED]
pytestmark = pytest.mark.skipif(not CHECKED or not HOST.is_file(), reason="FMUs not built (make fmus)")


def _id(fmu):
    return f"{fmu.parent.name}/{fmu.stem}"


def test_every_fmu_has_cross_check_files_or_a_reason():
    assert {f.stem for f in CHECKED} >= {"actuator", "valve", "line", "chamber", "cylinder"}
    for fmu in FMUS:
        if fmu.stem in crosscheck.NOT_CROSS_CHECKED:
            assert "documentation/" not in " ".join(zipfile.ZipFile(fmu).namelist())
        else:
            crosscheck.cross_check_files(fmu)  # raises when missing or different from documentation/


@pytest.mark.parametrize("fmu", CHECKED, ids=_id)
def test_files_pass_the_cross_check_validator(fmu, tmp_path):
    """fmpy's validator of the fmi-cross-check repository (validate_vendor_repo.validate_test_fmu) on the files laid
    out as that repository wants them: fmus/<FMI version>/cs/linux64/<tool>/<version>/<model>/."""
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    version = "2.0" if fmu.parent == BUILD else "3.0"
    folder = tmp_path / "fmus" / version / "cs" / "linux64" / "pneumatic-lines" / "0.1.0" / fmu.stem
    folder.mkdir(parents=True)
    files = crosscheck.cross_check_files(fmu)
    for f in (fmu, files.inputs, files.reference, files.options):
        shutil.copy(f, folder / f.name)
    assert validate_test_fmu(str(folder)) == []


@pytest.mark.parametrize("fmu", [BUILD / "actuator.fmu", BUILD / "line.fmu"], ids=_id)
def test_reference_is_converged_and_not_the_run_checked(fmu, tmp_path):
    """The reference (C host at REF_TOLERANCE = 1e-9) against the same run at 1e-10: within 1 % of the tube's
    half-height (its own error is negligible next to the tube); and the run at the .opt's RelTol (1e-7) is not a copy
    of it (it differs), yet inside the tube."""
    files = crosscheck.cross_check_files(fmu)
    ref = read_trace(files.reference)
    opts = crosscheck.read_opt(files.options)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path / "fmu")
    out = tmp_path / "tight.csv"
    subprocess.run([str(HOST), str(tmp_path / "fmu"), "--in", str(files.inputs), "--out", str(out),
                    "--stop", repr(opts["StopTime"]), "--step", repr(opts["StepSize"]), "--tolerance", "1e-10"],
                   check=True, timeout=600)
    c = compare_traces(read_trace(out), ref, crosscheck.TOLERANCE)
    assert c.ok and max(s.ratio for s in c.signals.values()) < 0.01, c.report()
    run = crosscheck.run_host(fmu, files, HOST)
    c = compare_traces(ref, run, crosscheck.TOLERANCE)
    assert c.ok, c.report()
    assert max(s.ratio for s in c.signals.values()) > 1e-6  # a different solution, not the reference again


def test_a_run_at_a_loose_tolerance_fails_the_cross_check(tmp_path):
    """The actuator at RelTol 1e-3 misses the converged solution at the valve's reversal (t = 0.35 s): the piston
    velocity by tens of the tube's half-height. The check names the signal and the time."""
    fmu = BUILD / "actuator.fmu"
    files = crosscheck.cross_check_files(fmu)
    loose = tmp_path / "actuator_ref.opt"
    loose.write_text(files.options.read_text().replace("RelTol,1e-7", "RelTol,1e-3"))
    assert loose.read_text() != files.options.read_text()
    run = crosscheck.run_host(fmu, crosscheck.CrossCheckFiles(files.inputs, files.reference, loose), HOST)
    c = compare_traces(read_trace(files.reference), run, crosscheck.TOLERANCE)
    assert not c.ok and not c.signals["v_piston"].ok and 0.3 < c.signals["v_piston"].worst_time < 0.4
    assert c.signals["v_piston"].ratio > 10


def test_bad_options_file_is_refused(tmp_path):
    from cosim.compare import CompareError

    f = tmp_path / "m_ref.opt"
    f.write_text("StartTime,0\nStopTime,1\nStepSize,0.01\n")
    with pytest.raises(CompareError, match="missing RelTol"):
        crosscheck.read_opt(f)
    f.write_text("StartTime,0\nStopTime,1\nStepSize,2\nRelTol,1e-6\n")
    with pytest.raises(CompareError, match="StepSize <= StopTime - StartTime"):
        crosscheck.read_opt(f)
