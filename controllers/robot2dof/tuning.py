"""Gains of the robot's controllers: the paper's defaults, their ranges, and the closed-loop stiffness and damping
rule (Herzig et al. 2018, section 6).

The fixed gains are the paper's (section 7): C3 = C7 = 150 1/s, C4 = C8 = 200 1/s, Ki3 = Ki7 = 1500 1/s^2. The
impedance controller's inner loops use the same numbers (force PI 150 1/s, 1500 1/s^2; stiffness 200 1/s), so
that the two controllers differ in their outer law only. The position gains C1, C2, C5, C6 are not tuned here: the
C step computes them every sample from the reference's K_clx, K_cly (eq. 67) and B_cl1, B_cl2 (eq. 63) at the
measured pose; :func:`joint_gains` is the same C computation (eq. 63) for given numbers.
"""

from __future__ import annotations

import ctypes
from typing import Any, Mapping

from .native import library

__all__ = ["BACKSTEPPING_GAINS", "IMPEDANCE_GAINS", "default_gains", "joint_gains"]

# name: (low, high, unit); a gain given as a list checks each entry
BACKSTEPPING_GAINS = {
    "C3": (1e-3, 1e5, "1/s"), "C4": (1e-3, 1e5, "1/s"), "Ki3": (0.0, 1e8, "1/s2"),
    "C7": (1e-3, 1e5, "1/s"), "C8": (1e-3, 1e5, "1/s"), "Ki7": (0.0, 1e8, "1/s2"),
    "joint_gains": (0.0, 1e5, "1/s"), "polytropic_exponent": (1.0, 1.4, "1"), "gravity_joint2": (0.0, 1.0, "1"),
}
IMPEDANCE_GAINS = {
    "force_gain": (1e-3, 1e5, "1/s"), "force_integral": (0.0, 1e8, "1/s2"), "stiffness_gain": (1e-3, 1e5, "1/s"),
    "gravity_compensation": (0.0, 1.0, "1"), "friction_compensation": (0.0, 1.0, "1"),
    "polytropic_exponent": (1.0, 1.4, "1"),
}
_DEFAULTS = {
    "backstepping": {"C3": 150.0, "C4": 200.0, "Ki3": 1500.0, "C7": 150.0, "C8": 200.0, "Ki7": 1500.0,
                     "joint_gains": [0.0, 0.0, 0.0, 0.0], "polytropic_exponent": 1.2, "gravity_joint2": 0.0},
    "impedance": {"force_gain": 150.0, "force_integral": 1500.0, "stiffness_gain": 200.0,
                  "gravity_compensation": 1.0, "friction_compensation": 1.0, "polytropic_exponent": 1.2},
}


def default_gains(kind: str, plant: Mapping[str, Any] | None = None, sample_time: float = 1e-3) -> dict:
    """The paper's gains for ``kind`` ("backstepping" | "impedance"); independent of plant and sample time."""
    if kind not in _DEFAULTS:
        raise ValueError(f"controller kind {kind!r} is not one of {sorted(_DEFAULTS)}")
    return {k: (list(v) if isinstance(v, list) else v) for k, v in _DEFAULTS[kind].items()}


def joint_gains(stiffness: float, damping: float, inertia: float) -> tuple[float, float, bool]:
    """(C_a, C_b, clipped) of eq. 63 for joint stiffness K (N/m), damping B (N s/m) and inertia m (kg): the C
    function the controller calls. clipped: B is below the bound of eq. 64 or K <= m."""
    a, b = ctypes.c_double(), ctypes.c_double()
    clipped = library().robot_joint_gains(stiffness, damping, inertia, ctypes.byref(a), ctypes.byref(b))
    return a.value, b.value, bool(clipped)
