"""The two chamber-pressure estimators alone, for offline use (e.g. both replayed on the same recorded data, the
paper's Fig. 10b): the standard (lumped-line) model of the SMC and the two-segment line observer of the MSS.

Both are the controllers' own C code (controllers/native/estimators.h documents the equations), one ctypes call
per sample."""

from __future__ import annotations

import ctypes

from .common import Plant
from .native_lib import library, native_plant

__all__ = ["StandardModelEstimator", "LineObserver"]


class StandardModelEstimator:
    """Eq. 1 with V_ci = V_pi + V_L,i: ``advance(u, p_va, p_vb, x, dt)`` -> (P_c1, P_c2) in Pa, with ``u`` the
    command held over the last sample of length ``dt`` (s); the first call starts at rest (P_ci = P_vi)."""

    def __init__(self, plant: Plant):
        lib = self._lib = library()
        self._plant = native_plant(plant)
        self._state = ctypes.create_string_buffer(lib.ctrl_standard_estimator_size())
        lib.ctrl_standard_estimator_init(self._state, self._plant)
        self._a, self._b = ctypes.c_double(), ctypes.c_double()

    def reset(self) -> None:
        self._lib.ctrl_standard_estimator_reset(self._state)

    def advance(self, u: float, p_va: float, p_vb: float, x: float, dt: float) -> tuple[float, float]:
        self._lib.ctrl_standard_estimator_advance(self._state, u, p_va, p_vb, x, dt, ctypes.byref(self._a),
                                                  ctypes.byref(self._b))
        return self._a.value, self._b.value


class LineObserver:
    """Eqs. 13-18 per side: ``advance(p_va, p_vb, x, dt)`` integrates to this sample, ``pressures(x)`` ->
    (P_c1, P_c2) in Pa.  ``friction``: models/line.h LineFriction (1: eq. 16, 0: blended, 2: laminar)."""

    def __init__(self, plant: Plant, substeps: int = 4, friction: int = 1):
        lib = self._lib = library()
        self._plant = native_plant(plant)
        self._state = ctypes.create_string_buffer(lib.ctrl_line_observer_size())
        lib.ctrl_line_observer_init(self._state, self._plant, int(substeps), int(friction))
        self._a, self._b = ctypes.c_double(), ctypes.c_double()

    def reset(self) -> None:
        self._lib.ctrl_line_observer_reset(self._state)

    def advance(self, p_va: float, p_vb: float, x: float, dt: float) -> None:
        self._lib.ctrl_line_observer_advance(self._state, p_va, p_vb, x, dt)

    def pressures(self, x: float) -> tuple[float, float]:
        self._lib.ctrl_line_observer_pressures(self._state, x, ctypes.byref(self._a), ctypes.byref(self._b))
        return self._a.value, self._b.value
