"""Bergh-Tijdeman small-signal frequency response of one pneumatic tube with an end volume.

Reference
---------
H. Bergh & H. Tijdeman, "Theoretical and experimental results for the dynamic
response of pressure measuring systems", NLR-TR F.238, National Aero- and
Astronautical Research Institute, Amsterdam, 1965 (single tube terminated by an
end volume, i.e. their general series formula with one element).

Model
-----
Linearised, axisymmetric laminar flow in a rigid circular tube of radius ``R``
and length ``L`` (viscous shear and heat conduction to an isothermal wall
included, ``R << L``, small amplitude), terminated by a volume ``Vv``.  With the
time convention ``exp(+j omega t)``::

    rho_s  = p_s / (R_gas T)                          mean density          [kg/m^3]
    c0     = sqrt(gamma p_s / rho_s)                  adiabatic sound speed [m/s]
    alpha  = j^(3/2) R sqrt(rho_s omega / mu)         shear wave number     [-]
    n      = [1 + (gamma-1)/gamma * J2(alpha sqrt(Pr)) / J0(alpha sqrt(Pr))]^-1
                                                      polytropic factor     [-]
    phi^2  = (omega/c0)^2 * J0(alpha)/J2(alpha) * gamma/n                   [1/m^2]
    Vt     = pi R^2 L                                 tube volume           [m^3]

    p_end / p_in = 1 / [cosh(phi L) + (Vv/Vt) (sigma + 1/k) n (phi L) sinh(phi L)]

``j^(3/2) = exp(+3j pi/4)`` so that ``alpha^2 = -j R^2 rho_s omega / mu`` (the
diffusion equation ``j omega u = nu laplacian(u)`` under ``exp(+j omega t)``).
Both ``cosh(x)`` and ``x sinh(x)`` are even in ``x`` and ``J0``, ``J2`` are even
in their argument, so the result depends only on ``alpha^2`` and ``phi^2``: the
branch of either square root does not matter.  With this convention the phase
of ``p_end/p_in`` is negative (lagging) and the low-frequency limit is ``1``.

Limits: for large shear wave numbers ``J2/J0 -> -1``, so ``n -> gamma``
(adiabatic) and ``phi -> j omega / c0`` (lossless); for small ones ``n -> 1``
(isothermal).  The lossless, blocked-end (``Vv = 0``) tube resonates at
``c0 / (4 L)``.

All functions are pure (no global state); inputs are SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import jve

__all__ = [
    "Gas",
    "AIR",
    "pressure_ratio",
    "resonance_peaks",
    "first_resonance",
    "gain_phase",
    "step_response",
]


def _check(value, name: str, rule: str, ok, unit: str = "") -> float:
    """Validate one scalar parameter; raise ValueError naming it, its value and range."""
    unit_txt = f" {unit}" if unit else ""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a real number{' ' + rule + unit_txt if rule else ''}, got {value!r}"
        ) from None
    if not np.isfinite(v) or not ok(v):
        raise ValueError(f"{name} must be {rule}{unit_txt}, got {value!r}")
    return v


@dataclass(frozen=True)
class Gas:
    """Thermophysical properties of the (ideal) gas in the line.

    Attributes
    ----------
    gamma : float
        Ratio of specific heats cp/cv [-], must be > 1.
    gas_constant : float
        Specific gas constant R_gas = R_universal / molar_mass [J/(kg K)], > 0.
    prandtl : float
        Prandtl number mu cp / lambda [-], > 0.
    viscosity : float
        Dynamic viscosity mu [Pa s], > 0 (taken constant, not temperature
        corrected).
    """

    # Dry air near room temperature: cp/cv = 1.40 (ideal diatomic gas, 7/5;
    # handbook values for air at 300 K are 1.400).
    gamma: float = 1.4
    # Dry air: R_universal / M = 8.314462618 / 0.0289647 = 287.05 J/(kg K)
    # (value of the ICAO / ISO 2533 standard atmosphere).
    gas_constant: float = 287.05
    # Dry air at about 300 K: Pr = 0.707 (Incropera & DeWitt, Table A.4).
    prandtl: float = 0.707
    # Dry air at about 20 degC, 1 atm: mu ~ 1.82e-5 Pa s (handbook tables,
    # e.g. CRC Handbook of Chemistry and Physics, "Viscosity of air").
    viscosity: float = 1.82e-5

    def __post_init__(self) -> None:
        _check(self.gamma, "gamma", "> 1", lambda v: v > 1.0, unit="")
        _check(self.gas_constant, "gas_constant", "> 0", lambda v: v > 0.0, unit="J/(kg K)")
        _check(self.prandtl, "prandtl", "> 0", lambda v: v > 0.0, unit="")
        _check(self.viscosity, "viscosity", "> 0", lambda v: v > 0.0, unit="Pa s")


AIR = Gas()


def pressure_ratio(
    frequency_hz,
    line_length: float,
    line_diameter: float,
    end_volume: float,
    mean_pressure: float,
    temperature: float = 293.15,
    gas: Gas = AIR,
    end_polytropic_exponent: float = 1.0,
    sigma: float = 0.0,
) -> np.ndarray:
    """Complex pressure transfer ratio p_end / p_inlet of a tube with an end volume.

    Parameters
    ----------
    frequency_hz : array_like
        Frequency f [Hz], finite and >= 0. ``f = 0`` returns exactly ``1+0j``.
    line_length : float
        Tube length L [m], > 0.
    line_diameter : float
        Tube inner diameter D = 2 R [m], > 0.
    end_volume : float
        Terminating volume Vv [m^3], >= 0 (0 = blocked end).
    mean_pressure : float
        Mean (absolute) pressure p_s [Pa], > 0.
    temperature : float
        Mean gas temperature T [K], > 0 (default 293.15 K).
    gas : Gas
        Gas properties (default: :data:`AIR`).
    end_polytropic_exponent : float
        Polytropic exponent k of the end volume [-], between 1 (isothermal)
        and ``gas.gamma`` (adiabatic). Default 1.0.
    sigma : float
        Dimensionless relative increase of the end volume due to diaphragm
        deflection, (dVv/Vv)/(dp/p_s) [-], >= 0. Default 0.

    Returns
    -------
    numpy.ndarray of complex
        p_end / p_inlet [-], same shape as ``frequency_hz``.
    """
    if not isinstance(gas, Gas):
        raise ValueError(f"gas must be a Gas instance, got {gas!r}")
    L = _check(line_length, "line_length", "> 0", lambda v: v > 0.0, unit="m")
    D = _check(line_diameter, "line_diameter", "> 0", lambda v: v > 0.0, unit="m")
    Vv = _check(end_volume, "end_volume", ">= 0", lambda v: v >= 0.0, unit="m^3")
    ps = _check(mean_pressure, "mean_pressure", "> 0", lambda v: v > 0.0, unit="Pa")
    T = _check(temperature, "temperature", "> 0", lambda v: v > 0.0, unit="K")
    k = _check(
        end_polytropic_exponent,
        "end_polytropic_exponent",
        f"between 1 and gas.gamma = {gas.gamma:g} (inclusive)",
        lambda v: 1.0 <= v <= gas.gamma,
    )
    sig = _check(sigma, "sigma", ">= 0", lambda v: v >= 0.0)

    try:
        f = np.asarray(frequency_hz, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"frequency_hz must be real numbers >= 0 Hz, got {frequency_hz!r}"
        ) from None
    bad = ~np.isfinite(f) | (f < 0.0)
    if np.any(bad):
        first_bad = f[bad].flat[0]
        raise ValueError(f"frequency_hz must be finite and >= 0 Hz, got {first_bad!r}")

    R = 0.5 * D
    gamma = gas.gamma
    rho = ps / (gas.gas_constant * T)
    c0 = np.sqrt(gamma * ps / rho)
    Vt = np.pi * R**2 * L

    out = np.ones(f.shape, dtype=complex)
    pos = f > 0.0
    if not np.any(pos):
        return out

    omega = 2.0 * np.pi * f[pos]
    j32 = np.exp(0.75j * np.pi)  # j^(3/2)
    alpha = j32 * R * np.sqrt(rho * omega / gas.viscosity)

    # Exponentially scaled Bessel functions: the common factor exp(-|Im z|)
    # cancels in the ratios and avoids overflow at large shear wave numbers.
    a_t = alpha * np.sqrt(gas.prandtl)
    n = 1.0 / (1.0 + (gamma - 1.0) / gamma * jve(2, a_t) / jve(0, a_t))
    phi2 = (omega / c0) ** 2 * (jve(0, alpha) / jve(2, alpha)) * (gamma / n)

    x = np.sqrt(phi2) * L  # principal branch, Re(x) >= 0 (branch irrelevant)
    b = (Vv / Vt) * (sig + 1.0 / k) * n  # end-volume coefficient
    # 1 / (cosh x + b x sinh x) written with e = exp(-2x), |e| <= 1, so that it
    # neither overflows nor loses accuracy for strongly attenuated lines.
    e = np.exp(-2.0 * x)
    ratio = 2.0 * np.exp(-x) / ((1.0 + e) + b * x * (1.0 - e))
    out[pos] = ratio
    return out


def gain_phase(ratio) -> tuple[np.ndarray, np.ndarray]:
    """Gain and unwrapped phase of a complex frequency response.

    Parameters
    ----------
    ratio : array_like of complex
        Frequency response samples on an increasing frequency grid (1-D). The
        grid should start at a low frequency (phase near 0) and be dense
        enough that the phase changes by less than 180 deg between samples.

    Returns
    -------
    gain : numpy.ndarray
        |ratio| [-].
    phase_deg : numpy.ndarray
        Continuous (unwrapped) phase [deg]; a lagging response is negative.
    """
    r = np.asarray(ratio, dtype=complex)
    gain = np.abs(r)
    if r.ndim == 0:
        return gain, np.degrees(np.angle(r))
    phase = np.degrees(np.unwrap(np.angle(r), axis=-1))
    return gain, phase


def _parabolic_vertex(x0, x1, x2, y0, y1, y2) -> tuple[float, float]:
    """Vertex of the parabola through three points (non-uniform spacing allowed)."""
    d0 = (y1 - y0) / (x1 - x0)
    d1 = (y2 - y1) / (x2 - x1)
    a = (d1 - d0) / (x2 - x0)  # second divided difference (curvature / 2)
    if a >= 0.0 or not np.isfinite(a):
        return float(x1), float(y1)
    # y = y1 + d*(x - x1) + a*(x - x1)^2 with slope at x1 from the two chords
    d = d0 + a * (x1 - x0)
    xv = x1 - d / (2.0 * a)
    xv = min(max(xv, x0), x2)
    yv = y1 + d * (xv - x1) + a * (xv - x1) ** 2
    return float(xv), float(yv)


def resonance_peaks(frequency_hz, ratio) -> list[tuple[float, float]]:
    """Local maxima of |ratio|, refined by parabolic interpolation.

    Parameters
    ----------
    frequency_hz : array_like
        Strictly increasing 1-D frequency grid [Hz]; should be dense compared
        with the peak widths.
    ratio : array_like of complex
        Response samples on that grid (e.g. from :func:`pressure_ratio`).

    Returns
    -------
    list of (frequency_hz, gain)
        Interior local maxima in increasing frequency, each refined by the
        parabola through the sample maximum and its two neighbours.
    """
    f = np.asarray(frequency_hz, dtype=float)
    g = np.abs(np.asarray(ratio, dtype=complex))
    if f.ndim != 1 or g.shape != f.shape:
        raise ValueError(
            f"frequency_hz and ratio must be 1-D arrays of equal length, got shapes "
            f"{f.shape} and {g.shape}"
        )
    if f.size >= 2 and not np.all(np.diff(f) > 0.0):
        raise ValueError("frequency_hz must be strictly increasing")
    peaks: list[tuple[float, float]] = []
    if f.size < 3:
        return peaks
    is_peak = (g[1:-1] > g[:-2]) & (g[1:-1] >= g[2:])
    for i in np.nonzero(is_peak)[0] + 1:
        peaks.append(_parabolic_vertex(f[i - 1], f[i], f[i + 1], g[i - 1], g[i], g[i + 1]))
    return peaks


def first_resonance(
    line_length: float,
    line_diameter: float,
    end_volume: float,
    mean_pressure: float,
    temperature: float = 293.15,
    gas: Gas = AIR,
    end_polytropic_exponent: float = 1.0,
    f_max: float | None = None,
    sigma: float = 0.0,
) -> tuple[float, float]:
    """Frequency and gain of the first (lowest) resonance peak of |p_end/p_in|.

    A dense linear grid on (0, f_max] is scanned for the first local maximum
    of the gain; the bracket around it is then repeatedly re-sampled more
    finely and the result refined by parabolic interpolation.

    Parameters
    ----------
    line_length, line_diameter, end_volume, mean_pressure, temperature, gas,
    end_polytropic_exponent, sigma
        As in :func:`pressure_ratio` (SI units: m, m, m^3, Pa, K).
    f_max : float, optional
        Upper end of the scan [Hz], > 0. Default ``2 c0 / (4 L)`` with
        ``c0 = sqrt(gamma R_gas T)``: the first peak lies at or below the
        lossless quarter-wave frequency ``c0/(4L)`` (losses, heat conduction
        and the end volume all lower it), and the second lossless peak is at
        ``3 c0/(4L)``.

    Returns
    -------
    (frequency_hz, gain) : tuple of float
        Peak frequency [Hz] and gain |p_end/p_in| at the peak [-].

    Raises
    ------
    ValueError
        On invalid parameters, or if the gain has no local maximum below f_max
        (over-damped line).
    """
    L = _check(line_length, "line_length", "> 0", lambda v: v > 0.0, unit="m")
    T = _check(temperature, "temperature", "> 0", lambda v: v > 0.0, unit="K")
    if not isinstance(gas, Gas):
        raise ValueError(f"gas must be a Gas instance, got {gas!r}")
    if f_max is None:
        c0 = np.sqrt(gas.gamma * gas.gas_constant * T)
        f_max = 2.0 * c0 / (4.0 * L)
    else:
        f_max = _check(f_max, "f_max", "> 0", lambda v: v > 0.0, unit="Hz")

    def response(freq):
        return pressure_ratio(
            freq, line_length, line_diameter, end_volume, mean_pressure,
            temperature=temperature, gas=gas,
            end_polytropic_exponent=end_polytropic_exponent, sigma=sigma,
        )

    n_grid = 4001
    grid = np.linspace(0.0, f_max, n_grid)
    gain = np.abs(response(grid))
    is_peak = (gain[1:-1] > gain[:-2]) & (gain[1:-1] >= gain[2:])
    idx = np.nonzero(is_peak)[0]
    if idx.size == 0:
        raise ValueError(
            f"no resonance peak of |p_end/p_in| found in 0..{f_max:g} Hz "
            "(over-damped line or f_max too low)"
        )
    i = int(idx[0]) + 1
    lo, hi = grid[i - 1], grid[i + 1]
    # Zoom: resample the bracket; a narrow (lightly damped) peak can be much
    # narrower than the coarse grid step.
    for _ in range(8):
        sub = np.linspace(lo, hi, 41)
        g = np.abs(response(sub))
        m = int(np.clip(np.argmax(g), 1, sub.size - 2))
        lo, hi = sub[m - 1], sub[m + 1]
        if hi - lo <= 1e-9 * max(sub[m], 1.0):
            break
    return _parabolic_vertex(sub[m - 1], sub[m], sub[m + 1], g[m - 1], g[m], g[m + 1])


def step_response(time_s, ratio, f_max: float, df: float = None) -> np.ndarray:
    """Unit-step response of a causal, stable, real system from its frequency response (numerical inverse).

    For a causal real impulse response h, the step response is
    ``y(t) = (2/pi) int_0^inf Re H(j w) sin(w t) / w dw`` (the odd part of h cancels the even part for t > 0);
    integrated here with the trapezoidal rule on f in [0, f_max] at spacing df, with ``Re H / w`` taken as its
    limit at 0. The response must be negligible beyond f_max and df small against 1/t (default
    ``1 / (40 max(t))``).

    Parameters
    ----------
    time_s : array_like
        Times t >= 0 [s].
    ratio : callable
        ``ratio(frequency_hz) -> complex array``, e.g. ``lambda f: pressure_ratio(f, ...)``.
    f_max : float
        Upper end of the integral [Hz].
    df : float, optional
        Frequency step [Hz].

    Returns
    -------
    numpy.ndarray
        y(t) [-], y(0) = 0 and y -> H(0) as t grows.
    """
    t = np.atleast_1d(np.asarray(time_s, dtype=float))
    f_max = _check(f_max, "f_max", "> 0", lambda v: v > 0.0, unit="Hz")
    if df is None:
        df = 1.0 / (40.0 * max(float(np.max(t)), 1e-9))
    df = _check(df, "df", "> 0", lambda v: v > 0.0, unit="Hz")
    f = np.arange(0.0, f_max + 0.5 * df, df)
    re = np.real(np.asarray(ratio(f), dtype=complex))
    w = 2.0 * np.pi * f
    weights = np.full(f.size, df * 2.0 * np.pi)
    weights[[0, -1]] *= 0.5
    out = np.empty(t.size)
    for i, ti in enumerate(t):
        kernel = np.where(w > 0, np.sin(w * ti) / np.where(w > 0, w, 1.0), ti)
        out[i] = (2.0 / np.pi) * np.sum(weights * re * kernel)
    return out
