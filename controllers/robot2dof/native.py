"""The robot's controllers in C (controllers/robot2dof/*.c, built by ``make fmus`` into fmus/build/librobot2dof.so)
through ctypes. The structs are built from the field lists the library reports (``robot_control_layout``), so the
layouts are declared once, in the C headers."""

from __future__ import annotations

import ctypes
from pathlib import Path

from cosim.cstructs import structure

__all__ = ["LIBRARY_PATH", "library", "struct", "STRUCTS"]

LIBRARY_PATH = Path(__file__).resolve().parents[2] / "fmus" / "build" / "librobot2dof.so"

_D = ctypes.c_double
_LIB = None
STRUCTS: dict[str, type] = {}


def _build_structs(lib) -> None:
    """The structs of control.h, backstepping.h, impedance.h from the library's own layout string (field lists
    declared once in the headers; RobotModel starts with the models' LinkageParams and ValveTable, whose layouts
    come from fmus/build/layout.json), each checked against the size C reports."""
    lib.robot_control_layout.restype = ctypes.c_char_p
    for part in lib.robot_control_layout().decode().split(";"):
        name, size, body = part.split(":", 2)
        fields = [("linkage", structure("LinkageParams")), ("valve", structure("ValveTable"))] if name == "RobotModel" else []
        for item in filter(None, body.split(",")):
            field, count = item.split("=")
            fields.append((field, _D * int(count)))
        cls = type(name, (ctypes.Structure,), {"_fields_": fields})
        if ctypes.sizeof(cls) != int(size):
            raise RuntimeError(f"{name}: the ctypes layout has {ctypes.sizeof(cls)} bytes, C says {size}")
        STRUCTS[name] = cls


def library() -> ctypes.CDLL:
    """librobot2dof (loaded once) with its structs in STRUCTS and the prototypes the controllers use.

    Raises FileNotFoundError telling to run ``make fmus`` when it has not been built."""
    global _LIB
    if _LIB is None:
        if not LIBRARY_PATH.is_file():
            raise FileNotFoundError(f"{LIBRARY_PATH} not found: the robot's controllers run in it. Build it with "
                                    f"`make fmus` in {LIBRARY_PATH.parents[2]}")
        lib = ctypes.CDLL(str(LIBRARY_PATH))
        _build_structs(lib)
        S = {n: ctypes.POINTER(c) for n, c in STRUCTS.items()}
        model, inputs, outputs = S["RobotModel"], S["RobotInputs"], S["RobotOutputs"]
        for kind, gains, state in (("backstepping", "BacksteppingGains", "BacksteppingState"),
                                   ("impedance", "ImpedanceGains", "ImpedanceState")):
            ev, st = getattr(lib, f"{kind}_evaluate"), getattr(lib, f"{kind}_step")
            ev.restype = st.restype = ctypes.c_int
            ev.argtypes = [model, S[gains], S[state], inputs, outputs]
            st.argtypes = [model, S[gains], S[state], inputs, _D, outputs]
        lib.robot_model_check.restype = ctypes.c_int
        lib.robot_model_check.argtypes = [model, ctypes.c_char_p, ctypes.c_size_t]
        lib.robot_valve_command.restype = _D
        lib.robot_valve_command.argtypes = [model, _D, _D, ctypes.POINTER(ctypes.c_int)]
        lib.robot_joint_gains.restype = ctypes.c_int
        lib.robot_joint_gains.argtypes = [_D, _D, _D, ctypes.POINTER(_D), ctypes.POINTER(_D)]
        _LIB = lib
    return _LIB


def struct(name: str) -> type:
    """The ctypes class of one of the library's structs (RobotModel, RobotInputs, RobotOutputs, ...)."""
    library()
    return STRUCTS[name]
