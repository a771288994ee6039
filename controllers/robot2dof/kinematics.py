"""The closed-chain mechanism of Herzig et al. (2018) for Python: the plant's own C functions of
models/linkage2dof.c through ctypes (fmus/build/libpneumatic.so), so that kinematics and dynamics exist once.

The structs come from fmus/build/layout.json (cosim.cstructs), generated from models/linkage2dof.h. Lengths in m,
angles in rad, forces in N; joints ``q = (y1, y2)`` are the piston positions from mid-stroke (eq. 10), cylinder 1
the vertical one.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from controllers.clib import library
from cosim.cstructs import structure

__all__ = ["Pose", "Linkage", "linkage_parameter_names"]

_D = ctypes.c_double
_BOUND = None


def _lib():
    """(libpneumatic with the linkage prototypes, LinkageParams, LinkagePose, LinkageForces), once per process."""
    global _BOUND
    if _BOUND is None:
        lib = library()
        params, pose, forces = (structure(n) for n in ("LinkageParams", "LinkagePose", "LinkageForces"))
        P, pd = ctypes.POINTER(params), ctypes.POINTER(_D)
        for name, res, args in (
                ("linkage_check", ctypes.c_int, [P, ctypes.c_char_p, ctypes.c_size_t]),
                ("linkage_pose", ctypes.c_int, [P, pd, ctypes.POINTER(pose)]),
                ("linkage_inverse", ctypes.c_int, [P, _D, _D, pd]),
                ("linkage_forces", None, [P, ctypes.POINTER(pose), pd, _D, _D, ctypes.POINTER(forces)]),
                ("linkage_accelerations", None, [ctypes.POINTER(forces), pd, pd]),
                ("linkage_energy", _D, [P, ctypes.POINTER(pose), pd])):
            f = getattr(lib, name)
            f.restype, f.argtypes = res, args
        _BOUND = (lib, params, pose, forces)
    return _BOUND


def linkage_parameter_names() -> tuple[str, ...]:
    """Field names of models/linkage2dof.h LinkageParams, in order."""
    return tuple(n for n, _ in _lib()[1]._fields_)


@dataclass(frozen=True)
class Pose:
    """Kinematics at one joint position (eqs. 2, 3, 7, 65)."""

    theta1: float  # rad, arm angle from -y
    theta3: float  # rad
    theta5: float  # rad, cut joint: the angle between cylinder 1 and the normal to OB
    r2: float  # m, arm length
    r4: float  # m, cylinder 1 length
    dtheta1: float  # 1/m, dtheta1/dr4
    ddtheta1: float  # 1/m^2
    position: np.ndarray  # m, (x_c, y_c)
    jacobian: np.ndarray  # 2x2, d(x_c, y_c)/d(y1, y2)


def _vec(x) -> ctypes.Array:
    a = np.asarray(x, dtype=float).ravel()
    if a.shape != (2,):
        raise ValueError(f"expected 2 values, got {a.size}")
    return (_D * 2)(*a)


class Linkage:
    """The mechanism with parameters ``params`` ({LinkageParams field: SI value}; all fields required).

    Raises ValueError naming the parameter when ``linkage_check`` refuses them (e.g. a reachable singular pose).
    """

    def __init__(self, params: Mapping[str, float]):
        lib, cls, pose, forces = _lib()
        names = linkage_parameter_names()
        missing = [n for n in names if n not in params]
        extra = [n for n in params if n not in names]
        if missing or extra:
            raise ValueError(f"linkage parameters: missing {missing}, unknown {extra}; expected {list(names)}")
        self.params = {n: float(params[n]) for n in names}
        self._p = cls(**self.params)
        message = ctypes.create_string_buffer(512)
        if lib.linkage_check(ctypes.byref(self._p), message, 512):
            raise ValueError(f"linkage parameter {message.value.decode()}")
        self._lib = lib
        self._pose = pose()
        self._forces = forces()

    def _c_pose(self, q):
        if self._lib.linkage_pose(ctypes.byref(self._p), _vec(q), ctypes.byref(self._pose)):
            raise ValueError(f"joint position q = {list(np.ravel(q))} m is outside the regular range of the linkage")
        return self._pose

    def pose(self, q) -> Pose:
        c = self._c_pose(q)
        return Pose(c.theta1, c.theta3, c.theta5, c.r2, c.r4, c.dtheta1, c.ddtheta1, np.array([c.xc, c.yc]),
                    np.array(c.jacobian[:]).reshape(2, 2))

    def forward(self, q) -> np.ndarray:
        """End-effector position (x_c, y_c) in m (eqs. 2-3)."""
        c = self._c_pose(q)
        return np.array([c.xc, c.yc])

    def jacobian(self, q) -> np.ndarray:
        """d(x_c, y_c)/d(y1, y2) (eq. 65)."""
        return np.array(self._c_pose(q).jacobian[:]).reshape(2, 2)

    def inverse(self, xc: float, yc: float) -> np.ndarray:
        """Joints (y1, y2) in m for the end effector at (x_c, y_c) (eq. 4)."""
        q = (_D * 2)()
        if self._lib.linkage_inverse(ctypes.byref(self._p), float(xc), float(yc), q):
            raise ValueError(f"end-effector position ({xc}, {yc}) m is not reachable by the linkage")
        return np.array(q[:])

    def forces(self, q, v, F_ext=(0.0, 0.0)) -> dict[str, np.ndarray]:
        """The terms of eq. 5 at (q, v) with the external force F_ext on O2: inertia (kg, diagonal), coriolis,
        gravity, external (J^T F_ext), all N per joint."""
        c = self._c_pose(q)
        self._lib.linkage_forces(ctypes.byref(self._p), ctypes.byref(c), _vec(v), float(F_ext[0]), float(F_ext[1]),
                                 ctypes.byref(self._forces))
        return {n: np.array(getattr(self._forces, n)[:]) for n, _ in self._forces._fields_}

    def accelerations(self, q, v, f, F_ext=(0.0, 0.0)) -> np.ndarray:
        """Joint accelerations (m/s^2) of eq. 5 for cylinder forces f (N, along the extension, stops included)."""
        self.forces(q, v, F_ext)
        a = (_D * 2)()
        self._lib.linkage_accelerations(ctypes.byref(self._forces), _vec(f), a)
        return np.array(a[:])

    def energy(self, q, v) -> float:
        """Kinetic plus gravitational energy of the payload, J."""
        return self._lib.linkage_energy(ctypes.byref(self._p), ctypes.byref(self._c_pose(q)), _vec(v))
