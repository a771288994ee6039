"""A sweep's results directory: one result directory per case, the tidy table rebuilt from them, a lock.

::

    DIR/sweep.toml               the sweep file as given
    DIR/<case>/metrics.json      one case (cosim.run's result directory, written as a whole), with its
    DIR/<case>/scenario.toml     record under "sweep_case": key, index, swept values as written
    DIR/<case>/trace.csv, *.png  when asked (--traces, --plots)
    DIR/results.csv              one row per case (:func:`results_frame`), rebuilt from the cases' metrics.json
    DIR/results.parquet          the same table

Guarantees: the per-case directories are written by :class:`cosim.result_dir.ResultDir` (atomic, never half
written); results.csv and results.parquet are written to a hidden file and renamed over the old one, so they are
always whole (and at worst one sweep behind, after a SIGKILL: the next sweep rebuilds them from the cases);
:class:`SweepDir` locks ``DIR`` (``flock`` on ``DIR/.sweep.lock``, held until the sweep ends, dropped by the kernel
however it ends) and, holding it, removes what killed sweeps left (a case's staging directory, a parked previous
result is restored, a half-written table).

A case is keyed by :func:`case_key`: a hash of its resolved scenario (name and description aside), the plant FMU's
GUID and the digest of its binaries (a rebuilt model with the same interface keeps its GUID), the digest of the
code that computes a case's numbers (the controllers' compiled libraries and Python, and the master's Python in
cosim/: its loop, sensors and metrics), and the content of a CSV reference.  The key is what makes a rerun skip finished cases.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import re
import zipfile
from pathlib import Path
from typing import Any, Mapping, Sequence

from .result_dir import OutputBusy, OutputError, ResultDir, check_output_path
from .scenario import Scenario

try:
    import fcntl
except ImportError:  # not POSIX: no locking
    fcntl = None

__all__ = ["RESULTS_CSV", "RESULTS_PARQUET", "SWEEP_FILE", "LOCK_FILE", "SweepDir", "case_key", "read_records",
           "failure_summary", "results_frame", "write_table", "check_case_name"]

RESULTS_CSV, RESULTS_PARQUET, SWEEP_FILE, LOCK_FILE = "results.csv", "results.parquet", "sweep.toml", ".sweep.lock"
RECORD = "sweep_case"
"""The key of a case's record in its metrics.json."""
_LEFTOVER = re.compile(r"^\.(.+)\.(\d+)-[a-z0-9_]{8}\.(tmp|old)$")
_FIXED_COLUMNS = ("status", "flags", "wall_time_s", "error")
_TRAILING_COLUMNS = ("fmu_guid", "project_version", "key")


@functools.lru_cache(maxsize=512)
def _file_digest(path: str, mtime: float, size: int, members: str = "") -> str:
    h = hashlib.sha256()
    if members:
        with zipfile.ZipFile(path) as z:
            for name in sorted(n for n in z.namelist() if n.startswith(members)):
                h.update(name.encode())
                h.update(z.read(name))
    else:
        h.update(Path(path).read_bytes())
    return h.hexdigest()


def _digest(path: str | os.PathLike, members: str = "") -> str:
    p = os.path.abspath(os.fspath(path))
    st = os.stat(p)
    return _file_digest(p, st.st_mtime, st.st_size, members)


_REPO = Path(__file__).resolve().parents[1]


def _code_digest() -> str:
    """Digest of the code behind a case's numbers: the controllers' compiled libraries (fmus/build/lib*.so), the
    Python of controllers/ and of cosim/ (the loop, the sensors, the metrics), so that a rebuilt or edited controller
    or a changed metric reruns its cases instead of reusing stale results."""
    files = sorted((_REPO / "fmus" / "build").glob("lib*.so")) + sorted((_REPO / "controllers").rglob("*.py")) \
        + sorted((_REPO / "cosim").rglob("*.py"))
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(_REPO)).encode())
        h.update(_digest(f).encode())
    return h.hexdigest()


def case_key(sc: Scenario, guid: str) -> str:
    """The case's key (module docstring): 16 bytes of SHA-256, hex."""
    resolved = sc.to_dict()
    resolved.pop("name", None)
    resolved.pop("description", None)
    content = {"scenario": resolved, "fmu_guid": guid, "fmu_binaries": _digest(sc.plant_fmu, "binaries/"),
               "code": _code_digest()}
    if sc.reference and sc.reference["type"] == "csv":
        content["reference_file"] = _digest(sc.reference["path"])
    text = json.dumps(content, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def check_case_name(name: str) -> str | None:
    """Why ``name`` cannot be a case directory (None: it can)."""
    if not name or name in (".", "..") or "/" in name or "\0" in name or name.startswith("."):
        return "a case directory name must be a plain file name, not empty, not starting with '.'"
    if name in (RESULTS_CSV, RESULTS_PARQUET, SWEEP_FILE) or name.endswith(".failed"):
        return f"{name!r} is reserved in a sweep directory"
    return None


class SweepDir:
    """The sweep's output directory, checked, created and locked (``with SweepDir(DIR) as sd:``)."""

    def __init__(self, path: str | os.PathLike):
        self.path = check_output_path(path)
        self._fd: int | None = None

    def __enter__(self) -> "SweepDir":
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputError(f"--out {self.path}: cannot create the directory: {e.strerror}") from None
        if fcntl is not None:
            try:
                fd = os.open(self.path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as e:
                raise OutputError(f"--out {self.path}: cannot write there: {e.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.read(fd, 32).decode(errors="replace").strip()
                os.close(fd)
                raise OutputBusy(f"--out {self.path}: another sweep is writing there"
                                 f"{f' (process {holder})' if holder else ''}; wait for it to finish or choose another "
                                 "directory") from None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            self._fd = fd
        self._clean()
        return self

    def _clean(self) -> None:
        """Remove what killed sweeps left: cases' staging directories (through ResultDir, which also restores a
        parked previous result) and half-written tables."""
        for entry in os.scandir(self.path):
            m = _LEFTOVER.match(entry.name)
            if m and not m.group(1).startswith("."):
                ResultDir(self.path / m.group(1)).open().close()
            elif entry.name.startswith(".") and entry.name.endswith(".part"):
                os.unlink(entry.path)

    def write_text(self, name: str, text: str) -> None:
        """Write ``DIR/name`` whole (a hidden part file renamed over it)."""
        tmp = self.path / f".{name}.part"
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, self.path / name)

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def read_records(directory: str | os.PathLike) -> dict[str, tuple[str, dict]]:
    """{case key: (case directory name, its metrics.json)} of every case result in the sweep directory."""
    out: dict[str, tuple[str, dict]] = {}
    try:
        entries = sorted(os.scandir(directory), key=lambda e: e.name)
    except OSError:
        return out
    for e in entries:
        if e.name.startswith(".") or not e.is_dir(follow_symlinks=False):
            continue
        try:
            summary = json.loads(Path(e.path, "metrics.json").read_text(encoding="utf-8"))
            key = summary[RECORD]["key"]
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if e.name.endswith(".failed") and key in out:
            continue  # a failure kept beside a good result of the same case
        out[key] = (e.name, summary)
    return out


def failure_summary(sc: Scenario, error: str, wall: float, extra: Mapping[str, Any], guid: str,
                    version: str) -> dict[str, Any]:
    """The metrics.json of a case that produced none (its worker died or timed out, or it raised)."""
    return {"scenario": sc.name, "status": "failed", "flags": [], "flag_reasons": [], "plant": sc.plant_name,
            "controller": sc.controller_kind, "reference": sc.to_dict()["reference"], "window": list(sc.window),
            "duration": sc.duration, "step": sc.step, "metrics": {}, "metric_units": {},
            "error": {"message": error, "time": None, "block": None}, "wall_time_s": wall,
            "plant_parameters": sc.plant_dict(), "fmu_guid": guid, "project_version": version, **extra}


def _cell(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def results_frame(rows: Sequence[Mapping[str, Any]], records: Sequence[tuple[str, dict] | None], keys: Sequence[str],
                  swept: Sequence[str]):
    """The tidy table: one row per case (``rows[i]``: its swept values as written; ``records[i]``: (directory,
    metrics.json) or None when it has not run: status ``pending``), the columns ``case``, the swept keys,
    ``status``, ``flags`` (";"-separated), ``wall_time_s``, ``error``, every metric by its metrics.json name,
    ``fmu_guid``, ``project_version``, ``key``."""
    import pandas as pd  # only when a table is built

    metric_names: list[str] = []
    table = []
    for values, record, key in zip(rows, records, keys):
        row: dict[str, Any] = {"case": record[0] if record else None}
        row.update({k: values.get(k) for k in swept})
        if record is None:
            row.update({"status": "pending", "key": key})
            table.append(row)
            continue
        s = record[1]
        err = s.get("error") or {}
        row.update({"status": s.get("status"), "flags": ";".join(s.get("flags") or []),
                    "wall_time_s": s.get("wall_time_s"), "error": err.get("message")})
        metrics = s.get("metrics") or {}
        metric_names += [m for m in metrics if m not in metric_names]
        row.update({m: _cell(v) for m, v in metrics.items()})
        row.update({"fmu_guid": s.get("fmu_guid"), "project_version": s.get("project_version"), "key": key})
        table.append(row)
    columns = ["case", *swept, *_FIXED_COLUMNS, *(m for m in metric_names if m not in swept), *_TRAILING_COLUMNS]
    return pd.DataFrame(table, columns=columns)


def write_table(df, sweep_dir: SweepDir) -> None:
    """results.csv and results.parquet, each written whole."""
    sweep_dir.write_text(RESULTS_CSV, df.to_csv(index=False))
    typed = df.copy()
    for c in typed.columns:  # Parquet wants one type per column: swept values of several types become text
        kinds = {type(v) for v in typed[c] if v is not None and not (isinstance(v, float) and math.isnan(v))}
        if len(kinds) > 1 and not kinds <= {int, float}:
            typed[c] = [None if v is None or (isinstance(v, float) and math.isnan(v)) else str(v) for v in typed[c]]
    tmp = sweep_dir.path / f".{RESULTS_PARQUET}.part"
    typed.to_parquet(tmp, index=False)
    os.replace(tmp, sweep_dir.path / RESULTS_PARQUET)
