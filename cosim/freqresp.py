"""Small-signal frequency response of a transmission line terminated by a volume: the line and chamber FMUs,
linearized through Model Exchange, against the Bergh-Tijdeman (1965) analytic solution.

The simulated ratio is p_end / p_inlet, with p_inlet the pressure of the line's node at x = 0 and p_end the
pressure in the terminating volume (or, for a blocked end, at the closed end: the line's port-b flow held at 0),
as in the analytic solution.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from . import bergh_tijdeman
from .cstructs import constant
from .linear import linearize

FMU_DIR = Path(__file__).resolve().parents[1] / "fmus" / "build"


def line_volume_response(frequency_hz, line_length: float, line_diameter: float, end_volume: float,
                         pressure: float, segments: int = 24, temperature: float = 293.15,
                         line_friction: int = 2, end_polytropic_exponent: float = 1.0,
                         viscosity: float = 1.81e-5, line_model: int = 1, fmu_dir: Path = FMU_DIR) -> pd.DataFrame:
    """Gain and phase of p_end/p_inlet for a line (m, m) ending in a volume (m3, 0 = blocked end) at mean
    pressure (Pa abs).

    line_model selects the line FMU's physics (1 unsteady friction and heat transfer, 0 steady and isothermal);
    line_friction its steady friction law (2 = laminar, the small-signal limit of all three).
    end_polytropic_exponent is 1 (isothermal chamber) or in (1, 1.4] (polytropic chamber).
    Returns a DataFrame with frequency_hz, gain, phase_deg, bt_gain, bt_phase_deg.
    """
    f = np.asarray(frequency_hz, dtype=float)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f) & (f > 0)):
        raise ValueError(f"frequencies must be a non-empty list of finite values > 0 Hz, got {f.tolist()}")
    if not 1e3 <= pressure <= 2e6:
        raise ValueError(f"pressure = {pressure:g} Pa is outside the allowed range [1000, 2e+06] Pa (abs)")
    if not end_volume >= 0:
        raise ValueError(f"end_volume must be >= 0 m3 (0: blocked end), got {end_volume}")
    G = line_transfer(f, line_length, line_diameter, pressure, segments=segments, temperature=temperature,
                      line_friction=line_friction, viscosity=viscosity, line_model=line_model, fmu_dir=fmu_dir)
    g11, g12, g21, g22 = G[:, 0, 0], G[:, 0, 1], G[:, 1, 0], G[:, 1, 1]
    if end_volume > 0:
        heat_model = 0 if end_polytropic_exponent == 1.0 else 1
        common = {"T_air": temperature, "air_viscosity": viscosity}
        chamber = linearize(fmu_dir / "chamber.fmu", ["port.m_flow"], ["port.p"],
                            parameters={**common, "chamber_heat_model": heat_model,
                                        "chamber_polytropic_exponent": end_polytropic_exponent,
                                        "p_initial": pressure},
                            input_values={"port.m_flow": 0.0, "V": end_volume, "der_V": 0.0})
        H = chamber.frequency_response(f)[:, 0, 0]  # p_b = H m_b
        p_b_per_m_a = H * g21 / (1.0 - H * g22)
    else:
        p_b_per_m_a = -g21 / g22  # blocked: m_b = 0 (the limit H -> infinity)
    ratio = p_b_per_m_a / (g11 + g12 * p_b_per_m_a)

    gas = bergh_tijdeman.Gas(viscosity=viscosity, gas_constant=constant("AIR_GAS_CONSTANT"))  # models/air.h
    bt = bergh_tijdeman.pressure_ratio(f, line_length, line_diameter, end_volume, pressure, temperature, gas=gas,
                                       end_polytropic_exponent=end_polytropic_exponent)
    gain, phase = bergh_tijdeman.gain_phase(ratio)
    bt_gain, bt_phase = bergh_tijdeman.gain_phase(bt)
    return pd.DataFrame({"frequency_hz": f, "gain": gain, "phase_deg": phase, "bt_gain": bt_gain,
                         "bt_phase_deg": bt_phase})


def line_variable(name: str, fmu_dir: Path = FMU_DIR):
    """A variable of the line FMU's model description (a :class:`cosim.fmu_description.PlantVariable`: its range,
    unit, start value)."""
    from .fmu_description import plant_variables

    return plant_variables(fmu_dir / "line.fmu")[name]


def linearize_line(line_length: float, line_diameter: float, pressure: float, segments: int = 24,
                   temperature: float = 293.15, line_friction: int = 2, viscosity: float = 1.81e-5,
                   line_model: int = 1, fmu_dir: Path = FMU_DIR):
    """The line FMU linearized at rest at `pressure` (Pa): a StateSpace from [m_a, p_b] to [p_a, m_b] (SI)."""
    parameters = {"T_air": temperature, "air_viscosity": viscosity,
                  "line_length": line_length, "line_diameter": line_diameter, "line_segments": segments,
                  "line_friction": line_friction, "line_model": line_model, "p_initial": pressure}
    return linearize(fmu_dir / "line.fmu", ["port_a.m_flow", "port_b.p"], ["port_a.p", "port_b.m_flow"],
                     parameters=parameters,
                     input_values={"port_a.m_flow": 0.0, "port_b.p": pressure})


def line_transfer(frequency_hz, *args, **kwargs) -> np.ndarray:
    """Transfer matrices [p_a; m_b] = G [m_a; p_b] of :func:`linearize_line` (same arguments), shape
    (len(frequency_hz), 2, 2)."""
    return linearize_line(*args, **kwargs).frequency_response(frequency_hz)


def first_peak(frequency_hz, gain) -> tuple[float, float]:
    """Frequency (Hz) and gain of the first local maximum of a sampled gain curve (parabolic refinement)."""
    peaks = bergh_tijdeman.resonance_peaks(np.asarray(frequency_hz), np.asarray(gain, dtype=complex))
    if not peaks:
        raise ValueError("the gain curve has no resonance peak in the given frequency range")
    return peaks[0]


def plot(df: pd.DataFrame, path: Path, title: str = "") -> None:
    """Bode plot of the simulated and analytic responses, written to path (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    ax1.loglog(df.frequency_hz, df.gain, "o-", label="finite-volume FMU (linearized)")
    ax1.loglog(df.frequency_hz, df.bt_gain, "k--", label="Bergh-Tijdeman (1965)")
    ax1.set_ylabel("gain |p_end / p_inlet|")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()
    ax2.semilogx(df.frequency_hz, df.phase_deg, "o-")
    ax2.semilogx(df.frequency_hz, df.bt_phase_deg, "k--")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (Hz)")
    ax2.grid(True, which="both", alpha=0.3)
    if title:
        ax1.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
