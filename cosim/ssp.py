"""The actuator as an SSP 1.0 package: its component FMUs, their wiring and a parameter set, for other tools.

:func:`export_ssp` writes ``actuator.ssp`` (a zip, SSP 1.0 "System Structure and Parameterization"):

* ``SystemStructure.ssd``: one system ``actuator`` whose elements are the component FMUs of
  :data:`cosim.assembly.COMPONENTS` (both lines share ``resources/line.fmu``, both chambers
  ``resources/chamber.fmu``), each with the connectors of its FMU's outputs and connected inputs (SI units,
  declared in the ssd's ``Units`` from the FMUs' unit definitions; the valve command is a parameter, not a
  connector, since SSP 1.0 importers differ on system-level connectors: fmpy wants every input connector
  connected, Ecos connects only components), the connections of :func:`cosim.assembly.connections`, a default
  experiment, and a binding of the parameter set;
* ``resources/<model>.fmu``: the FMI 2.0 Co-Simulation FMUs of ``fmus/build/`` (an SSP 1.0 tool runs FMI 2.0);
* ``resources/<instance>.ssv``: the parameter set ``actuator``, one file per component instance that is given
  values, bound to it (so the names are the component's own variables): the parameters given, for every component
  that declares them, and the valve's command ``u`` (the assembly's one free input, held constant over the run).
  Per instance, because that is the binding both SSP importers tested here apply (Ecos merges the files of one
  set name into one set; fmpy's simulator takes one set with names qualified by the instance).

The same wiring is what tests/test_assembly.py co-simulates with our master (:func:`cosim.assembly.add_components`);
tests/test_ssp.py runs the package with fmpy's SSP reader and with the Ecos engine and compares.
"""
from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Mapping

from fmpy import read_model_description

from . import assembly

__all__ = ["NS", "PARAMETER_SET", "export_ssp", "ssp_parameters", "load_ecospy", "main"]

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
PARAMETER_SET = "actuator"
BUILD = Path(__file__).resolve().parents[1] / "fmus" / "build"
_BASE_UNIT_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")
_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "Enumeration": "Integer"}


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def ssp_parameters(parameters: Mapping[str, object], command: float,
                   fmu_dir: Path = BUILD) -> dict[str, dict[str, tuple[str, object]]]:
    """{instance: {variable: (SSP type, value)}}: each of ``parameters`` (component FMU names such as
    ``line_length``) for every component that declares it, and the valve's ``u`` = ``command``. A name no component
    declares is refused."""
    out: dict[str, dict[str, tuple[str, object]]] = {}
    used = set()
    for name, model in assembly.COMPONENTS:
        variables = {v.name: v for v in read_model_description(str(Path(fmu_dir) / f"{model}.fmu")).modelVariables}
        for key, value in parameters.items():
            if key in variables:
                out.setdefault(name, {})[key] = (_TYPES.get(variables[key].type, "Real"), value)
                used.add(key)
    unknown = sorted(set(parameters) - used)
    if unknown:
        raise ValueError(f"parameter(s) {', '.join(unknown)} not declared by any component FMU "
                         f"({', '.join(sorted({m for _, m in assembly.COMPONENTS}))})")
    instance, variable = assembly.COMMAND.split(".", 1)
    out.setdefault(instance, {})[variable] = ("Real", float(command))
    return out


def _ssv(values: Mapping[str, tuple[str, object]]) -> bytes:
    """One component's part of the parameter set :data:`PARAMETER_SET` (names are the component's variables)."""
    root = ET.Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": PARAMETER_SET})
    params = ET.SubElement(root, _q("ssv", "Parameters"))
    for name, (kind, value) in values.items():
        p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": name})
        text = ("true" if value else "false") if kind == "Boolean" else str(int(value)) if kind == "Integer" \
            else repr(float(value))
        ET.SubElement(p, _q("ssv", kind), {"value": text})
    return _xml(root)


def _ssd(fmu_dir: Path, stop_time: float, step: float, bound: set[str]) -> bytes:
    """The system structure; ``step`` (s) goes into the system's description (SSP 1.0 has no field for it)."""
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {"version": "1.0", "name": "actuator"})
    system = ET.SubElement(root, _q("ssd", "System"), {"name": "actuator", "description":
                           "The pneumatic actuator from its component FMUs: valve -> line -> chamber <-> cylinder "
                           "on sides A and B (pneumatic-lines, cosim/assembly.py); made for a fixed communication step of "
                           f"{step:g} s"})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    units: dict[str, object] = {}
    fed = {dst for _, dst in assembly.connections()}
    for name, model in assembly.COMPONENTS:
        md = read_model_description(str(Path(fmu_dir) / f"{model}.fmu"))
        for u in md.unitDefinitions:
            units.setdefault(u.name, u.baseUnit)
        comp = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": name, "type": "application/x-fmu-sharedlibrary", "source": f"resources/{model}.fmu"})
        connectors = ET.SubElement(comp, _q("ssd", "Connectors"))
        for v in md.modelVariables:
            if v.causality == "output" or (v.causality == "input" and f"{name}.{v.name}" in fed):
                c = ET.SubElement(connectors, _q("ssd", "Connector"), {"name": v.name, "kind": v.causality})
                ET.SubElement(c, _q("ssc", _TYPES.get(v.type, "Real")), {"unit": v.unit} if v.unit else {})
        if name in bound:
            bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
            ET.SubElement(bindings, _q("ssd", "ParameterBinding"), {"source": f"resources/{name}.ssv"})
    conns = ET.SubElement(system, _q("ssd", "Connections"))
    for src, dst in assembly.connections():
        (se, sc), (de, dc) = src.split(".", 1), dst.split(".", 1)
        ET.SubElement(conns, _q("ssd", "Connection"), {"startElement": se, "startConnector": sc,
                                                      "endElement": de, "endConnector": dc})
    unit_list = ET.SubElement(root, _q("ssd", "Units"))
    for uname, base in units.items():
        u = ET.SubElement(unit_list, _q("ssc", "Unit"), {"name": uname})
        attrs = {k: repr(getattr(base, k)) if k in ("factor", "offset") else str(getattr(base, k))
                 for k in _BASE_UNIT_KEYS if base is not None and getattr(base, k) not in (0, 0.0, None)
                 and not (k == "factor" and getattr(base, k) == 1.0)}
        ET.SubElement(u, _q("ssc", "BaseUnit"), attrs)
    ET.SubElement(root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": repr(float(stop_time))})
    return _xml(root)


def _xml(root: ET.Element) -> bytes:
    for prefix, uri in NS.items():
        ET.register_namespace(prefix, uri)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def export_ssp(out: str | os.PathLike, parameters: Mapping[str, object] | None = None, command: float = 0.4,
               fmu_dir: str | os.PathLike = BUILD, stop_time: float = 0.3, step: float = 2e-5) -> Path:
    """Write the SSP package ``out`` (atomically) and return its path. ``parameters``: component FMU names and
    values (e.g. ``{"line_length": 5.0}``); ``command``: the valve command held over the run (1); ``stop_time`` (s)
    the default experiment; ``step`` (s) the communication step it was made for (in the system's description: SSP
    1.0 has no field for it; the assembly converges at first order in it, 1e-3 of the span at 2e-5 s)."""
    fmu_dir, out = Path(fmu_dir), Path(out)
    if out.suffix != ".ssp":
        raise ValueError(f"--out = {str(out)!r}: an SSP package's name ends in .ssp")
    if not out.parent.is_dir():
        raise ValueError(f"--out = {str(out)!r}: the folder {str(out.parent)!r} does not exist")
    missing = [m for m in sorted({m for _, m in assembly.COMPONENTS}) if not (fmu_dir / f"{m}.fmu").is_file()]
    if missing:
        raise ValueError(f"no {', '.join(f'{m}.fmu' for m in missing)} in {fmu_dir} (run make fmus)")
    values = ssp_parameters(parameters or {}, command, fmu_dir)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".part", dir=out.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", _ssd(fmu_dir, stop_time, step, set(values)))
            for name, component_values in values.items():
                z.writestr(f"resources/{name}.ssv", _ssv(component_values))
            for model in sorted({m for _, m in assembly.COMPONENTS}):
                z.write(fmu_dir / f"{model}.fmu", f"resources/{model}.fmu")
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


def load_ecospy():
    """Import ecospy (the Ecos co-simulation engine). Its library needs TBB's libtbb.so.12, which the ``tbb``
    package installs into the environment's lib/ folder, off the loader's path: loaded first, by its full path."""
    import ctypes
    import sys

    lib = Path(sys.prefix) / "lib" / "libtbb.so.12"
    if lib.is_file():
        ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
    import ecospy

    return ecospy


def main(argv=None) -> int:
    """``python -m cosim export-ssp --out actuator.ssp [--set NAME=VALUE ...] [--command U] [--stop T]``."""
    import argparse
    import sys
    from .compare import tomllib

    p = argparse.ArgumentParser(prog="python -m cosim export-ssp", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="the package to write, e.g. actuator.ssp")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a component parameter (the component FMU's name, e.g. line_length=5); repeatable")
    p.add_argument("--command", type=float, default=0.4, help="valve command u, -1..1, held constant (default 0.4)")
    p.add_argument("--stop", type=float, default=0.3, help="stop time of the default experiment, s (default 0.3)")
    p.add_argument("--fmus", default=str(BUILD), help="folder of the FMI 2.0 FMUs (default fmus/build)")
    args = p.parse_args(argv)
    try:
        params = {}
        for item in args.set:
            key, sep, text = item.partition("=")
            if not sep or not key:
                raise ValueError(f"--set {item!r}: expected NAME=VALUE")
            try:
                params[key] = tomllib.loads(f"v = {text}")["v"]
            except tomllib.TOMLDecodeError:
                raise ValueError(f"--set {item!r}: {text!r} is not a number or true/false") from None
        if not -1.0 <= args.command <= 1.0:
            raise ValueError(f"--command = {args.command:g} is outside the allowed range [-1, 1]")
        if not args.stop > 0:
            raise ValueError(f"--stop = {args.stop:g} s must be > 0")
        path = export_ssp(args.out, params, args.command, args.fmus, args.stop)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB: SystemStructure.ssd, the parameter set "
          f"{PARAMETER_SET!r} in resources/*.ssv, {len({m for _, m in assembly.COMPONENTS})} FMUs)", file=sys.stderr)
    return 0
