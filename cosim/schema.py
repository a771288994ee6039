"""The scenario file's schema: every key, its type, default and check (validated by :mod:`cosim.scenario`).

Paths are relative to the repository (:data:`REPO`)::

    name        = "turkseven_smc"  # str, default: the file's stem
    description = "..."            # str, default ""
    duration    = 6.0              # s, > 0, an integer multiple of `step`       (required)
    step        = 1e-3             # s, > 0: communication step = controller sample time (default 1e-3)
    window      = [2.0, 6.0]       # s, evaluation window [t0, t1] of the metrics, 0 <= t0 < t1 <= duration
                                   #    (default [0, duration])
    realtime    = false            # pace the run in real time: true, false, or a real-time factor > 0
                                   #    (default: true for plant.kind = "rig", else false; cosim.realtime)

    [plant]
    fmu = "fmus/build/actuator.fmu"          # str (required); the FMU's contract (fmus/contracts/<plant>.csv,
                                             #   cosim.contracts) says how the loop is wired
    [plant.parameters]                       # FMU parameters, checked against the FMU's modelDescription:
    line_length = 10.0                       #   name (close matches), type (Real/Integer/Boolean), [min, max];
                                             #   or a parameter alias of the contract, which sets each of its
                                             #   targets not given explicitly here
    kind = "fmu"                             # "fmu" (default) | "rig": the plant is the rig at `address`, through
    address = "127.0.0.1:50000"              #   the rig adapter FMU ([plant.rig]: its parameters); plant.fmu and
                                             #   its parameters then describe the rig (cosim.rig)

    [controller]
    kind = "smc"                             # a controller registered for the plant (cosim.registry) (required)
    stiffness = 1500.0                       # a controller that owns its task (class attribute task_keys: the
                                             #   robot's) takes those keys here, checked by the controller;
                                             #   its contract then tracks no output and there is no [reference]
    [controller.gains]                       # optional; missing gains come from the tuning rule
    [controller.model]                       # optional: plant-parameter overrides seen only by the
                                             #   controller (model mismatch); default: the plant's values

    [disturbance]                            # a plant with disturbance inputs (the robot): a planar force on them,
    magnitude = 50.0                         #   keys and defaults in cosim.disturbance (N, deg from +x, s)

    [reference]                              # the reference signal of the contract's tracked output
    type = "sine"                            #   (actuator: F_ref, N)
                                             # "step" | "sine" | "chirp" | "csv"           (required)
    # step : final (required), initial = 0, time = 0 (s, < duration)
    # sine : amplitude, frequency_hz (required, > 0), offset = 0, phase_deg = 0
    # chirp: amplitude, f0_hz, f1_hz (required, > 0), offset = 0, duration = run duration (s, > 0)
    # csv  : path (required), time_column = "time", value_column = "value" (piecewise linear; every value a
    #        finite number)

    [sensors]                                # between the plant outputs and the controller inputs
    seed = 0                                 # int >= 0; sensor NAME draws from its own stream
                                             #   default_rng(SeedSequence(seed, spawn_key=(crc32(NAME),)))
    [sensors.F_load]                         # one table per plant output read by the controller
    noise_std = 0.05                         #   Gaussian noise std, the signal's unit, >= 0 (default 0)
    quantization = 0.01                      #   quantization step, >= 0 (default 0: none); applied after the noise

    [record]
    plant = ["p_valve_a", ...]               # plant variables recorded (default: every output of the contract)
    controller = []                          # controller internal variables (Block.variables) recorded
    every = 1                                # int >= 1: write every n-th row to trace.csv (metrics use all)

Overrides (``--set KEY=VALUE``, :mod:`cosim.overrides`): VALUE is a TOML literal (``5``, ``2.5e-3``, ``true``,
``"step"``, ``[1, 2]``, ``{type = "step", final = 10}``); a value that is not valid TOML is taken as a bare
string.  KEY is a dotted path into the tables (``reference.frequency_hz``, ``controller.gains.k_p``); an
un-dotted key that is not a top-level key but a parameter (or parameter alias) of the plant goes to
``plant.parameters`` (``line_length=5``), and so does ``plant.NAME``.  Setting ``reference.type`` starts a new
reference table (a step has no ``frequency_hz``): give its other keys as further ``--set``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = ["REPO", "TOP_KEYS", "REQUIRED", "REFERENCE_KEYS", "SENSOR_KEYS", "RECORD_KEYS", "resolve_path"]

REPO = Path(__file__).resolve().parents[1]
"""Relative paths in a scenario (plant FMU, CSV reference) are relative to this directory."""

TOP_KEYS = ("name", "description", "duration", "step", "window", "plant", "controller", "reference", "disturbance",
            "sensors", "record", "realtime")
PLANT_KEYS = ("fmu", "parameters", "kind", "address", "rig")  # the last three: cosim.rig
CONTROLLER_KEYS = ("kind", "gains", "model")
RECORD_KEYS = ("plant", "controller", "every")
SENSOR_KEYS = ("noise_std", "quantization")

REQUIRED = object()
"""Marks a key without a default."""

REFERENCE_KEYS: dict[str, dict[str, Any]] = {
    "step": {"final": REQUIRED, "initial": 0.0, "time": 0.0},
    "sine": {"amplitude": REQUIRED, "frequency_hz": REQUIRED, "offset": 0.0, "phase_deg": 0.0},
    "chirp": {"amplitude": REQUIRED, "f0_hz": REQUIRED, "f1_hz": REQUIRED, "offset": 0.0, "duration": None},
    "csv": {"path": REQUIRED, "time_column": "time", "value_column": "value"},
}
"""reference type -> {key: default}."""


def resolve_path(p: str, base: Path = REPO) -> Path:
    """A scenario path: ``~`` expanded, relative to ``base``."""
    path = Path(os.path.expanduser(p))
    return path if path.is_absolute() else base / path
