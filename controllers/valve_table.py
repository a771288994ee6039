"""Valve calibration table and ISO 6358 flow function for the controllers.

The table is read from the same CSV file the FMUs are compiled from (``models/valves/*.csv``), never copied into
Python source.  Columns: edge opening ``s`` (``|u|`` on the edges opened by the command), sonic conductance in
dm3/(s bar) and critical pressure ratio ``b``; row 1 is the null leakage (every edge, opened or not, has at least
that conductance), rows 1-2 span the centre dead band.

Nothing of the valve is written again in Python: interpolation, inverse and port flows are the plant's
``valve_edge``, ``valve_opening_for_conductance`` and ``valve_port_flows`` on models/valve.h's struct, and the flow
per unit conductance ``psi`` is ``iso6358_mass_flow`` with ``C = 1`` (controllers.clib).  That function is linear in ``C`` (the conductance
only scales the ISO 6358 formula), so ``C * psi(...)`` is exactly the flow the plant's valve computes.

Units are SI throughout: conductance m3/(s Pa), pressures Pa absolute, temperatures K, flows kg/s.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from .clib import VALVE_CONDUCTANCE_UNIT, VALVE_LAMINAR_RATIO_DEFAULT, VALVE_TABLE_MAX, CValveTable, library

__all__ = [
    "REPO_ROOT",
    "VALVE_DIR",
    "DEFAULT_TABLE_PATH",
    "DM3_PER_S_BAR",
    "ValveTable",
    "default_table",
    "command_for_conductance",
    "psi",
]

REPO_ROOT = Path(__file__).resolve().parents[1]
VALVE_DIR = REPO_ROOT / "models" / "valves"
DEFAULT_TABLE_PATH = VALVE_DIR / "enfield_lh05.csv"

DM3_PER_S_BAR = VALVE_CONDUCTANCE_UNIT
"""1 dm3/(s bar) = 1e-3 m3 / (s 1e5 Pa) = 1e-8 m3/(s Pa) (models/valve.h, through fmus/build/layout.json)."""

DEFAULT_LAMINAR_RATIO = VALVE_LAMINAR_RATIO_DEFAULT
"""Pressure ratio above which the plant's valve flow is linear in the drop (FMU parameter valve_laminar_ratio)."""


def psi(p_up: float, p_down: float, T: float, critical_ratio: float,
        laminar_ratio: float = DEFAULT_LAMINAR_RATIO) -> float:
    """ISO 6358 mass flow per unit sonic conductance: kg/s per m3/(s Pa), i.e. kg Pa/m3.

    ``psi = q / C`` for flow from ``p_up`` to ``p_down`` (Pa abs) at upstream stagnation temperature ``T`` (K):
    choked ``rho0 p_up sqrt(T0/T)`` for ``p_down/p_up <= b``, the elliptic subsonic branch above, the linear
    branch for ``p_down/p_up > laminar_ratio`` (../shared/papers/ERRATA.md form; the paper's eq. 40 has its cases swapped).
    Negative when ``p_down > p_up`` (reverse flow).  Computed by the C function ``iso6358_mass_flow`` with C = 1.
    """
    return library().iso6358_mass_flow(1.0, critical_ratio, laminar_ratio, p_up, p_down, T, T)


def paper_friction(mdot: float, rho: float, diameter: float, viscosity: float) -> float:
    """Turkseven & Ueda eq. (16)/(43) line friction coefficient f (1/s) in ``dmdot/dt = ... - f mdot``.

    ``f = (mu / (rho D^2)) (32 + 0.158 Re^(3/4))`` with ``Re = 4 |mdot| / (pi D mu)``; computed by the C function
    ``line_friction_coefficient`` with the paper's friction model (LINE_FRICTION_PAPER = 1).
    """
    return library().line_friction_coefficient(1, float(mdot), float(rho), float(diameter), float(viscosity))


# ---------------------------------------------------------------------------
# the calibration table
# ---------------------------------------------------------------------------


class ValveTable:
    """One metering edge's calibration, read from a CSV file (``#`` lines are comments, then a header row).

    Attributes:
        path: the CSV file.
        opening: edge opening s, strictly increasing from 0 to 1.
        conductance: sonic conductance C(s), m3/(s Pa), non-decreasing; ``conductance[0]`` is the null leakage.
        critical_ratio: critical pressure ratio b(s).
    """

    def __init__(self, path: str | Path = DEFAULT_TABLE_PATH, laminar_ratio: float = DEFAULT_LAMINAR_RATIO):
        self.path = Path(path)
        rows = []
        header_seen = False
        with open(self.path) as f:
            for line_no, line in enumerate(f, 1):
                text = line.strip()
                if not text or text.startswith("#"):
                    continue
                if not header_seen:
                    header_seen = True
                    continue
                fields = text.split(",")
                if len(fields) < 3:
                    raise ValueError(f"{self.path}:{line_no}: expected 3 columns (opening, sonic_conductance, "
                                     f"critical_ratio), got {text!r}")
                rows.append([float(x) for x in fields[:3]])
        if len(rows) < 2:
            raise ValueError(f"{self.path}: a valve table needs at least 2 rows, got {len(rows)}")
        a = np.array(rows, dtype=float)
        self.opening = a[:, 0].copy()
        self.conductance = a[:, 1] * DM3_PER_S_BAR
        self.critical_ratio = a[:, 2].copy()
        s, c, b = self.opening, self.conductance, self.critical_ratio
        if s[0] != 0.0 or s[-1] != 1.0 or np.any(np.diff(s) <= 0):
            raise ValueError(f"{self.path}: openings must increase strictly from 0 to 1, got {s.tolist()}")
        if np.any(c < 0) or np.any(np.diff(c) < 0) or c[-1] <= 0:
            raise ValueError(f"{self.path}: conductances must be >= 0, non-decreasing and > 0 at full opening")
        if np.any(b <= 0) or np.any(b >= 1):
            raise ValueError(f"{self.path}: critical ratios must be in (0, 1), got {b.tolist()}")
        if len(s) > VALVE_TABLE_MAX:
            raise ValueError(f"{self.path}: at most {VALVE_TABLE_MAX} rows, got {len(s)}")
        pad = lambda a: (ctypes.c_double * VALVE_TABLE_MAX)(*(list(a) + [a[-1]] * (VALVE_TABLE_MAX - len(a))))  # noqa: E731
        self.c_table = CValveTable(len(s), pad(s), pad(c), pad(b), laminar_ratio)
        message = ctypes.create_string_buffer(256)
        if library().valve_table_check(ctypes.byref(self.c_table), message, 256):
            raise ValueError(f"{self.path}: {message.value.decode()}")
        self._C, self._b = ctypes.c_double(), ctypes.c_double()
        lib = library()  # bound once: these run several times per controller sample
        self._edge, self._inverse, self._ref = lib.valve_edge, lib.valve_opening_for_conductance, ctypes.byref(self.c_table)
        self._C_ref, self._b_ref = ctypes.byref(self._C), ctypes.byref(self._b)

    # -- forward --------------------------------------------------------------
    @property
    def leakage(self) -> float:
        """Null leakage conductance of one edge, m3/(s Pa) (row 1)."""
        return float(self.conductance[0])

    @property
    def max_conductance(self) -> float:
        return float(self.conductance[-1])

    def edge(self, s: float) -> tuple[float, float]:
        """(C, b) of an edge at opening ``s``: the plant's ``valve_edge`` (models/valve.c).

        ``s <= 0`` (a closed edge) gives the leak row; ``s > 1`` is held at full opening."""
        self._edge(self._ref, s, self._C_ref, self._b_ref)
        return self._C.value, self._b.value

    def conductance_at(self, s):
        """C(s) for openings ``s`` (array-like), elementwise through :meth:`edge`."""
        return np.array([self.edge(float(x))[0] for x in np.atleast_1d(s)]).reshape(np.shape(s))

    # -- inverse --------------------------------------------------------------
    def opening_for_conductance(self, C: float) -> float:
        """Smallest opening s in [0, 1] whose conductance reaches ``C`` (m3/(s Pa), >= 0): the plant library's
        ``valve_opening_for_conductance``.  The dead band is skipped, never entered: conductances at or below the
        leak give 0, above full opening 1."""
        if not C > 0.0:  # also NaN -> 0
            return 0.0
        return self._inverse(self._ref, C)

    def command_for_conductance(self, C_desired: float) -> float:
        """Signed valve command in [-1, 1] for a signed desired conductance (m3/(s Pa)).

        The sign is the flow direction: > 0 opens supply -> A and B -> exhaust (the plant's ``u > 0``)."""
        if C_desired >= 0.0:
            return self.opening_for_conductance(C_desired)
        return -self.opening_for_conductance(-C_desired)

    # -- the four edges, as the plant's valve ---------------------------------
    def port_flows(self, u: float, p_a: float, p_b: float, p_supply: float, p_exhaust: float, T: float,
                   laminar_ratio: float = DEFAULT_LAMINAR_RATIO) -> tuple[float, float]:
        """Net mass flows (kg/s) into ports A and B for command ``u`` with port pressures ``p_a``, ``p_b``.

        Same edge logic as the plant (models/valve.c ``valve_port_flows``): ``u > 0`` opens P->A and B->T to
        ``|u|``, the other two edges leak; isothermal, every temperature ``T``."""
        m_a, m_b = ctypes.c_double(), ctypes.c_double()
        self.c_table.laminar_ratio = laminar_ratio
        library().valve_port_flows(ctypes.byref(self.c_table), max(-1.0, min(1.0, float(u))), p_supply, p_exhaust,
                                   p_a, p_b, T, T, T, ctypes.byref(m_a), ctypes.byref(m_b))
        return m_a.value, m_b.value


_DEFAULT: ValveTable | None = None


def default_table() -> ValveTable:
    """The table of the plant's default valve (valve_preset 1, models/valves/enfield_lh05.csv), loaded once."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = ValveTable(DEFAULT_TABLE_PATH)
    return _DEFAULT


def command_for_conductance(C_desired: float, table: ValveTable | None = None) -> float:
    """Signed command for a signed desired conductance (m3/(s Pa)) with ``table`` (default: the LH-05 CSV)."""
    return (table or default_table()).command_for_conductance(C_desired)
