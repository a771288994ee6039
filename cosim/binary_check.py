"""Check an FMU's shared library before it is loaded: present, an ELF file for this machine, not truncated, and
loadable without killing the process.

A truncated shared library is mapped by ``dlopen`` and the process dies of SIGBUS when the loader touches the
missing pages, with no message.  Every segment the loader maps and the section table lie inside the file in an
intact library, so comparing their extents with the file size finds a truncation before ``dlopen`` does.
A library corrupted inside (intact size, damaged relocations or code) passes that check and can still abort the
dynamic loader (an assertion in ld.so) or crash the constructor; :func:`probe_load` loads it once in a
subprocess first, so a library that kills its loader is reported, not fatal.  The probe's verdict is kept per
content digest, so a sweep's workers and repeated runs pay for it once per binary.
Non-ELF platforms (Windows, macOS) are checked for existence only.
"""

from __future__ import annotations

import hashlib
import os
import platform
import signal
import struct
import subprocess
import sys

__all__ = ["BinaryError", "check_shared_library", "probe_load"]

PROBE_TIMEOUT_S = 60.0
"""A probe that has not loaded the library in this time is reported as hanging (a constructor that blocks)."""

_ELF_MACHINES = {"x86_64": 62, "amd64": 62, "aarch64": 183, "arm64": 183, "i386": 3, "i686": 3, "armv7l": 40,
                 "riscv64": 243, "ppc64le": 21, "s390x": 22}
_HEADER = {1: ("16sHHIIIIIHHHHHH", "IIIIIIII"), 2: ("16sHHIQQQIHHHHHH", "IIQQQQQQ")}  # ELF32, ELF64: Ehdr, Phdr


class BinaryError(ValueError):
    """The shared library cannot be loaded safely; the message says why, as a predicate ("is truncated: ...")
    to follow the library's name."""


def check_shared_library(path: str | os.PathLike) -> None:
    """Raise BinaryError when ``path`` is missing, empty, not an ELF shared library for this machine, or truncated.

    Only ELF files are inspected; on a platform whose libraries are not ELF this checks existence only.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise BinaryError("is missing")
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        data = f.read(64)
        if data[:4] != b"\x7fELF":
            if os.name == "posix" and platform.system() == "Linux":
                raise BinaryError(f"is not an ELF shared library ({size} bytes, starts with {data[:4]!r})")
            return
        if len(data) < 52:
            raise BinaryError(f"is truncated: {size} bytes, shorter than an ELF header")
        ei_class, ei_data = data[4], data[5]
        if ei_class not in _HEADER or ei_data not in (1, 2):
            raise BinaryError(f"has a corrupt ELF header (class {ei_class}, data {ei_data})")
        order = "<" if ei_data == 1 else ">"
        ehdr_fmt, phdr_fmt = (order + f for f in _HEADER[ei_class])
        if len(data) < struct.calcsize(ehdr_fmt):
            raise BinaryError(f"is truncated: {size} bytes, shorter than an ELF header")
        (_, e_type, e_machine, _, _, e_phoff, e_shoff, _, _, e_phentsize, e_phnum, e_shentsize, e_shnum,
         _) = struct.unpack_from(ehdr_fmt, data)
        bits = 32 * ei_class
        if struct.calcsize("P") * 8 != bits:
            raise BinaryError(f"is a {bits}-bit library; this Python is {struct.calcsize('P') * 8}-bit")
        expected = _ELF_MACHINES.get(platform.machine().lower())
        if expected is not None and e_machine != expected:
            raise BinaryError(f"is built for ELF machine {e_machine}, this machine ({platform.machine()}) "
                              f"is {expected}")
        if e_type != 3:  # ET_DYN
            raise BinaryError(f"is not a shared library (ELF type {e_type})")

        def within(what: str, offset: int, length: int) -> None:
            if offset + length > size:
                raise BinaryError(f"is truncated: its {what} ends at byte {offset + length} but the file "
                                  f"has {size} bytes")

        within("program header table", e_phoff, e_phnum * e_phentsize)
        if e_shoff:
            within("section header table", e_shoff, e_shnum * e_shentsize)
        f.seek(e_phoff)
        table = f.read(e_phnum * e_phentsize)
        for i in range(e_phnum):
            fields = struct.unpack_from(phdr_fmt, table, i * e_phentsize)
            p_offset, p_filesz = (fields[2], fields[5]) if ei_class == 2 else (fields[1], fields[4])
            if p_filesz:
                within(f"segment {i}", p_offset, p_filesz)


_VERDICTS: dict[str, str] = {}
"""probe_load's verdict per SHA-256 of a library's bytes: '' (it loads) or why not."""


def probe_load(path: str | os.PathLike) -> None:
    """Raise BinaryError when loading ``path`` (``dlopen`` through ctypes) in a subprocess fails, crashes or hangs."""
    path = os.fspath(path)
    with open(path, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    if digest not in _VERDICTS:
        _VERDICTS[digest] = _probe(path)
    if _VERDICTS[digest]:
        raise BinaryError(_VERDICTS[digest])


def _probe(path: str) -> str:
    """'' when the library loads in a fresh process, else why not (a predicate that follows its name)."""
    code = "import ctypes, sys; ctypes.CDLL(sys.argv[1])"
    try:
        p = subprocess.run([sys.executable, "-c", code, path], capture_output=True, text=True,
                           timeout=PROBE_TIMEOUT_S, errors="replace")
    except subprocess.TimeoutExpired:
        return f"does not load: loading it did not finish within {PROBE_TIMEOUT_S:g} s"
    if p.returncode == 0:
        return ""
    said = next((line.strip() for line in reversed(p.stderr.splitlines()) if line.strip()), "no message")
    if p.returncode < 0:
        try:
            name = signal.Signals(-p.returncode).name
        except ValueError:
            name = f"signal {-p.returncode}"
        return f"does not load: loading it killed the loading process ({name}; {said})"
    return f"does not load: {said}"
