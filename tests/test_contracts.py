"""Tests of cosim.contracts: the plant contract file, its aliases, and that cosim reads it instead of naming the
actuator's variables."""
from __future__ import annotations

import ast
import re
import shutil
import zipfile
from pathlib import Path

import pytest

import cosim.contracts as contracts
from cosim.contracts import ContractError, contract_for_fmu, contract_name, load_contract
from cosim.fmu_description import plant_variables

ROOT = Path(__file__).resolve().parents[1]
ACTUATOR = ROOT / "fmus" / "build" / "actuator.fmu"
CSV = contracts.CONTRACTS_DIR / "actuator.csv"


@pytest.fixture
def actuator_fmu():
    if not ACTUATOR.exists():
        pytest.fail(f"{ACTUATOR} is missing: run `make fmus` (make test does)")
    return ACTUATOR


def rows_of(path: Path) -> list[list[str]]:
    """The data rows of a contract CSV, read independently of cosim.contracts (name, causality, ..., role, ref)."""
    import csv

    lines = [line for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]
    return list(csv.reader(lines))[1:]


def test_actuator_contract_is_the_file():
    c = load_contract("actuator")
    rows = rows_of(CSV)
    assert [v.name for v in c.variables] == [r[0] for r in rows]
    assert c.commands == tuple(r[0] for r in rows if r[4] == "command")
    assert c.measured == tuple(r[0] for r in rows if r[4] == "measured")
    assert c.truth == tuple(r[0] for r in rows if r[4] == "truth")
    assert c.outputs == tuple(r[0] for r in rows if r[1] == "output")
    assert c.tracked == {r[0]: r[5] for r in rows if r[5]}
    (tracked, reference), = c.tracked.items()
    assert c.reference_unit(reference) == c.variable(tracked).unit
    assert c.aliases == {} or (contracts.CONTRACTS_DIR / "actuator_aliases.csv").exists()


def test_actuator_fmu_implements_its_contract(actuator_fmu):
    assert contract_name(actuator_fmu) == "actuator"  # no vendor annotation yet: the model identifier
    c = contract_for_fmu(actuator_fmu)
    assert c.check_fmu(plant_variables(actuator_fmu)) == []


def test_check_fmu_names_what_is_missing_or_different(actuator_fmu, tmp_path):
    text = CSV.read_text() + "nope,output,Real,N,truth,,not in the FMU,,,\n"
    (tmp_path / "actuator.csv").write_text(text.replace(",output,Real,Pa,measured,,Pressure at valve port A",
                                                        ",output,Real,bar,measured,,Pressure at valve port A", 1))
    problems = load_contract("actuator", tmp_path).check_fmu(plant_variables(actuator_fmu))
    assert any("no output 'nope'" in p for p in problems)
    assert any("'p_valve_a' is in 'Pa', the contract says 'bar'" in p for p in problems), problems
    assert len(problems) == 2


def test_vendor_annotation_names_the_contract(actuator_fmu, tmp_path):
    copy = tmp_path / "x.fmu"
    with zipfile.ZipFile(actuator_fmu) as src, zipfile.ZipFile(copy, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b"<UnitDefinitions>", b'<VendorAnnotations><Tool name="other"><Contract name="no"/>'
                                    b'</Tool><Tool name="pneumatic-lines"><Contract name="gripper3dof"/></Tool>'
                                    b"</VendorAnnotations>\n  <UnitDefinitions>", 1)
            dst.writestr(item, data)
    assert contract_name(copy) == "gripper3dof"
    with pytest.raises(ContractError, match=r"no contract for plant 'gripper3dof'.*contracts: .*actuator"):
        contract_for_fmu(copy)


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.replace("F_load,output,Real,N,measured", "F_load,output,Real,N,sensed"), ["column role", "'sensed'"]),
    (lambda t: t + "u,input,Real,1,command,,again,0,,\n", ["column name", "'u' is declared twice"]),
    (lambda t: t + "w,input,Real,1,command,,short\n", ["expected 10 columns, got 7"]),
    (lambda t: t.replace(",0,-1,1", ",zero,-1,1"), ["column start", "'zero' is not a number"]),
    (lambda t: t.replace("u,input,Real,1,command", "u,input,Real,1,measured"), ["column role", "input"]),
    (lambda t: t.replace("x_piston,output,Real,m,measured", "x_piston,output,Real,m,command"), ["column role"]),
    (lambda t: t.replace("v_piston,output,Real,m/s,truth,", "v_piston,output,Real,m/s,truth,v_ref"),
     ["column reference", "only a measured output"]),
    (lambda t: t.replace("x_piston,output,Real,m,measured,", "x_piston,output,Real,m,measured,F_ref"),
     ["clash"]),
    (lambda t: t.replace("F_load,output,Real", "F_load,output,Float"), ["column type", "'Float'"]),
    (lambda t: t.replace("name,causality,type", "name,causality,kind"), ["expected the columns"]),
])
def test_malformed_contract_names_file_line_and_column(tmp_path, edit, words):
    (tmp_path / "actuator.csv").write_text(edit(CSV.read_text()))
    with pytest.raises(ContractError) as ei:
        load_contract("actuator", tmp_path)
    msg = str(ei.value)
    assert str(tmp_path / "actuator.csv") in msg
    for w in words:
        assert w in msg, msg
    if "clash" not in words:
        assert re.search(r"actuator\.csv:\d+:", msg), msg  # the line


def test_aliases_set_every_target_unless_given(tmp_path):
    shutil.copy(CSV, tmp_path / "actuator.csv")
    (tmp_path / "actuator_aliases.csv").write_text(
        "# test aliases\nalias,targets,description\n"
        'line_length,line_a_length line_b_length,"Length of both lines, unless one is given"\n')
    c = load_contract("actuator", tmp_path)
    assert c.aliases["line_length"].targets == ("line_a_length", "line_b_length")
    assert c.expand_parameters({"line_length": 5.0, "p_supply": 6e5}) == \
        {"p_supply": 6e5, "line_a_length": 5.0, "line_b_length": 5.0}
    # an explicit target wins, whichever comes first
    for given in ({"line_length": 5.0, "line_b_length": 2.0}, {"line_b_length": 2.0, "line_length": 5.0}):
        assert c.expand_parameters(given) == {"line_a_length": 5.0, "line_b_length": 2.0}
    (tmp_path / "actuator_aliases.csv").write_text("alias,targets,description\nline_length,,none\n")
    with pytest.raises(ContractError, match=r"actuator_aliases\.csv:2: column targets"):
        load_contract("actuator", tmp_path)
    (tmp_path / "actuator_aliases.csv").write_text("alias,targets,description\na,b c,x\nd,a e,y\n")
    with pytest.raises(ContractError, match="targets the alias"):
        load_contract("actuator", tmp_path)


def test_scenario_alias_sets_its_targets(actuator_fmu, tmp_path, monkeypatch):
    """With an alias onto two parameters the FMU has today (the initial pressures of both sides): a scenario key
    that is an alias sets both, an explicit one wins, and the FMU starts from those values."""
    contracts_dir = tmp_path / "contracts"
    contracts_dir.mkdir()
    shutil.copy(CSV, contracts_dir / "actuator.csv")
    (contracts_dir / "actuator_aliases.csv").write_text(
        "alias,targets,description\np_initial,p_initial_a p_initial_b,Initial pressure of both sides\n")
    monkeypatch.setattr(contracts, "CONTRACTS_DIR", contracts_dir)
    from cosim.run import run_scenario
    from cosim.scenario import ScenarioError, load_scenario
    from test_scenario import MINIMAL, standin

    scenario = tmp_path / "sc.toml"
    scenario.write_text(MINIMAL)
    sc = load_scenario(scenario, ["p_initial=3e5", "p_initial_b=2e5", "duration=0.01"])
    assert sc.plant_parameters == {"p_initial": 3e5, "p_initial_b": 2e5}
    assert sc.fmu_parameters() == {"p_initial_b": 2e5, "p_initial_a": 3e5}
    assert sc.plant_dict()["p_initial"] == 3e5 and sc.plant_dict()["p_initial_a"] == 3e5
    r = run_scenario(sc, None, controller_factory=standin, progress=False)
    assert r.ok
    assert r.trace["plant.p_chamber_a"].iloc[0] == pytest.approx(3e5)
    assert r.trace["plant.p_chamber_b"].iloc[0] == pytest.approx(2e5)
    with pytest.raises(ScenarioError) as ei:  # the alias's value is checked against each target's range
        load_scenario(scenario, ["p_initial=1"])
    assert ei.value.key == "plant.parameters.p_initial" and "out of range" in str(ei.value)


def _string_literals(path: Path) -> list[tuple[int, str]]:
    """(line, text) of the string constants of a module, docstrings (string statements) left out."""
    tree = ast.parse(path.read_text())
    docstrings = {id(stmt.value) for node in ast.walk(tree) for field in ("body", "orelse", "finalbody")
                  if isinstance(getattr(node, field, None), list) for stmt in getattr(node, field)
                  if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant)}
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docstrings]


def test_cosim_names_no_actuator_variable():
    """The actuator's interface is written once, in its contract file: no string in cosim's code names one of its
    variables (docstrings may, as examples).  Single-letter names are left out: ``u`` is also the conventional
    input of the generic blocks in cosim.blocks (Gain, UnitDelay)."""
    c = load_contract("actuator")
    names = {v.name for v in c.variables if len(v.name) > 1} | set(c.references)
    found = []
    for path in sorted((ROOT / "cosim").glob("*.py")):
        for line, text in _string_literals(path):
            hits = names & set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", text))
            if hits:
                found.append(f"{path.name}:{line}: {text!r} names {sorted(hits)}")
    assert found == [], "\n".join(found)
