"""The compiled controllers (controllers/native/, fmus/build/libcontrollers.so): equivalence with the Python
implementation they replaced, the registry, the layering of the controllers package, per-side line data.

Stored reference (tests/data/controllers_reference*.{json,csv}): the inputs and outputs of the Python
controllers of commit 02af9e5 (before the C port), 300 samples (0.3 s at 1 kHz) of six closed loops on
actuator.fmu: both controllers, 2/5/7.25/10 m, a 5 -> 20 N step at 0.15 s from charged lines and a 2 Hz sine from
vented ones (valve saturation, the dead band, the filling transient), and every option that changes the
arithmetic (inertia_terms, line_inertia, leak_compensation, the three observer friction laws, observer_substeps).
Inputs are stored to 17 significant digits (exact), outputs to 12.  Replayed into the C controllers (open loop:
the same sensor values in, no plant), the outputs agree with the Python ones to 1.4e-12 of each signal's span
(measured when the C version was written, on these and six longer sequences of 3-5 s).
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from controllers.common import plant_from_dict
from controllers.estimators import LineObserver, StandardModelEstimator
from controllers.mss import MultipleSurfaceController
from controllers.smc import StandardSMC

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
CLASSES = {"smc": StandardSMC, "mss": MultipleSurfaceController}
CASES = json.loads((DATA / "controllers_reference.json").read_text())

# Band: |C - Python| <= REL * (span + max |value|) of each output over the case.  The stored 12 significant
# digits are exact to 5e-13 of the value; the C and Python arithmetic differ in the order of a few operations
# (1.4e-12 of the span measured).  1e-9 leaves a factor ~1000 for other compilers and libm versions (last-bit
# differences carried by the controllers' integrators over 300 samples); a real change of the law is far
# outside it (test_reference_comparison_detects_a_change: a gain changed by 1 part in 1e6).
REL = 1e-9


def replay(kind: str, case: dict, gains_change: dict | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(stored outputs, C outputs) of one case, the stored inputs replayed into the C controller."""
    table = pd.read_csv(DATA / f"controllers_reference_{kind}.csv")
    rows = table[table["case"] == case["name"]]
    cls = CLASSES[kind]
    gains = {**cls.paper_options(), **case["gains"], **(gains_change or {})}
    ctrl = cls(case["plant"], gains, case["sample_time"])
    ctrl.reset()
    ins = rows[[f"in.{n}" for n in ctrl.input_names]].to_numpy()
    out_names = [c[4:] for c in rows.columns if c.startswith("out.")]
    outs = []
    for k, x in enumerate(ins):
        o = ctrl.step(k * case["sample_time"], dict(zip(ctrl.input_names, x)))
        outs.append([o[n] for n in out_names])
    return (pd.DataFrame(rows[[f"out.{n}" for n in out_names]].to_numpy(), columns=out_names),
            pd.DataFrame(outs, columns=out_names))


def deviation(stored: pd.DataFrame, new: pd.DataFrame) -> pd.Series:
    """Largest |new - stored| per output, as a fraction of the band REL * (span + max |value|)."""
    band = REL * (stored.max() - stored.min() + stored.abs().max())
    return (new - stored).abs().max() / band


@pytest.mark.parametrize("name", sorted(CASES))
def test_c_controllers_reproduce_the_python_reference(name):
    case = dict(CASES[name], name=name)
    stored, new = replay(case["kind"], case)
    dev = deviation(stored, new)
    assert (dev <= 1.0).all(), dev.to_dict()
    # the reference is not trivial: the command moves, and in some cases it saturates or sits in the dead band
    assert stored["u"].max() - stored["u"].min() > 0.05


def test_reference_comparison_detects_a_change():
    name = "mss_10m_step"
    case = dict(CASES[name], name=name)
    stored, new = replay("mss", case, {"kp1": case["gains"]["kp1"] * (1 + 1e-6)})
    assert deviation(stored, new).max() > 10.0
    name = "smc_10m_step"
    case = dict(CASES[name], name=name)
    stored, new = replay("smc", case, {"lambda": case["gains"]["lambda"] * (1 + 1e-6)})
    assert deviation(stored, new).max() > 10.0


def test_registry_finds_both_controllers_by_plant_and_kind():
    from cosim.registry import controller_class, kinds

    assert kinds("actuator") == ["mss", "smc"]
    for kind, cls in CLASSES.items():
        assert controller_class("actuator", kind) is cls
        assert cls.plant == "actuator" and cls.kind == kind and cls.description
        gains = cls.default_gains({"line_length": 5.0}, 1e-3)
        # the default gains are complete and valid: the constructor takes them as they are
        assert set(gains) == {s.name for s in cls.gain_specs(1e-3)}
        assert cls({"line_length": 5.0}, gains).gains == gains
        # every gain is declared with a unit, a range and a description (what a tuner may set)
        for s in cls.gain_specs(1e-3):
            assert s.unit and s.description and s.lo <= s.hi


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """(module, names) of every import in a file; relative imports of the controllers package as 'controllers.x'."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                module = "controllers." + module if module else "controllers"
            out.append((module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
    return out


def test_controllers_package_layering():
    """common <- tuning <- the controller classes; no module takes a private name of another; of cosim the
    controllers import only the Block base, the plant's alias rule and the C layouts (none of which imports a
    controller: cosim never imports controllers)."""
    allowed = {  # module -> the controllers modules it may import
        "clib": set(), "valve_table": {"clib"}, "common": {"clib", "valve_table"},
        "native_lib": {"common"}, "estimators": {"common", "native_lib"}, "tuning": {"common", "valve_table"},
        "smc": {"tuning", "native_lib"}, "mss": {"tuning", "native_lib"},
    }
    files = sorted((ROOT / "controllers").glob("*.py"))
    assert {f.stem for f in files} - {"__init__"} == set(allowed)
    for f in files:
        for module, names in _imports(f):
            if module.startswith("controllers."):
                assert module.split(".")[1] in allowed[f.stem], (f.name, module)
                assert not any(n.startswith("_") for n in names), (f.name, module, names)
            if module.startswith("cosim"):
                assert module in ("cosim.blocks", "cosim.aliases", "cosim.cstructs"), (f.name, module)


def test_line_length_sets_both_sides_and_each_side_has_its_own_line():
    both = plant_from_dict({"line_length": 7.0})
    assert both.line_length == (7.0, 7.0)
    mixed = plant_from_dict({"line_length": 7.0, "line_b_length": 3.0, "line_a_diameter": 0.003})
    assert mixed.line_length == (7.0, 3.0) and mixed.line_diameter == (0.003, 0.004)
    # the estimators run each side with its own line: side A of a (10 m, 2 m) actuator is side A of (10 m, 10 m)
    rng = np.random.default_rng(3)
    n = 400
    pva = 4.5e5 + np.cumsum(rng.normal(0, 500, n))
    pvb = 4.6e5 + np.cumsum(rng.normal(0, 500, n))
    x = 0.08 + 0.01 * np.sin(np.linspace(0, 6, n))
    u = np.clip(np.cumsum(rng.normal(0, 0.05, n)), -1, 1)

    def run(estimator_cls, a, b):
        est = estimator_cls(plant_from_dict({"line_a_length": a, "line_b_length": b}))
        out = []
        for k in range(n):
            if estimator_cls is LineObserver:
                est.advance(pva[k], pvb[k], x[k], 1e-3)
                out.append(est.pressures(x[k]))
            else:
                out.append(est.advance(u[k], pva[k], pvb[k], x[k], 1e-3))
        return np.array(out)

    for cls in (LineObserver, StandardModelEstimator):
        mixed, long, short = run(cls, 10.0, 2.0), run(cls, 10.0, 10.0), run(cls, 2.0, 2.0)
        assert np.array_equal(mixed[:, 0], long[:, 0]) and np.array_equal(mixed[:, 1], short[:, 1])
        assert np.max(np.abs(long[:, 1] - short[:, 1])) > 100.0  # Pa: the line length matters
    # a controller with line_length = L is the controller with both sides at L (bit for bit)
    inputs = {"F_ref": 10.0, "p_valve_a": 4.6e5, "p_valve_b": 4.5e5, "x_piston": 0.081, "F_load": 8.0}
    for cls in CLASSES.values():
        a, b = cls({"line_length": 5.0}), cls({"line_a_length": 5.0, "line_b_length": 5.0})
        assert [a.step(0.0, inputs), a.step(1e-3, inputs)] == [b.step(0.0, inputs), b.step(1e-3, inputs)]
