"""The robot2dof FMU: packaging, its interface is the contract, bad parameters are refused with a message, a hand
static balance holds it at rest with sealed chambers, and it conserves air with the valves closed."""
import csv
import math
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from cosim.aliases import expand
from conftest import BUILD, ROOT, fmu, simulate
from cosim.fmu_block import FMUBlock, FMUError

D3, D6, GAMMA3, K1, K2, M, G = 0.644, 0.4775, 0.7401, 0.457, 0.25, 2.0, 9.81  # Table 3
COMMANDS = {"u_p1": 0.0, "u_n1": 0.0, "u_p2": 0.0, "u_n2": 0.0}
# a valve without centre leakage (custom table, row 1 zero): with u = 0 the chambers are sealed
SEALED = {f"valve_{c}_{k}": v for c in ("p1", "n1", "p2", "n2")
          for k, v in (("preset", 0), ("table_points", 2), ("opening[1]", 0.0), ("opening[2]", 1.0),
                       ("conductance[1]", 0.0), ("conductance[2]", 3.9e-9),
                       ("critical_ratio[1]", 0.3), ("critical_ratio[2]", 0.3))}


def test_fmu_validates_and_is_standalone():
    assert validate_fmu(str(fmu("robot2dof"))) == []
    md = read_model_description(fmu("robot2dof"))
    assert md.coSimulation is not None and md.modelExchange is not None
    so = BUILD / "robot2dof" / "binaries" / "linux64" / "robot2dof.so"
    needed = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    libraries = {line.split("[")[1].split("]")[0] for line in needed.splitlines() if "(NEEDED)" in line}
    assert libraries <= {"libc.so.6", "libm.so.6"}, libraries


def test_interface_is_the_contract_and_every_default_names_its_source():
    md = read_model_description(fmu("robot2dof"))
    variables = [v for v in md.modelVariables if v.causality in ("input", "output")]
    with open(ROOT / "fmus" / "contracts" / "robot2dof.csv", newline="") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    assert [v.name for v in variables] == [r["name"] for r in rows]
    for v, r in zip(variables, rows):
        assert (v.causality, v.unit or "1") == (r["causality"], r["unit"] or "1"), v.name
    for v in md.modelVariables:
        if v.causality == "parameter":
            assert "Default" in (v.description or ""), f"{v.name}: the description gives no source of its default"


@pytest.mark.parametrize("setting, needle", [
    ({"linkage_k2": 0.21}, "linkage_k2 = 0.21 m: the arm r2"),
    ({"linkage_k1": 0.2}, "linkage_k1 = 0.2 m: cylinder 1 length r4"),
    ({"x_c_initial": 0.6}, "(x_c_initial, y_c_initial) = (0.6, -0.005) m is outside the workspace"),
    ({"cylinder2_rod_diameter": 0.03}, "cylinder2_rod_diameter"),
    ({"valve_n1_preset": 0, "valve_n1_table_points": 2, "valve_n1_opening[2]": 0.5}, "valve_n1"),
])
def test_bad_parameters_are_rejected_at_initialization(setting, needle):
    with pytest.raises(FMUError) as e:
        FMUBlock("robot", fmu("robot2dof"), parameters=setting, outputs=["y1"]).terminate()
    assert needle in str(e.value)


def balance_pressures(p_n1, p_n2):
    """Hand statics at the pose where cylinder 1 is normal to OB (theta5 = 0, its arm about O is d6), r2 = 0.35 m:
    f1 = -M g x_c / d6, f2 = -M g cos(theta1) (tests/test_robot_linkage.py), each f = P_p S_p - P_n S_n - p_atm S_rod
    with the FMU's default areas (25 mm bore, rods 10 mm and 10.155 mm)."""
    theta1 = GAMMA3 + math.asin(D6 / D3)
    r2 = 0.35
    f = (-M * G * r2 * math.sin(theta1) / D6, -M * G * math.cos(theta1))
    S_p = math.pi / 4 * 0.025 ** 2
    S_n = (math.pi / 4 * (0.025 ** 2 - 0.010 ** 2), math.pi / 4 * (0.025 ** 2 - 0.010155 ** 2))
    p_p = [(f[i] + (p_n1, p_n2)[i] * S_n[i] + 1e5 * (S_p - S_n[i])) / S_p for i in range(2)]
    return {"p_initial_p1": p_p[0], "p_initial_n1": p_n1, "p_initial_p2": p_p[1], "p_initial_n2": p_n2,
            "x_c_initial": r2 * math.sin(theta1), "y_c_initial": -r2 * math.cos(theta1)}


FRICTIONLESS = {"cylinder_coulomb": 0.0, "cylinder_viscous": 0.0, "cylinder_stiction": 0.0}


def test_hand_static_balance_holds_the_sealed_robot_at_rest():
    """No friction (which could hold an unbalanced robot): only the balance keeps it still."""
    start = balance_pressures(5e5, 4e5)
    params = expand("robot2dof", {**SEALED, **FRICTIONLESS, **start})
    df = simulate("robot2dof", 1.0, parameters=params, inputs=COMMANDS, outputs=["x_c", "y_c", "y1"])
    assert np.abs(df["x_c"] - start["x_c_initial"]).max() < 1e-8
    assert np.abs(df["y_c"] - start["y_c_initial"]).max() < 1e-8
    assert df["y1"].iloc[0] == pytest.approx(math.sqrt(D3 ** 2 - D6 ** 2) - K1, abs=1e-12)
    # 1 % more pressure in P1 (2.4 N on the gas springs of ~6 kN/m) swings it by about a millimetre
    moved = simulate("robot2dof", 1.0, parameters=dict(params, p_initial_p1=1.01 * start["p_initial_p1"]),
                     inputs=COMMANDS, outputs=["y_c"])
    assert np.abs(moved["y_c"] - start["y_c_initial"]).max() > 2e-4


def test_sealed_chambers_conserve_air_while_the_robot_moves():
    start = balance_pressures(5e5, 4e5)
    start["p_initial_p2"] *= 1.3  # cylinder 2 pushed out: the arm oscillates on its gas springs
    df = simulate("robot2dof", 1.0, parameters={**SEALED, **start}, inputs=COMMANDS,
                  outputs=["air_mass", "y2", "v2", "T_p2"])
    assert df["v2"].abs().max() > 0.05 and np.abs(df["T_p2"] - 298.0).max() > 1.0  # it moves, the gas works
    assert np.abs(df["air_mass"] / df["air_mass"].iloc[0] - 1).max() < 1e-12  # no valve flow: mass is a constant


FMI3 = BUILD / "fmi3" / "robot2dof.fmu"
MOVING = {"u_p1": 0.3, "u_n1": -0.2, "u_p2": 0.2, "u_n2": -0.1, "F_ey": 10.0}


def test_fmi3_validates_simulates_in_both_interfaces_and_agrees_with_fmi2():
    assert validate_fmu(str(FMI3)) == []
    md = read_model_description(FMI3)
    assert md.fmiVersion == "3.0" and md.coSimulation and md.modelExchange
    for interface in ("CoSimulation", "ModelExchange"):
        result = simulate_fmu(str(FMI3), stop_time=0.05, fmi_type=interface, start_values=MOVING)
        assert all(np.all(np.isfinite(result[c])) for c in result.dtype.names), interface
    runs = [simulate_fmu(str(p), stop_time=0.1, output_interval=1e-3, start_values=MOVING)
            for p in (fmu("robot2dof"), FMI3)]
    for column in runs[0].dtype.names:
        assert np.array_equal(runs[0][column], runs[1][column]), column
    assert np.ptp(runs[0]["y_c"]) > 1e-3  # the compared run moves
    with zipfile.ZipFile(FMI3) as z:
        text = z.read("modelDescription.xml").decode()
    assert '<Annotation type="pneumatic-lines"><Contract name="robot2dof"/></Annotation>' in text
