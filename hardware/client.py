"""The adapter's protocol client (``hardware/rig_client.c``) through ctypes, for the tests and the bench.

The C library is ``fmus/build/librig.so`` (``make hardware``). The client state is an opaque buffer of
``rig_client_size()`` bytes read through named accessors, so no C struct is mirrored here.
"""
from __future__ import annotations

import ctypes
import math
from pathlib import Path
from typing import Sequence

from .contract import REPO

__all__ = ["LIBRARY", "RigClient", "RigClientError", "contract_hash", "OK", "MISSED", "FAILED"]

LIBRARY = REPO / "fmus" / "build" / "librig.so"
OK, MISSED, FAILED = 0, 1, 2


class RigClientError(RuntimeError):
    """The session could not be opened, or it failed (the message is the C client's)."""


_LIB: ctypes.CDLL | None = None


def library(path: Path = LIBRARY) -> ctypes.CDLL:
    """The loaded client library (once per process)."""
    global _LIB
    if _LIB is None:
        if not Path(path).exists():
            raise FileNotFoundError(f"{path} is missing: build it with `make hardware`")
        lib = ctypes.CDLL(str(path))
        lib.rig_client_size.restype = ctypes.c_size_t
        lib.rig_client_open_with.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_double,
                                             ctypes.c_double, ctypes.c_int, ctypes.c_size_t, ctypes.c_size_t,
                                             ctypes.c_uint32, ctypes.POINTER(ctypes.c_double)]
        lib.rig_client_exchange.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(ctypes.c_double)]
        lib.rig_client_exchange.restype = ctypes.c_int
        lib.rig_client_close.argtypes = [ctypes.c_void_p]
        lib.rig_client_value.argtypes = [ctypes.c_void_p, ctypes.c_size_t]
        lib.rig_client_value.restype = ctypes.c_double
        lib.rig_client_get.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
        lib.rig_client_get.restype = ctypes.c_double
        lib.rig_client_message.argtypes = [ctypes.c_void_p]
        lib.rig_client_message.restype = ctypes.c_char_p
        lib.pl_contract_hash.argtypes = [ctypes.POINTER(ctypes.c_char_p), ctypes.c_size_t,
                                         ctypes.POINTER(ctypes.c_char_p), ctypes.c_size_t]
        lib.pl_contract_hash.restype = ctypes.c_uint32
        lib.pl_crc32c.argtypes = [ctypes.c_char_p, ctypes.c_size_t]
        lib.pl_crc32c.restype = ctypes.c_uint32
        _LIB = lib
    return _LIB


def _names(names: Sequence[str]):
    return (ctypes.c_char_p * len(names))(*[n.encode() for n in names])


def contract_hash(command: Sequence[str], measure: Sequence[str]) -> int:
    """pl_contract_hash of the channel names (PROTOCOL.md, "Channels")."""
    return library().pl_contract_hash(_names(command), len(command), _names(measure), len(measure))


class RigClient:
    """One session with a rig server.

    Args:
        host, port: the server.
        command, measure: channel names in protocol order (``hardware.contract.rig_channels``).
        period: s, one exchange per period.
        receive_timeout: s, how long an exchange waits for its measurement.
        max_missed: misses in a row that fail the session.
        safe_command: the values the rig applies when the session ends or stalls.

    Raises:
        RigClientError: the handshake failed (the message says why).
    """

    def __init__(self, host: str, port: int, command: Sequence[str], measure: Sequence[str], period: float,
                 receive_timeout: float, max_missed: int = 3, safe_command: Sequence[float] | None = None):
        self._lib = library()
        self.n_command, self.n_measure = len(command), len(measure)
        self._buf = ctypes.create_string_buffer(self._lib.rig_client_size())
        self._safe = (ctypes.c_double * self.n_command)(*(safe_command or [0.0] * self.n_command))
        self._host = host.encode()
        self._command = (ctypes.c_double * self.n_command)()
        if self._lib.rig_client_open_with(self._buf, self._host, port, period, receive_timeout, max_missed,
                                          self.n_command, self.n_measure, contract_hash(command, measure),
                                          self._safe) != 0:
            message = self.message
            self._lib.rig_client_close(self._buf)
            raise RigClientError(message)

    def exchange(self, t: float, command: Sequence[float]) -> int:
        """One step at simulation time t (s): OK, MISSED or FAILED (see ``message``)."""
        self._command[:] = list(command)
        return self._lib.rig_client_exchange(self._buf, t, self._command)

    @property
    def values(self) -> list[float]:
        """The latest measurement (held channels keep their last valid value; NaN before the first)."""
        return [self._lib.rig_client_value(self._buf, i) for i in range(self.n_measure)]

    def get(self, name: str) -> float:
        """A counter or timing of the client (``rig_client_get``: exchanges, lost, slack, round_trip, ...)."""
        v = self._lib.rig_client_get(self._buf, name.encode())
        if math.isnan(v) and name not in ("sample_age", "sample_time", "slack", "round_trip"):
            raise KeyError(f"the rig client has no read-out {name!r}")
        return v

    @property
    def message(self) -> str:
        return self._lib.rig_client_message(self._buf).decode(errors="replace")

    def close(self) -> None:
        """BYE (the rig applies the safe command) and close; safe to call twice."""
        self._lib.rig_client_close(self._buf)

    def __enter__(self) -> "RigClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
