"""Component parameter lists instantiated under a prefix (fmus/fmi/components.h), the actuator's aliases
(fmus/contracts/actuator_aliases.csv, cosim.aliases), the struct layouts and constants generated from the C headers
(fmus/build/layout.json, cosim.cstructs), and the actuator's interface generated from its contract."""
import copy
import csv
import ctypes
import math

import numpy as np
import pytest
from fmpy import read_model_description

from conftest import fmu, simulate
from cosim.aliases import CONTRACTS, aliases, expand
from cosim.cstructs import constant

R, T0, P_ATM = constant("AIR_GAS_CONSTANT"), 293.15, 101325.0


def declared(name):
    return {v.name: v for v in read_model_description(fmu(name)).modelVariables}


def same_declaration(a, b):
    return (a.type, a.causality, a.variability, a.unit, a.start, a.min, a.max) == \
        (b.type, b.causality, b.variability, b.unit, b.start, b.min, b.max)


@pytest.mark.parametrize("component, instances", [("line", ["line_a", "line_b"]),
                                                  ("chamber", ["chamber_a", "chamber_b"]),
                                                  ("valve", ["valve"]), ("cylinder", ["cylinder"])])
def test_one_list_serves_the_component_fmu_and_every_instance(component, instances):
    """The component FMU keeps its unprefixed names (line_length); each actuator instance has the same
    declaration under its own prefix (line_a_length), and no other name of the list."""
    own, actuator = declared(component), declared("actuator")
    names = [n for n, v in own.items() if v.causality == "parameter" and n.startswith(component + "_")]
    assert len(names) >= 3
    for name in names:
        for instance in instances:
            twin = instance + name[len(component):]
            assert twin in actuator, twin
            assert same_declaration(own[name], actuator[twin]), twin
        if instances != [component]:
            assert name not in actuator, f"{name}: the actuator exposes per-instance names only"


def test_every_alias_names_equal_targets_of_the_actuator():
    table, actuator = aliases("actuator"), declared("actuator")
    assert {"line_length", "line_diameter", "line_segments", "chamber_heat_model"} <= set(table)
    for alias in table.values():
        assert alias.name not in actuator, f"{alias.name} is an FMU variable, not an alias"
        first = actuator[alias.targets[0]]
        for target in alias.targets:
            assert target in actuator, target
            assert same_declaration(first, actuator[target]), target


def test_an_alias_sets_each_target_not_given_its_own_value_whatever_the_order():
    both = {"line_a_length": 5.0, "line_b_length": 5.0}
    assert expand("actuator", {"line_length": 5.0}) == both
    one = {"line_a_length": 2.0, "line_b_length": 5.0}
    assert expand("actuator", {"line_length": 5.0, "line_a_length": 2.0}) == one
    assert expand("actuator", {"line_a_length": 2.0, "line_length": 5.0}) == one
    assert expand("actuator", {"p_supply": 7e5}) == {"p_supply": 7e5}
    assert expand("line", {"line_length": 5.0}) == {"line_length": 5.0}  # the line FMU has no aliases


def test_each_line_instance_has_its_own_length_and_grid():
    """Line A 2 m of 20 cells, line B 8 m of 40 cells: the air mass at rest is p V / (R T) of each part, and a
    pressure step crosses each line in its own L / c (adiabatic sound speed, within the bounds of tests/test_line.py)."""
    L_a, L_b, D = 2.0, 8.0, 0.004
    grid = {"line_a_length": L_a, "line_a_segments": 20, "line_b_length": L_b, "line_b_segments": 40}
    at_rest = simulate("actuator", 1e-3, 1e-3, grid, {"u": 0.0}, ["air_mass"])
    bore, rod, stroke, dead = 0.024, 0.00635, 0.16, 2e-6  # defaults of components.h
    A_a, A_b = math.pi * bore ** 2 / 4, math.pi * (bore ** 2 - rod ** 2) / 4
    volume = math.pi * D ** 2 / 4 * (L_a + L_b) + 2 * dead + A_a * 0.08 + A_b * (stroke - 0.08)
    assert at_rest.air_mass.iloc[0] == pytest.approx(P_ATM * volume / (R * T0), rel=1e-12)
    c = math.sqrt(1.4 * R * T0)
    for u, side, length in [(1.0, "a", L_a), (-1.0, "b", L_b)]:
        df = simulate("actuator", 1.5 * length / c, 1e-4, grid, {"u": u}, [f"p_chamber_{side}"])
        arrival = df.index[np.argmax(df[f"p_chamber_{side}"].values > P_ATM + 2000)]
        assert 0.94 < arrival / (length / c) < 1.08, side  # the bound of tests/test_line.py


def test_ctypes_structures_reproduce_the_c_layout():
    """cosim.cstructs builds every struct of fmus/build/layout.json and checks offsets and size against C."""
    from cosim import cstructs

    for name, spec in cstructs.layout()["structs"].items():
        cls = cstructs.structure(name)
        assert ctypes.sizeof(cls) == spec["size"]
        assert [f[0] for f in cls._fields_] == [f["name"] for f in spec["fields"]]


def test_a_field_missing_from_the_layout_is_refused():
    from cosim import cstructs

    structs = copy.deepcopy(cstructs.layout()["structs"])
    del structs["CylinderParams"]["fields"][1]  # rod_diameter: every field after it moves
    with pytest.raises(ValueError, match="CylinderParams.stroke: ctypes offset 8 != C offset 16"):
        cstructs.structure_from("CylinderParams", structs["CylinderParams"])
    del structs["LoadParams"]["fields"][-1]
    with pytest.raises(ValueError, match="LoadParams: ctypes size 24 != C size 32"):
        cstructs.structure_from("LoadParams", structs["LoadParams"])


def test_constants_are_the_headers_physics():
    # R_universal / M of dry air; the header gives it to 0.01 J/(kg K)
    assert constant("AIR_GAS_CONSTANT") == pytest.approx(8.314462618 / 0.0289647, abs=0.01)
    assert constant("VALVE_CONDUCTANCE_UNIT") == pytest.approx(1e-3 / 1e5, rel=1e-15)  # dm3/(s bar) in m3/(s Pa)
    assert constant("VALVE_TABLE_MAX") == len([v for v in declared("valve") if v.startswith("valve_opening[")])


def test_valve_tables_in_the_fmu_equal_the_csv_in_si_units():
    """The FMU's default table (generated from models/valves/enfield_lh05.csv with the header's unit) is the
    controllers' table (the same CSV, the same unit through layout.json), bit for bit."""
    from controllers.valve_table import ValveTable

    table, valve = ValveTable(), declared("valve")
    for i, C in enumerate(table.conductance, start=1):
        assert float(valve[f"valve_conductance[{i}]"].start) == C


def test_the_actuator_interface_is_generated_from_its_contract():
    """fmus/contracts/actuator.csv -> fmus/build/contract_actuator.h -> the FMU's inputs and outputs, in order."""
    rows = csv.DictReader(line for line in (CONTRACTS / "actuator.csv").open() if not line.startswith("#"))
    contract = [(r["name"], r["causality"], r["unit"], r["description"]) for r in rows]
    md = read_model_description(fmu("actuator"))
    interface = [(v.name, v.causality, v.unit or "1", v.description) for v in md.modelVariables
                 if v.causality in ("input", "output")]
    assert interface == contract
