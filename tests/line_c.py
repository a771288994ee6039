"""ctypes bindings of models/line*.h in fmus/build/libpneumatic.so, for the line's model-level tests."""
from __future__ import annotations

import ctypes

import numpy as np

from conftest import BUILD

d, i, P = ctypes.c_double, ctypes.c_int, ctypes.POINTER(ctypes.c_double)


class LineParams(ctypes.Structure):
    _fields_ = [("length", d), ("diameter", d), ("temperature", d), ("viscosity", d), ("segments", i),
                ("friction", i), ("model", i)]


class LinePortInputs(ctypes.Structure):
    _fields_ = [("m_flow_a", d), ("T_a", d), ("p_b", d), ("T_b", d)]


class LinePortOutputs(ctypes.Structure):
    _fields_ = [("p_a", d), ("T_a", d), ("m_flow_b", d), ("T_b", d)]


class LineFrictionFace(ctypes.Structure):
    _fields_ = [("steady", d), ("nu_R2", d), ("shift", d)]


lib = ctypes.CDLL(str(BUILD / "libpneumatic.so"))
for name, res, args in [
    ("line_state_count", ctypes.c_size_t, [ctypes.POINTER(LineParams)]),
    ("line_initial_state", None, [ctypes.POINTER(LineParams), d, P]),
    ("line_derivatives", i, [ctypes.POINTER(LineParams), P, ctypes.POINTER(LinePortInputs), P,
                             ctypes.POINTER(LinePortOutputs), ctypes.c_char_p, ctypes.c_size_t]),
    ("line_mass", d, [ctypes.POINTER(LineParams), P]),
    ("line_internal_energy", d, [ctypes.POINTER(LineParams), P]),
    ("line_wall_heat_flow", d, [ctypes.POINTER(LineParams), P]),
    ("line_stiff_size", ctypes.c_size_t, [ctypes.POINTER(LineParams)]),
    ("line_stiff_freeze", None, [ctypes.POINTER(LineParams), P, ctypes.POINTER(LinePortInputs), d, P]),
    ("line_stiff_apply", None, [ctypes.POINTER(LineParams), P, P, P]),
    ("line_stiff_solve", None, [ctypes.POINTER(LineParams), P, d, P]),
    ("line_friction_coefficient", d, [i, d, d, d, d]),
    ("line_friction_turbulent_shift", d, [i, d]),
    ("line_friction_unsteady", d, [ctypes.POINTER(LineFrictionFace), d, P, P]),
    ("line_friction_apply", None, [ctypes.POINTER(LineFrictionFace), d, P, P, P]),
    ("line_friction_solve", None, [ctypes.POINTER(LineFrictionFace), d, P, P]),
    ("line_thermal_apply", None, [d, P, P]),
    ("line_thermal_solve", None, [d, d, P]),
]:
    f = getattr(lib, name)
    f.restype, f.argtypes = res, args

FRICTION_TERMS, THERMAL_MODES = 5, 4
friction_m = np.array((d * FRICTION_TERMS).in_dll(lib, "line_friction_m"))
friction_n = np.array((d * FRICTION_TERMS).in_dll(lib, "line_friction_n"))
thermal_c = np.array((d * THERMAL_MODES).in_dll(lib, "line_thermal_c"))
thermal_d = np.array((d * THERMAL_MODES).in_dll(lib, "line_thermal_d"))


def vec(x) -> ctypes.Array:
    x = np.asarray(x, dtype=float)
    return (d * x.size)(*x)


class Line:
    """One line of the C model: state size, initial state, derivatives, diagnostics, stiff operator."""

    def __init__(self, length=10.0, diameter=0.004, segments=20, model=1, friction=0, temperature=293.15,
                 viscosity=1.81e-5):
        self.p = LineParams(length, diameter, temperature, viscosity, segments, friction, model)
        self.n = lib.line_state_count(ctypes.byref(self.p))
        self.message = ctypes.create_string_buffer(512)

    def initial(self, p0):
        x = (d * self.n)()
        lib.line_initial_state(ctypes.byref(self.p), p0, x)
        return np.array(x)

    def derivatives(self, x, m_flow_a=0.0, p_b=1e5, T_a=293.15, T_b=293.15):
        dx, out = (d * self.n)(), LinePortOutputs()
        inputs = LinePortInputs(m_flow_a, T_a, p_b, T_b)
        if lib.line_derivatives(ctypes.byref(self.p), vec(x), ctypes.byref(inputs), dx, ctypes.byref(out),
                                self.message, 512):
            raise ValueError(self.message.value.decode())
        return np.array(dx), out

    def mass(self, x):
        return lib.line_mass(ctypes.byref(self.p), vec(x))

    def energy(self, x):
        return lib.line_internal_energy(ctypes.byref(self.p), vec(x))

    def heat(self, x):
        return lib.line_wall_heat_flow(ctypes.byref(self.p), vec(x))

    def operator(self, x, p_b=1e5, T_b=293.15, inlet_conductance=0.0):
        op = (d * lib.line_stiff_size(ctypes.byref(self.p)))()
        lib.line_stiff_freeze(ctypes.byref(self.p), vec(x), ctypes.byref(LinePortInputs(0.0, 293.15, p_b, T_b)),
                              inlet_conductance, op)
        return op

    def apply(self, op, v):
        out = (d * self.n)()
        lib.line_stiff_apply(ctypes.byref(self.p), op, vec(v), out)
        return np.array(out)

    def solve(self, op, g, r):
        r = vec(r)
        lib.line_stiff_solve(ctypes.byref(self.p), op, g, r)
        return np.array(r)
