"""Plant contracts: a plant's interface, declared once in ``fmus/contracts/<plant>.csv``, read by everything else.

The contract file has one row per input or output of the plant (columns ``name, causality, type, unit, role,
reference, description``; ``#`` lines are comments).  ``role`` is one of

* ``command``    -- an input a controller writes (the actuator's valve command);
* ``measured``   -- an output a rig's sensor reads; controllers may read it (through the sensor block);
* ``truth``      -- an output the simulated plant knows and a rig may not; metrics use it;
* ``diagnostic`` -- for plots and checks;
* ``port``       -- an input or output connecting a component FMU to its neighbour (valve, line, chamber,
  cylinder: the assembly wires them);
* ``disturbance`` -- an input no controller writes, driven by the scenario's ``[disturbance]``
  (:mod:`cosim.disturbance`): the 2-DOF robot's external force on the end effector.

Optional columns ``start, min, max`` give an input's start value and documented range.

``reference`` names the reference signal of a measured output a controller tracks (``F_load`` -> ``F_ref``); on a
disturbance input, the output it displaces (``F_ex`` -> ``x_c``), whose displacement measures the stiffness the
plant shows under it (:func:`cosim.metrics.disturbance_metrics`).

Parameter aliases (``fmus/contracts/<plant>_aliases.csv``, optional; columns ``alias, targets, description``, the
targets separated by spaces) keep a plant's short parameter names working once its components have one parameter
per instance: ``line_length`` -> ``line_a_length line_b_length``.  The rule (:meth:`Contract.expand_parameters`):
**an alias sets every one of its targets, except a target that is given explicitly**, whatever the order they are
given in; so ``line_length = 5`` with ``line_b_length = 2`` gives line A 5 m and line B 2 m.

Which contract an FMU implements: the ``<Contract name="..."/>`` element under ``<VendorAnnotations><Tool
name="pneumatic-lines">`` (FMI 3.0: ``<Annotations><Annotation type="pneumatic-lines">``) of its
modelDescription.xml, else its model identifier (:func:`contract_name`).
"""

from __future__ import annotations

import csv
import functools
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping
from xml.etree import ElementTree

__all__ = ["CONTRACTS_DIR", "ROLES", "ContractError", "ContractNotFound", "ContractVariable", "Alias", "Contract", "load_contract",
           "contract_name", "contract_for_fmu"]

CONTRACTS_DIR = Path(__file__).resolve().parents[1] / "fmus" / "contracts"
ROLES = ("command", "measured", "truth", "diagnostic", "port", "disturbance")
INPUT_ROLES = ("command", "port", "disturbance")
COLUMNS = ("name", "causality", "type", "unit", "role", "reference", "description")
OPTIONAL_COLUMNS = ("start", "min", "max")
"""Of an input: where the FMU starts and the documented range (fmus/fmi/contract_header.awk); empty for outputs."""
ALIAS_COLUMNS = ("alias", "targets", "description")
TOOL = "pneumatic-lines"
"""The tool name under which an FMU's modelDescription.xml declares its contract."""

# The contract's types are FMI 2.0 names; an FMI 3.0 FMU implements them with these.
_FMI3_TYPES = {"Real": ("Float64", "Float32"), "Integer": ("Int32", "Int64", "Int16", "Int8", "UInt64", "UInt32",
                                                          "UInt16", "UInt8"), "Boolean": ("Boolean",)}


class ContractError(ValueError):
    """A contract file that cannot be used; the message names the file, the line and the column."""


class ContractNotFound(ContractError):
    """No contract file for that plant; the message lists the contracts there are."""


@dataclass(frozen=True)
class ContractVariable:
    """One input or output of a plant contract (units SI, as in the FMU's model description)."""

    name: str
    causality: str  # input | output
    type: str  # Real | Integer | Boolean (FMI 2.0 names)
    unit: str
    role: str  # one of ROLES
    reference: str = ""  # the reference signal of a tracked output, else ""
    description: str = ""
    start: float | None = None  # of an input
    min: float | None = None
    max: float | None = None


@dataclass(frozen=True)
class Alias:
    """A parameter name that sets several parameters of the plant (one per component instance)."""

    name: str
    targets: tuple[str, ...]
    description: str = ""


@dataclass(frozen=True)
class Contract:
    """A plant's interface; see the module docstring."""

    plant: str
    variables: tuple[ContractVariable, ...]
    aliases: Mapping[str, Alias] = field(default_factory=dict)
    source: str = ""

    def names(self, role: str | None = None, causality: str | None = None) -> tuple[str, ...]:
        """Names of the variables with that role and/or causality, in file order."""
        return tuple(v.name for v in self.variables
                     if (role is None or v.role == role) and (causality is None or v.causality == causality))

    def variable(self, name: str) -> ContractVariable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(f"the {self.plant} contract has no variable {name!r}")

    @property
    def commands(self) -> tuple[str, ...]:
        """The inputs a controller writes."""
        return self.names("command", "input")

    @property
    def outputs(self) -> tuple[str, ...]:
        """Every output, in file order."""
        return self.names(causality="output")

    @property
    def measured(self) -> tuple[str, ...]:
        return self.names("measured", "output")

    @property
    def truth(self) -> tuple[str, ...]:
        return self.names("truth", "output")

    @property
    def disturbances(self) -> tuple[str, ...]:
        """The inputs the scenario's disturbance drives."""
        return self.names("disturbance", "input")

    @property
    def displaced(self) -> dict[str, str]:
        """{disturbance input: the output it displaces}."""
        return {v.name: v.reference for v in self.variables if v.reference and v.role == "disturbance"}

    @property
    def tracked(self) -> dict[str, str]:
        """{tracked output: its reference signal}."""
        return {v.name: v.reference for v in self.variables if v.reference and v.role == "measured"}

    @property
    def references(self) -> tuple[str, ...]:
        return tuple(self.tracked.values())

    def reference_unit(self, reference: str) -> str:
        """The unit of a reference signal: its tracked output's."""
        for v in self.variables:
            if v.reference == reference:
                return v.unit
        raise KeyError(f"the {self.plant} contract has no reference {reference!r}")

    def check_fmu(self, variables: Mapping[str, Any]) -> list[str]:
        """What an FMU lacks to implement this contract.

        ``variables``: the FMU's variables by name, objects with ``causality``, ``type`` and ``unit`` (e.g.
        :class:`cosim.fmu_description.PlantVariable`); FMI 3.0 type names are accepted for the contract's FMI 2.0
        ones.  Returns one readable problem per missing or mismatching variable (empty: it implements it).
        """
        problems = []
        for c in self.variables:
            v = variables.get(c.name)
            if v is None:
                problems.append(f"no {c.causality} {c.name!r} ({c.role}, {c.unit or 'no unit'})")
                continue
            if v.causality != c.causality:
                problems.append(f"{c.name!r} has causality {v.causality!r}, the contract says {c.causality!r}")
            if v.type != c.type and v.type not in _FMI3_TYPES.get(c.type, ()):
                problems.append(f"{c.name!r} is {v.type}, the contract says {c.type}")
            if (v.unit or "") != (c.unit or "") and not (c.unit == "1" and not v.unit):
                problems.append(f"{c.name!r} is in {v.unit or 'no unit'!r}, the contract says {c.unit!r}")
        return problems

    def expand_parameters(self, parameters: Mapping[str, Any]) -> dict[str, Any]:
        """``parameters`` with every alias replaced by its targets (a target given explicitly wins)."""
        out = {k: v for k, v in parameters.items() if k not in self.aliases}
        for name, value in parameters.items():
            if name in self.aliases:
                for target in self.aliases[name].targets:
                    out.setdefault(target, value)
        return out


def _rows(path: Path, columns: tuple[str, ...],
          optional: tuple[str, ...] = ()) -> Iterable[tuple[int, dict[str, str]]]:
    """(line number, row) of a CSV file whose header is ``columns`` (then, optionally, ``optional``); ``#`` lines
    are comments."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ContractError(f"{path}: cannot read the contract: {e}") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), 1) if line.strip() and not line.startswith("#")]
    if not lines:
        raise ContractError(f"{path}: empty contract file")
    header_line, header = lines[0]
    names = tuple(next(csv.reader([header])))
    if names[:len(columns)] != columns or names[len(columns):] != optional[:len(names) - len(columns)]:
        expected = ",".join(columns) + (f"[,{','.join(optional)}]" if optional else "")
        raise ContractError(f"{path}:{header_line}: expected the columns {expected}, got {header!r}")
    for n, line in lines[1:]:
        cells = next(csv.reader([line]))
        if len(cells) != len(names):
            raise ContractError(f"{path}:{n}: expected {len(names)} columns, got {len(cells)}")
        yield n, dict(zip(names, (c.strip() for c in cells)))


def _number(where: str, column: str, text: str) -> float | None:
    if not text:
        return None
    try:
        return float(text)
    except ValueError:
        raise ContractError(f"{where}: column {column}: {text!r} is not a number") from None


def _read_variables(path: Path) -> tuple[ContractVariable, ...]:
    out: list[ContractVariable] = []
    for n, row in _rows(path, COLUMNS, OPTIONAL_COLUMNS):
        where = f"{path}:{n}"
        if not all(part.isidentifier() for part in row["name"].split(".")):
            raise ContractError(f"{where}: column name: {row['name']!r} is not a variable name")
        if any(v.name == row["name"] for v in out):
            raise ContractError(f"{where}: column name: {row['name']!r} is declared twice")
        if row["causality"] not in ("input", "output"):
            raise ContractError(f"{where}: column causality: {row['causality']!r} is not input or output")
        if row["type"] not in _FMI3_TYPES:
            raise ContractError(f"{where}: column type: {row['type']!r} is not one of {', '.join(_FMI3_TYPES)}")
        if row["role"] not in ROLES:
            raise ContractError(f"{where}: column role: {row['role']!r} is not one of {', '.join(ROLES)}")
        if (row["role"] in INPUT_ROLES) != (row["causality"] == "input") and row["role"] != "port":
            raise ContractError(f"{where}: column role: an input is a command, a port or a disturbance, an output "
                                f"is none of them, got {row['causality']} {row['role']}")
        if row["reference"] and (row["role"] not in ("measured", "disturbance")
                                 or not row["reference"].isidentifier()):
            raise ContractError(f"{where}: column reference: only a measured output (its reference signal) and a "
                                f"disturbance input (the output it displaces) have one, named like a variable (got "
                                f"{row['reference']!r} on a {row['role']} {row['causality']})")
        numbers = {c: _number(where, c, row.pop(c, "")) for c in OPTIONAL_COLUMNS}
        out.append(ContractVariable(**row, **numbers))
    names = {v.name for v in out}
    for v in out:
        if v.role == "disturbance" and v.reference and v.reference not in {o.name for o in out if o.causality == "output"}:
            raise ContractError(f"{path}: disturbance {v.name!r} displaces {v.reference!r}, which is not an output")
    refs = [v.reference for v in out if v.reference and v.role == "measured"]
    clash = sorted({r for r in refs if r in names or refs.count(r) > 1})
    if clash:
        raise ContractError(f"{path}: reference signal(s) {clash} clash with a variable or another reference")
    return tuple(out)


def _read_aliases(path: Path, variables: tuple[ContractVariable, ...]) -> dict[str, Alias]:
    aliases: dict[str, Alias] = {}
    interface = {v.name for v in variables}
    for n, row in _rows(path, ALIAS_COLUMNS):
        where = f"{path}:{n}"
        name, targets = row["alias"], tuple(row["targets"].split())
        if not name.isidentifier():
            raise ContractError(f"{where}: column alias: {name!r} is not a parameter name")
        if name in aliases or name in interface:
            raise ContractError(f"{where}: column alias: {name!r} is declared twice or is an interface variable")
        if not targets or any(not t.isidentifier() or t == name for t in targets):
            raise ContractError(f"{where}: column targets: expected parameter names separated by spaces, "
                                f"got {row['targets']!r}")
        aliases[name] = Alias(name, targets, row["description"])
    for a in aliases.values():
        nested = [t for t in a.targets if t in aliases]
        if nested:
            raise ContractError(f"{path}: alias {a.name!r} targets the alias(es) {nested}: list the parameters")
    return aliases


@functools.lru_cache(maxsize=16)
def _load(path: str, mtime: float, aliases_path: str, aliases_mtime: float) -> Contract:
    p = Path(path)
    variables = _read_variables(p)
    aliases = _read_aliases(Path(aliases_path), variables) if aliases_path else {}
    return Contract(plant=p.stem, variables=variables, aliases=aliases, source=path)


def load_contract(plant: str, directory: str | os.PathLike | None = None) -> Contract:
    """The contract of ``plant``: ``directory/<plant>.csv`` (default :data:`CONTRACTS_DIR`) and, when it exists,
    ``<plant>_aliases.csv``.

    Raises ContractError (no such contract: the message lists the contracts there are; a malformed file: file,
    line and column).  Cached until a file changes.
    """
    directory = Path(CONTRACTS_DIR if directory is None else directory)
    path = directory / f"{plant}.csv"
    if not path.is_file():
        have = sorted(p.stem for p in directory.glob("*.csv") if not p.stem.endswith("_aliases"))
        raise ContractNotFound(f"no contract for plant {plant!r}: {path} does not exist "
                            f"(contracts: {', '.join(have) or 'none'})")
    aliases = directory / f"{plant}_aliases.csv"
    has_aliases = aliases.is_file()
    return _load(str(path), path.stat().st_mtime, str(aliases) if has_aliases else "",
                 aliases.stat().st_mtime if has_aliases else 0.0)


def contract_name(fmu: str | os.PathLike) -> str:
    """The contract an FMU declares (VendorAnnotations, see the module docstring), else its model identifier
    (read once per file version)."""
    path = os.path.abspath(os.fspath(fmu))
    st = os.stat(path)
    return _contract_name(path, st.st_mtime, st.st_size)


@functools.lru_cache(maxsize=16)
def _contract_name(fmu: str, mtime: float, size: int) -> str:
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    tools = [(t, "name") for t in root.iterfind("VendorAnnotations/Tool")] + \
        [(t, "type") for t in root.iterfind("Annotations/Annotation")]  # FMI 2.0, FMI 3.0
    for tool, key in tools:
        if tool.get(key) == TOOL:
            element = tool.find("Contract")
            if element is not None and element.get("name"):
                return element.get("name")
    for kind in ("CoSimulation", "ModelExchange"):
        element = root.find(kind)
        if element is not None and element.get("modelIdentifier"):
            return element.get("modelIdentifier")
    return root.get("modelName", "")


def contract_for_fmu(fmu: str | os.PathLike, directory: str | os.PathLike | None = None) -> Contract:
    """The contract an FMU implements (:func:`contract_name`, :func:`load_contract`)."""
    return load_contract(contract_name(fmu), directory)
