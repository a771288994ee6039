"""scenarios/herzig_disturbance.toml through the scenario machinery (python -m cosim run): the robot's task keys in
[controller], the [disturbance] load, the stiffness metrics, and the errors naming the key."""
import json
import subprocess
import sys

import pytest

from conftest import ROOT
from cosim.run import run_scenario
from cosim.scenario import ScenarioError, load_scenario

SCENARIO = ROOT / "scenarios" / "herzig_disturbance.toml"


def test_the_scenario_reports_table4s_stiffness(tmp_path):
    """Defaults: backstepping, K_cl = 1500 N/m, 50 N up: Table 4 gives 1511 N/m (within 2 %, issue 12)."""
    result = run_scenario(load_scenario(SCENARIO), tmp_path / "up", plots=False)
    assert result.ok
    m = json.loads((tmp_path / "up" / "metrics.json").read_text())["metrics"]
    assert m["stiffness_y"] == pytest.approx(1511, rel=0.02) and m["stiffness_x"] is None
    assert m["displacement_y"] == pytest.approx(50 / 1511, rel=0.02)


def test_the_cli_takes_the_task_and_the_load_from_set(tmp_path):
    out = tmp_path / "diagonal"
    run = subprocess.run([sys.executable, "-m", "cosim", "run", str(SCENARIO), "--out", str(out), "--set",
                          "controller.stiffness=3000", "--set", "disturbance.direction_deg=135", "--set",
                          "disturbance.magnitude=70.710678"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    m = json.loads((out / "metrics.json").read_text())["metrics"]
    assert m["stiffness_x"] == pytest.approx(3049, rel=0.02) and m["stiffness_y"] == pytest.approx(2857, rel=0.02)
    assert "stiffness 2857" in run.stdout or "stiffness 28" in run.stdout


@pytest.mark.parametrize("override, key", [
    ("controller.stiffness=-5", "controller.stiffness"),
    ("controller.damping=[1, 2, 3]", "controller.damping"),
    ("controller.position={type = \"spiral\"}", "controller.position"),
    ("disturbance.magnitude=-1", "disturbance.magnitude"),
    ("disturbance.nonsense=1", "disturbance.nonsense"),
    ("reference={type = \"step\", final = 1.0}", "reference"),
])
def test_bad_task_or_load_names_the_key(override, key, tmp_path):
    with pytest.raises(ScenarioError) as e:
        run_scenario(load_scenario(SCENARIO, [override]), tmp_path / "x", plots=False)
    assert e.value.key == key
