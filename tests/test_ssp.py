"""The SSP package of the actuator (cosim/ssp.py): read by fmpy's SSP reader and run by the Ecos engine, which must
give the co-simulation of our own master with the same wiring (cosim/assembly.py) to 1e-6 of each signal's range."""
from __future__ import annotations

import subprocess
import sys
import zipfile

import numpy as np
import pytest

from conftest import ROOT, fmu
from cosim import assembly, ssp
from cosim.blocks import Constant
from cosim.master import Master

PARAMETERS = {"line_length": 5.0, "line_segments": 10}  # as tests/test_assembly.py
COMMAND = 0.4
STEP, STOP = 2e-5, 0.05  # the assembly test's step; 50 ms: the lines' first pressure waves (5 m, ~15 ms a way)
COMPARED = {name: name for name in ["line_a.port_a.p", "line_b.port_a.p", "chamber_a.port.p", "chamber_b.port.p",
                                     "line_b.port_b.m_flow", "cylinder.flange.s", "cylinder.flange.v",
                                     "cylinder.F_load"]}
"""Our master's output -> the Ecos variable read at the same communication point."""
# The valve is algebraic (no state with its spool lag off): it computes its flows from the inputs set last, and Ecos
# has already set the new pressures when it is asked, so its value at t_k is the flow that the line gets at
# t_k + h. The value that crosses the connection is the line's input, read from Ecos as such.
COMPARED.update({"valve.port_a.m_flow": "line_a.port_a.m_flow", "valve.port_b.m_flow": "line_b.port_a.m_flow"})


@pytest.fixture(scope="module")
def package(tmp_path_factory):
    fmu("valve")  # fails with the make hint when the FMUs are not built
    return ssp.export_ssp(tmp_path_factory.mktemp("ssp") / "actuator.ssp", PARAMETERS, COMMAND, stop_time=STOP,
                          step=STEP)


def test_fmpy_reads_and_validates_the_package(package):
    """fmpy.ssp.ssd validates SystemStructure.ssd and each .ssv against the SSP 1.0 schemas and reads them: the
    components, connections and parameters are the assembly's."""
    from fmpy.ssp.ssd import read_ssd, read_ssv

    ssd = read_ssd(str(package), validate=True)
    system = ssd.system
    assert [(e.name, e.source) for e in system.elements] == [(n, f"resources/{m}.fmu") for n, m in assembly.COMPONENTS]
    wired = {(f"{c.startElement}.{c.startConnector}", f"{c.endElement}.{c.endConnector}") for c in system.connections}
    assert wired == set(assembly.connections())
    values = {}
    for e in system.elements:
        for b in e.parameterBindings:
            for p in read_ssv(str(package), resource=b.source, validate=True).parameters:
                values[f"{e.name}.{p.name}"] = float(p.value)
    assert values == {"valve.u": COMMAND, **{f"{n}.{k}": v for n, m in assembly.COMPONENTS if m == "line"
                                             for k, v in PARAMETERS.items()}}
    units = {u.name for u in ssd.units}
    assert {"Pa", "kg/s", "m", "m/s", "N"} <= units
    with zipfile.ZipFile(package) as z:
        for _, model in assembly.COMPONENTS:
            assert z.read(f"resources/{model}.fmu") == fmu(model).read_bytes()


def test_fmpy_simulator_refuses_the_package_for_a_known_reason(package):
    """fmpy's small SSP simulator (fmpy.ssp.simulation) starts every connector at 0.0 instead of the outputs after
    initialization, so the first step gives each chamber a volume of 0 m3, which the chamber FMU refuses. This
    test documents that fmpy's simulator is not used for the comparison (Ecos is); it fails when fmpy changes.
    Run in a subprocess: once in a full `make test` the refused step ended in a segmentation fault inside
    fmi2DoStep, not reproduced since (5 runs alone; valgrind finds no invalid access in the component FMUs on all-zero
    inputs). A crash is an FMU defect: it fails this test with the crash's traceback."""
    code = ("import sys\nfrom fmpy.ssp.simulation import simulate_ssp\n"
            "try:\n    simulate_ssp(sys.argv[1], stop_time=10 * 2e-5, step_size=2e-5)\n"
            "except Exception as e:\n    print(e)\n    sys.exit(3)\n")
    r = subprocess.run([sys.executable, "-X", "faulthandler", "-c", code, str(package)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode >= 0, f"fmi2DoStep crashed (signal {-r.returncode}) on the zero inputs\n{r.stderr[-2000:]}"
    assert r.returncode == 3 and "fmi2DoStep failed" in r.stdout, (r.returncode, r.stdout, r.stderr)


def master_run() -> dict[str, np.ndarray]:
    m = Master()
    m.add(Constant(COMMAND), "u")
    assembly.add_components(m, fmu, STEP, {**PARAMETERS, "u": COMMAND})  # u also at initialization, as the .ssv
    m.connect("u.y", assembly.COMMAND)
    df = m.run(STOP, STEP, progress=False)
    m.terminate()
    return {name: df[name].to_numpy(float) for name in COMPARED}


def ecos_run(package) -> dict[str, np.ndarray]:
    ecospy = ssp.load_ecospy()
    sim = ecospy.EcosSimulation(step_size=STEP, ssp_path=str(package))
    try:
        assert sim.init(parameter_set=ssp.PARAMETER_SET)
        ids = {ours: theirs.replace(".", "::", 1) for ours, theirs in COMPARED.items()}
        n = int(round(STOP / STEP))
        out = {name: np.empty(n + 1) for name in COMPARED}
        for k in range(n + 1):
            if k:
                sim.step(1)
            for name, ident in ids.items():
                out[name][k] = sim.get_real(ident)
        assert sim.get_time() == pytest.approx(STOP, rel=1e-9)
        sim.terminate()
    finally:
        sim.free()
    return out


def test_ecos_runs_the_package_as_our_master_runs_the_components(package):
    """Ecos (ecospy from PyPI, its fixed-step algorithm: every FMU stepped from the outputs of the previous
    communication point, as our master does for FMUs) against cosim.master on cosim.assembly's wiring: the same
    scheme, so the gap is only floating-point (Ecos sums its time, our master computes t_k = k h); asserted below
    1e-6 of each signal's range."""
    ours, theirs = master_run(), ecos_run(package)
    for name in COMPARED:
        span = np.ptp(ours[name])
        assert span > 0, name
        assert ours[name].shape == theirs[name].shape, name
        gap = np.max(np.abs(ours[name] - theirs[name])) / span
        assert gap < 1e-6, (name, gap)


def test_export_command(tmp_path):
    out = tmp_path / "actuator.ssp"
    r = subprocess.run([sys.executable, "-m", "cosim", "export-ssp", "--out", str(out), "--set", "line_length=3"],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with zipfile.ZipFile(out) as z:
        assert b'name="line_length"' in z.read("resources/line_a.ssv") and b'value="3.0"' in z.read(
            "resources/line_a.ssv")
    for bad, message in ((["--set", "nope=1"], "nope not declared by any component FMU"),
                         (["--command", "2"], "--command = 2 is outside the allowed range [-1, 1]"),
                         (["--set", "line_length"], "expected NAME=VALUE")):
        r = subprocess.run([sys.executable, "-m", "cosim", "export-ssp", "--out", str(tmp_path / "x.ssp"), *bad],
                           cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert r.returncode == 2 and message in r.stderr, r.stderr
        assert not (tmp_path / "x.ssp").exists()
    r = subprocess.run([sys.executable, "-m", "cosim", "export-ssp", "--out", str(tmp_path / "x.zip")], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "ends in .ssp" in r.stderr
