"""``--set KEY=VALUE`` overrides of a parsed scenario (the rules are in :mod:`cosim.schema`)."""

from __future__ import annotations

import copy
import os
import re
from typing import Any, Mapping, Sequence

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

from .checking import ScenarioError, close_matches, describe
from .contracts import ContractError, contract_for_fmu
from .fmu_description import plant_variables, settable_parameters
from .schema import PLANT_KEYS, TOP_KEYS, resolve_path

__all__ = ["parse_override", "apply_overrides"]

_BARE = re.compile(r"^[A-Za-z0-9_./+\-:~\[\]]*$")
_HOST_PORT = re.compile(r"^[A-Za-z0-9_.\-]+:\d+$")  # plant.address=127.0.0.1:50000 is a string, not a bad number


def parse_override(text: str) -> tuple[str, Any]:
    """``"key=value"`` -> (key, value); the value is a TOML literal, else a bare string."""
    if "=" not in text:
        raise ScenarioError("", f"--set {text!r}: expected KEY=VALUE", "--set")
    key, _, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    bad = next((i for i, ch in enumerate(text) if "\udc80" <= ch <= "\udcff"), None)
    if bad is not None:  # a byte the command line could not decode (Python keeps it as a lone surrogate)
        shown = os.fsencode(key).decode("utf-8", "backslashreplace")
        raise ScenarioError(shown, f"not UTF-8 text (byte 0x{ord(text[bad]) - 0xdc00:02x} at offset "
                                   f"{len(os.fsencode(text[:bad]))} of the argument); a scenario is UTF-8", "--set")
    if not key or any(not part for part in key.split(".")):
        raise ScenarioError(key, f"--set {text!r}: bad key", "--set")
    if raw == "":
        raise ScenarioError(key, "empty value (quote an empty string as \"\")", "--set")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if _HOST_PORT.match(raw) or (_BARE.match(raw) and not re.match(r"^[+\-]?(\d|\.\d|inf|nan)", raw)):
            value = raw  # bare word: a string
        else:
            raise ScenarioError(key, f"cannot parse {raw!r} as a TOML value (quote strings: '\"...\"')",
                                "--set") from None
    return key, value


def _plant_parameter_names(data: Mapping[str, Any]) -> list[str] | None:
    """The settable parameters and the parameter aliases of ``plant.fmu`` (None when it cannot be read)."""
    plant = data.get("plant")
    if not isinstance(plant, dict) or not isinstance(plant.get("fmu"), str):
        return None
    p = resolve_path(plant["fmu"])
    if not p.is_file():
        return None
    try:
        names = list(settable_parameters(plant_variables(p)))
    except Exception:
        return None
    try:
        names += list(contract_for_fmu(p).aliases)
    except (ContractError, OSError, KeyError, ValueError):
        pass  # the scenario's validation reports a missing contract
    return names


def apply_overrides(data: Mapping[str, Any], overrides: Sequence[str | tuple[str, Any]]) -> tuple[dict, set[str]]:
    """Apply ``--set`` overrides to a raw scenario dict; returns (new dict, dotted keys set)."""
    data = copy.deepcopy(dict(data))
    touched: set[str] = set()
    items = [parse_override(o) if isinstance(o, str) else o for o in overrides]
    # the FMU first: plant-parameter shortcuts resolve against the FMU actually used
    items.sort(key=lambda kv: 0 if kv[0] == "plant.fmu" else 1)
    for key, value in items:
        parts = key.split(".")
        if len(parts) == 1 and parts[0] not in TOP_KEYS:
            params = _plant_parameter_names(data)
            if params is None:
                raise ScenarioError(key, "not a top-level key, and the plant FMU (plant.fmu) cannot be read to "
                                         "look it up as a plant parameter", "--set")
            if parts[0] not in params:
                raise ScenarioError(key, f"unknown key: neither a top-level key nor a plant parameter"
                                         f"{close_matches(parts[0], [*TOP_KEYS, *params])}", "--set")
            parts = ["plant", "parameters", parts[0]]
        elif len(parts) == 2 and parts[0] == "plant" and parts[1] not in PLANT_KEYS:
            params = _plant_parameter_names(data)
            if params is not None and parts[1] not in params:  # a typo of a [plant] key or of a parameter
                raise ScenarioError(key, f"unknown key in [plant], nor a parameter of the plant FMU"
                                         f"{close_matches(parts[1], [*PLANT_KEYS, *params])}", "--set")
            parts = ["plant", "parameters", parts[1]]
        if parts[0] not in TOP_KEYS:
            raise ScenarioError(key, f"unknown key{close_matches(parts[0], TOP_KEYS)}", "--set")
        node = data
        for i, p in enumerate(parts[:-1]):
            nxt = node.get(p)
            if nxt is None:
                nxt = node[p] = {}
            elif not isinstance(nxt, dict):
                raise ScenarioError(".".join(parts[:i + 1]), f"is a {describe(nxt)}, not a table: cannot set "
                                                             f"{key!r}", "--set")
            node = nxt
        if parts == ["reference", "type"] and isinstance(node, dict) and node.get("type") != value:
            node.clear()  # a new kind of reference: start a fresh table
            touched.add("reference")  # everything in it now comes from --set
        node[parts[-1]] = value
        touched.add(".".join(parts))
    return data, touched
