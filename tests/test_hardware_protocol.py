"""The rig protocol: the C library's own tests (hardware/tests/test_protocol.c), and hardware/PROTOCOL.md checked
against the code: its field tables decode its example frames, the examples are the C encoder's bytes, its
frame sizes and its contract hash are the code's.

``frame_bytes`` is an encoder written from the document's tables alone (struct + a bitwise CRC-32C), independent
of protocol.c; the server tests use it to forge stray frames."""
from __future__ import annotations

import ctypes
import math
import re
import struct
import subprocess

import pytest

from conftest import BUILD, ROOT
from hardware.client import contract_hash, library
from hardware.contract import rig_channels

DOC = ROOT / "hardware" / "PROTOCOL.md"
TEXT = DOC.read_text()
FORMATS = {"u8": "B", "u16": "H", "u32": "I", "u64": "Q"}
TYPE_CODES = {"HELLO": 1, "WELCOME": 2, "REJECT": 3, "COMMAND": 4, "MEASUREMENT": 5, "BYE": 6}


def crc32c(data: bytes) -> int:
    """CRC-32C as PROTOCOL.md defines it (reflected 0x82F63B78, init and final XOR 0xFFFFFFFF)."""
    crc = 0xFFFFFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0x82F63B78 if crc & 1 else 0)
    return crc ^ 0xFFFFFFFF


def doc_tables() -> dict[str, list[tuple[str, str, str, str]]]:
    """{"Header" | "HELLO" | ...: [(offset, size, type, field)]} from the frame tables of PROTOCOL.md."""
    tables: dict[str, list] = {}
    current = None
    for line in TEXT.splitlines():
        m = re.match(r"### (\w+)", line)
        if m:
            current = m.group(1)
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if current and line.startswith("|") and len(cells) == 5 and re.match(r"^\d+$|^length", cells[0]):
            tables.setdefault(current, []).append(tuple(cells[:4]))
    tables["BYE"] = tables["REJECT"]  # one table for both
    return tables


TABLES = doc_tables()


def _size(size: str, n: int) -> int:
    return 8 * n if size.startswith("8 n") else int(size)


def frame_bytes(kind: str, fields: dict, n: int = 0) -> bytes:
    """A frame of type ``kind`` with ``fields`` (header and body; missing ones 0), encoded from the tables."""
    body = bytearray()
    rows = [r for r in TABLES["Header"] if r[3] != "crc"] + TABLES[kind]
    for offset, size, typ, name in rows:
        assert int(offset) == len(body), f"{kind}.{name}: the table says offset {offset}, the fields before end at {len(body)}"
        width = _size(size, n)
        value = fields.get(name, 0)
        if name == "magic":
            chunk = b"PLRG"
        elif name == "version":
            chunk = bytes([fields.get("version", 1)])
        elif name == "type":
            chunk = bytes([TYPE_CODES[kind]])
        elif typ in FORMATS:
            chunk = struct.pack("<" + FORMATS[typ], value)
        elif typ == "f64[]":
            chunk = struct.pack(f"<{n}d", *(value or [0.0] * n))
        else:  # bytes / char[]: text, NUL-padded
            chunk = (value.encode() if isinstance(value, str) else bytes(value or b"")).ljust(width, b"\0")
        assert len(chunk) == width, f"{kind}.{name}"
        body += chunk
    length = len(body) + 4
    body[6:8] = struct.pack("<H", fields.get("length", length))
    return bytes(body) + struct.pack("<I", crc32c(bytes(body)))


def decode_doc(kind: str, data: bytes) -> dict:
    """The fields of a frame per the document's tables."""
    out: dict = {}
    n = 0
    for offset, size, typ, name in TABLES["Header"][:-1] + TABLES[kind]:
        o = int(offset)
        if typ in FORMATS:
            out[name] = struct.unpack_from("<" + FORMATS[typ], data, o)[0]
            if name in ("n", "n_command"):
                n = out[name]
        elif typ == "f64[]":
            out[name] = list(struct.unpack_from(f"<{n}d", data, o))
        elif name == "magic":
            out[name] = data[o:o + 4].decode()
    out["crc"] = struct.unpack_from("<I", data, len(data) - 4)[0]
    assert out["crc"] == crc32c(data[:-4])
    return out


def doc_examples() -> dict[str, tuple[str, str]]:
    """{"COMMAND": (hex, the decoded-fields sentence), "MEASUREMENT": ...} from "Example frames"."""
    found = re.findall(r"^(COMMAND|MEASUREMENT)\n```\n([0-9a-f]+)\n```\n(.*?)\n\n", TEXT, re.M | re.S)
    return {kind: (hexa, sentence.replace("\n", " ")) for kind, hexa, sentence in found}


def test_the_c_protocol_tests_pass():
    r = subprocess.run([str(BUILD / "test_protocol")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "ok: 0 failure(s)" in r.stdout, r.stdout + r.stderr


def test_crc_test_vectors_of_the_document_hold_for_both_implementations():
    lib = library()
    vectors = {b"123456789": 0xE3069283, bytes(32): 0x8A9136AA, b"\xff" * 32: 0x62A8AB43,
               bytes(range(32)): 0x46DD794E, bytes(range(31, -1, -1)): 0x113FDB5C}
    for data, expected in vectors.items():
        assert f"0x{expected:08X}" in TEXT
        assert crc32c(data) == expected
        assert lib.pl_crc32c(data, len(data)) == expected


def test_the_example_frames_are_the_c_encoders():
    out = subprocess.run([str(BUILD / "test_protocol"), "--examples"], capture_output=True, text=True,
                         check=True).stdout
    produced = dict(line.split() for line in out.splitlines())
    examples = doc_examples()
    assert set(examples) == {"COMMAND", "MEASUREMENT"}
    for kind, (hexa, _) in examples.items():
        assert hexa == produced[kind], kind


def _value(text: str):
    text = text.strip("`")
    if text.startswith("["):
        return [math.nan if v.strip() == "NaN" else float(v) for v in text.strip("[]").split(",")]
    return int(text, 16) if text.startswith("0x") else (int(text) if text.isdigit() else text)


@pytest.mark.parametrize("kind", ["COMMAND", "MEASUREMENT"])
def test_the_tables_decode_the_example_frames_to_the_values_the_document_states(kind):
    hexa, sentence = doc_examples()[kind]
    decoded = decode_doc(kind, bytes.fromhex(hexa))
    decoded["type"] = TYPE_CODES[kind]
    stated = dict(re.match(r"(\w+) (.+)", item.strip().rstrip(".")).groups()
                  for item in re.split(r",\s*(?![^\[]*\])", sentence))
    assert set(stated) <= set(decoded)
    for name, text in stated.items():
        expected = _value(text)
        if isinstance(expected, list):
            assert len(decoded[name]) == len(expected)
            for a, b in zip(decoded[name], expected):
                assert (math.isnan(a) and math.isnan(b)) or a == b, name
        else:
            assert decoded[name] == expected, name


def test_the_independent_encoder_reproduces_the_examples():
    """The tables alone (frame_bytes) give the C encoder's bytes: offsets and sizes of the document are the code's."""
    cmd = decode_doc("COMMAND", bytes.fromhex(doc_examples()["COMMAND"][0]))
    assert frame_bytes("COMMAND", cmd, n=1).hex() == doc_examples()["COMMAND"][0]
    meas = decode_doc("MEASUREMENT", bytes.fromhex(doc_examples()["MEASUREMENT"][0]))
    assert frame_bytes("MEASUREMENT", meas, n=3).hex() == doc_examples()["MEASUREMENT"][0]


@pytest.mark.parametrize("kind", list(TYPE_CODES))
@pytest.mark.parametrize("n", [1, 7, 32])
def test_frame_sizes_of_the_tables_are_the_codes(kind, n):
    lib = library()
    lib.pl_frame_size.argtypes = [ctypes.c_uint8, ctypes.c_size_t]
    lib.pl_frame_size.restype = ctypes.c_size_t
    assert len(frame_bytes(kind, {}, n=n)) == lib.pl_frame_size(TYPE_CODES[kind], n)
    title = next(line for line in TEXT.splitlines() if line.startswith(f"### {kind} ") or
                 (kind == "BYE" and line.startswith("### REJECT")))
    formula = re.search(r": ([0-9 +n_a-z]+) bytes", title).group(1)
    assert eval(formula.replace(" n_command", "*n").replace(" n", "*n"), {"n": n}) == len(frame_bytes(kind, {}, n=n))


def test_the_contract_hash_and_channels_are_the_documents():
    ch = rig_channels("actuator")
    listed = re.search(r"The\s+measurement frame has 7, in this order: (.*?)\.\n", TEXT, re.S).group(1)
    assert tuple(re.findall(r"`(\w+)`", listed)) == ch.measure
    assert ch.command == ("u",)
    canonical = "".join(f"c:{n}\n" for n in ch.command) + "".join(f"m:{n}\n" for n in ch.measure)
    assert canonical.replace("\n", "\\n") in TEXT
    h = contract_hash(ch.command, ch.measure)
    assert h == crc32c(canonical.encode())
    assert f"**0x{h:08x}**" in TEXT
