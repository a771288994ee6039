"""Sweep files: a base scenario and the cases to run it with (TOML), resolved into validated scenarios.

::

    base = "../turkseven_mss.toml"     # the base scenario (required): absolute, relative to this file or, when
                                       #   there is no such file, to the repository (as scenario paths are)
    duration = 6.0                     # any other top-level key or table: an override for every case, keys as
                                       #   `--set` takes them (tables merge key by key: [controller.gains] ...)
    [grid]                             # the cases are every combination of these values (keys as `--set` takes
    line_length = [2.0, 5.0]           #   them, each a non-empty array)
    "reference.frequency_hz" = [0.5, 2.0]
    "controller.kind" = ["smc", "mss"]

    [[cases]]                          # and/or an explicit list of cases, each a table of `--set` keys
    reference = "step"                 #   (with a [grid]: every case of the list at every grid point)
    [[cases]]
    reference = "sine"
    "reference.frequency_hz" = 1.0

    [presets.slow_step]                # optional: named reference presets of your own (or replacing a built-in
    "reference.type" = "step"          #   one), each a table of `--set` keys, used as reference = "slow_step"
    ...

**Reference presets.** ``reference = "NAME"`` (at the top, in the grid, in a case) applies the preset ``NAME``, so a
step needs one key.  Built in, from the base scenario's reference levels (a sine ``offset + amplitude sin``: low =
offset, high = offset + amplitude; a step: low = initial, high = final), the protocol of Turkseven & Ueda's Fig. 7-8
as the demo runs it:

* ``step``: low -> high at 1.5 s, ``duration = 4``, ``window = [1.5, 4]`` (a step base: as it is);
* ``sine``: ``low + (high - low) sin(2 pi 1 Hz t)``, ``duration = 8``, ``window = [3, 8]`` (a sine base: as it is);
  the period is set with ``"reference.frequency_hz"``.

**Order.** Within a case, presets are applied first, then the top-level overrides, the grid values, the case list's
values, so that an explicit key refines a preset and a case refines the grid.  Tables at the top and in a case merge
key by key (as ``--set``); a grid value that is a table replaces that table (``"controller.gains" = [{k = 1.0},
{k = 2.0}]``).

**Errors** name the sweep file, where the value was written (``grid."reference.frequency_hz"``, ``cases[2]``,
``presets.step``) and the scenario key, in the scenario checker's words (:class:`SweepError`).  Every case is
validated (:func:`cosim.scenario.load_scenario`) before any runs; two cases that resolve to the same scenario are an
error.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

from .checking import ScenarioError, describe
from .scenario import REPO, Scenario, load_scenario
from .toml_writer import dumps_toml

__all__ = ["SweepError", "Case", "Sweep", "load_sweep", "sweep_from_dict", "builtin_presets", "SWEEP_KEYS",
           "format_value"]

SWEEP_KEYS = ("base", "grid", "cases", "presets")
"""The sweep file's own top-level keys; every other one is an override for every case."""
REFERENCE_KEY = "reference"
"""``reference = "NAME"`` selects a preset."""

STEP_TIME, STEP_DURATION, STEP_WINDOW = 1.5, 4.0, [1.5, 4.0]
"""The built-in step preset: the demo's step test (hold low, step to high at 1.5 s, evaluated from the step)."""
SINE_FREQUENCY, SINE_DURATION, SINE_WINDOW = 1.0, 8.0, [3.0, 8.0]
"""The built-in sine preset for a step base: the Turkseven scenarios' 1 Hz sine, evaluated once periodic."""


class SweepError(ValueError):
    """A sweep file that cannot be used; the message names the file, where the value is written and the key."""


@dataclass(frozen=True)
class Case:
    """One case of a sweep.

    Attributes:
        values: the swept keys as written in the sweep file and their values (the results table's columns).
        overrides: the (``--set`` key, value) pairs applied to the base, in order, presets expanded.
        origins: where each override was written (``grid."reference.frequency_hz"``), for error messages.
    """

    values: dict[str, Any]
    overrides: tuple[tuple[str, Any], ...]
    origins: tuple[str, ...]


@dataclass
class Sweep:
    """A sweep: its base scenario file and cases (see the module docstring).  :meth:`scenarios` validates them."""

    base: Path
    cases: list[Case]
    source: str = "<sweep>"
    text: str = ""
    """The sweep file as written (copied into the results directory)."""
    swept_keys: list[str] = field(default_factory=list)
    """The keys of the grid and the case list, as written, in order of appearance."""

    def scenarios(self) -> list[Scenario]:
        """Every case as a validated scenario; SweepError naming the case, where it was written and the key."""
        out = []
        for i, case in enumerate(self.cases):
            try:
                sc = load_scenario(self.base, list(case.overrides))
            except ScenarioError as e:
                raise SweepError(f"{self.source}: {_blame(case, e)}: {e}") from None
            out.append(sc)
        return out


def format_value(v: Any) -> Any:
    """A swept value as a table cell: scalars as they are, arrays and tables as their TOML literal."""
    if isinstance(v, (bool, int, float, str)):
        return v
    return dumps_toml({"v": v}).strip()[len("v = "):]


def _blame(case: Case, e: ScenarioError) -> str:
    """Where in the sweep file the key of a scenario error was written (else the case's values)."""
    for (key, _), origin in zip(case.overrides, case.origins):
        if e.key and (e.key == key or e.key.endswith("." + key) or key.startswith(e.key + ".")
                      or e.key.startswith(key + ".")):
            return origin
    values = ", ".join(f"{k} = {format_value(v)}" for k, v in case.values.items())
    return f"case {{{values}}}" if values else "the base scenario"


def _flatten(table: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """Nested tables as dotted (``--set``) keys; ``reference.type`` first, so a new reference type starts a fresh
    table before its other keys are set."""
    out: list[tuple[str, Any]] = []
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += _flatten(v, key + ".")
        else:
            out.append((key, v))
    return sorted(out, key=lambda kv: 0 if kv[0] == "reference.type" else 1)


def _reference_kind(sc: Scenario) -> str:
    return f"a {sc.reference['type']} reference" if sc.reference else "no reference"


def builtin_presets(base: Scenario) -> dict[str, list[tuple[str, Any]]]:
    """The ``step`` and ``sine`` presets for this base scenario (module docstring); empty when its reference is
    neither a step nor a sine (or the contract tracks no reference: the robot's controllers own their task)."""
    ref = base.reference or {}
    if ref.get("type") == "sine":
        low, high = ref["offset"], ref["offset"] + ref["amplitude"]
    elif ref.get("type") == "step":
        low, high = ref["initial"], ref["final"]
    else:
        return {}
    as_is = [(REFERENCE_KEY, dict(ref)), ("duration", base.duration), ("window", list(base.window))]
    step = as_is if ref["type"] == "step" else [
        (REFERENCE_KEY, {"type": "step", "initial": low, "final": high, "time": STEP_TIME}),
        ("duration", STEP_DURATION), ("window", list(STEP_WINDOW))]
    sine = as_is if ref["type"] == "sine" else [
        (REFERENCE_KEY, {"type": "sine", "offset": low, "amplitude": high - low, "frequency_hz": SINE_FREQUENCY}),
        ("duration", SINE_DURATION), ("window", list(SINE_WINDOW))]
    return {"step": step, "sine": sine}


def _table(data: Mapping[str, Any], key: str, source: str) -> dict:
    v = data.get(key, {})
    if not isinstance(v, dict):
        raise SweepError(f"{source}: {key}: expected a table, got {describe(v)}")
    return v


def _expand(pairs: Iterable[tuple[str, Any]], where: str, presets: Mapping[str, list], source: str,
            preset_error: str | None) -> tuple[list[tuple[str, Any, str]], list[tuple[str, Any, str]]]:
    """(preset overrides, other overrides) of (key, value) pairs, each with its origin."""
    first, rest = [], []
    for key, value in pairs:
        origin = f"{where}.{_quoted(key)}" if where else _quoted(key)
        if key == REFERENCE_KEY and isinstance(value, str):
            if value not in presets:
                hint = preset_error or f"the presets are {', '.join(map(repr, presets))}"
                raise SweepError(f"{source}: {origin} = {value!r}: no such reference preset ({hint})")
            first += [(k, v, f"{origin} = {value!r} (presets.{value})") for k, v in presets[value]]
        else:
            rest.append((key, value, origin))
    return first, rest


def _quoted(key: str) -> str:
    return f'"{key}"' if "." in key else key


def sweep_from_dict(data: Mapping[str, Any], base_dir: str | os.PathLike = ".", source: str = "<sweep>",
                    text: str = "") -> Sweep:
    """A sweep from its parsed TOML (``base`` relative to ``base_dir``); SweepError naming the key."""
    data = dict(data)
    if "base" not in data:
        raise SweepError(f"{source}: base: required: the base scenario file (absolute, or relative to the sweep "
                         "file)")
    if not isinstance(data["base"], str) or not data["base"].strip():
        raise SweepError(f"{source}: base: expected the path of a scenario file, got {describe(data['base'])}")
    given = Path(os.path.expanduser(data["base"]))
    tried = [given] if given.is_absolute() else [Path(base_dir) / given, REPO / given]
    base = next((p for p in tried if p.is_file()), None)
    if base is None:
        raise SweepError(f"{source}: base: file not found: {' nor '.join(map(str, tried))}")
    try:
        base_sc = load_scenario(base)
    except ScenarioError as e:
        raise SweepError(f"{source}: base: the base scenario is not valid: {e}") from None

    grid = _table(data, "grid", source)
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise SweepError(f"{source}: grid.{_quoted(k)}: expected a non-empty array of values, got {describe(v)}")
    cases = data.get("cases", [])
    if not isinstance(cases, list) or not all(isinstance(c, dict) for c in cases):
        raise SweepError(f"{source}: cases: expected an array of tables ([[cases]]), got {describe(cases)}")
    for i, c in enumerate(cases):
        if not c:
            raise SweepError(f"{source}: cases[{i}]: an empty case; give at least one key")
    presets: dict[str, list[tuple[str, Any]]] = dict(builtin_presets(base_sc))
    preset_error = None if presets else (f"the built-in presets need a step or sine reference in the base, which "
                                         f"has {_reference_kind(base_sc)}; define [presets.NAME]")
    for name, table in _table(data, "presets", source).items():
        if not isinstance(table, dict) or not table:
            raise SweepError(f"{source}: presets.{name}: expected a table of scenario keys, got {describe(table)}")
        presets[name] = _flatten(table)
    common = _flatten({k: v for k, v in data.items() if k not in SWEEP_KEYS})

    listed_cases = [dict(_flatten(c)) for c in cases]
    swept: list[str] = list(grid)
    for c in listed_cases:
        swept += [k for k in c if k not in swept]
    points = [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())] or [{}]
    out: list[Case] = []
    for point in points:
        for i, listed in enumerate(listed_cases or [{}]):
            pre_c, rest_c = _expand(common, "", presets, source, preset_error)
            pre_g, rest_g = _expand(point.items(), "grid", presets, source, preset_error)
            pre_l, rest_l = _expand(listed.items(), f"cases[{i}]", presets, source, preset_error)
            ordered = [*pre_c, *pre_g, *pre_l, *rest_c, *rest_g, *rest_l]
            values = {**point, **listed}
            out.append(Case({k: values[k] for k in swept if k in values},
                            tuple((k, v) for k, v, _ in ordered), tuple(o for _, _, o in ordered)))
    return Sweep(base=base, cases=out, source=source, text=text, swept_keys=swept)


def load_sweep(path: str | os.PathLike) -> Sweep:
    """Read and check a sweep file (UTF-8 TOML; module docstring); SweepError naming the key."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as e:
        raise SweepError(f"{path}: cannot read the sweep file: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise SweepError(f"{path}: not UTF-8 text (offset {e.start}); a sweep file is TOML, and TOML is UTF-8") \
            from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: invalid TOML: {e}") from None
    return sweep_from_dict(data, path.parent, str(path), text)


def cases_table(sweep: Sweep) -> list[dict[str, Any]]:
    """The cases' swept values as rows (as written)."""
    return [{k: format_value(v) for k, v in c.values.items()} for c in sweep.cases]


def check_distinct(sweep: Sweep, keys: Sequence[str]) -> None:
    """SweepError when two cases resolve to the same scenario (same key)."""
    seen: dict[str, int] = {}
    for i, k in enumerate(keys):
        if k in seen:
            a, b = sweep.cases[seen[k]].values, sweep.cases[i].values
            raise SweepError(f"{sweep.source}: cases {seen[k]} ({_describe(a)}) and {i} ({_describe(b)}) resolve to "
                             "the same scenario; remove the duplicate")
        seen[k] = i


def _describe(values: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {format_value(v)}" for k, v in values.items()) or "no swept key"
