"""Tests for cosim.bergh_tijdeman (Bergh-Tijdeman 1965 single tube + end volume)."""

import numpy as np
import pytest

from cosim.bergh_tijdeman import (
    AIR,
    Gas,
    first_resonance,
    gain_phase,
    pressure_ratio,
    resonance_peaks,
)

ATM = 101325.0  # Pa
T_CHECK = 288.15  # K
K_CHECK = 1.4  # end-volume polytropic exponent used for the check values

# Check values hard-coded from shared/data/bergh-tijdeman-checks.md (relative to
# the repository: ../shared/data/bergh-tijdeman-checks.md), which derives them from
# H. Bergh & H. Tijdeman, NLR-TR F.238 (1965), Figs. 9-20 (digitized points in the
# public repository pjsjipt/TubePressure.jl, notebooks/points/).
# Conditions: air gamma 1.4, R 287.05 J/(kg K), Pr 0.707, mu 1.82e-5 Pa s,
# T 288.15 K, end-volume k = 1.4, sigma = 0.
# (radius m, length m, end volume m^3, mean pressure Pa, first peak (Hz, gain),
#  second peak (Hz, gain) or None)
CHECK_CASES = [
    (0.75e-3, 1.0, 300e-9, 1.0 * ATM, (56.8, 2.15), (190.8, 1.16)),
    (1.25e-3, 3.0, 300e-9, 1.0 * ATM, (21.4, 2.14), (71.6, 1.29)),
    (0.75e-3, 1.0, 100e-9, 1.0 * ATM, (62.6, 2.23), (209.0, 1.33)),
    (0.75e-3, 1.0, 1000e-9, 1.0 * ATM, (43.2, 1.84), (163.0, 0.70)),
    (0.75e-3, 1.0, 300e-9, 0.5 * ATM, (46.4, 1.28), None),
    (0.75e-3, 1.0, 300e-9, 2.0 * ATM, (61.2, 3.36), None),
]
# Phase points for the first configuration (same source): (Hz, degrees)
PHASE_POINTS = [(49.0, -58.0), (85.0, -147.0), (190.0, -257.6)]

FREQ_TOL = 0.01  # relative
GAIN_TOL = 0.03  # absolute
PHASE_TOL = 3.0  # degrees


def _ratio(f, radius, length, volume, pressure, **kw):
    return pressure_ratio(
        f, length, 2.0 * radius, volume, pressure,
        temperature=T_CHECK, gas=AIR, end_polytropic_exponent=K_CHECK, **kw,
    )


def _case_id(case):
    r, L, V, p = case[:4]
    return f"R{r*1e3:g}mm-L{L:g}m-V{V*1e9:g}mm3-p{p/ATM:g}atm"


@pytest.mark.parametrize("case", CHECK_CASES, ids=_case_id)
def test_peaks_match_check_table(case):
    radius, length, volume, pressure, first, second = case
    f = np.linspace(0.0, 250.0 / length, 50001)
    peaks = resonance_peaks(f, _ratio(f, radius, length, volume, pressure))
    assert len(peaks) >= 2
    expected = [first] if second is None else [first, second]
    for (f_got, g_got), (f_exp, g_exp) in zip(peaks, expected):
        assert f_got == pytest.approx(f_exp, rel=FREQ_TOL)
        assert g_got == pytest.approx(g_exp, abs=GAIN_TOL)


@pytest.mark.parametrize("case", CHECK_CASES, ids=_case_id)
def test_first_resonance_matches_check_table(case):
    radius, length, volume, pressure, (f_exp, g_exp), _ = case
    f_got, g_got = first_resonance(
        length, 2.0 * radius, volume, pressure,
        temperature=T_CHECK, gas=AIR, end_polytropic_exponent=K_CHECK,
    )
    assert f_got == pytest.approx(f_exp, rel=FREQ_TOL)
    assert g_got == pytest.approx(g_exp, abs=GAIN_TOL)


def test_phase_points_first_case():
    radius, length, volume, pressure = CHECK_CASES[0][:4]
    f = np.linspace(0.0, 250.0, 25001)  # 0.01 Hz step, starts at 0 Hz
    _, phase = gain_phase(_ratio(f, radius, length, volume, pressure))
    for f_pt, ph_exp in PHASE_POINTS:
        assert np.interp(f_pt, f, phase) == pytest.approx(ph_exp, abs=PHASE_TOL)


@pytest.mark.parametrize("case", CHECK_CASES, ids=_case_id)
def test_phase_lags_and_decreases(case):
    radius, length, volume, pressure = case[:4]
    f = np.linspace(0.0, 1000.0 / length, 20001)
    gain, phase = gain_phase(_ratio(f, radius, length, volume, pressure))
    assert phase[0] == 0.0
    assert np.all(phase[1:] < 0.0)
    assert np.all(np.diff(phase) < 0.0)
    assert np.all(np.isfinite(gain))


@pytest.mark.parametrize("case", CHECK_CASES, ids=_case_id)
def test_low_frequency_limit(case):
    radius, length, volume, pressure = case[:4]
    gain, phase = gain_phase(_ratio(np.array([0.01]), radius, length, volume, pressure))
    assert abs(gain[0] - 1.0) < 1e-3
    assert abs(phase[0]) < 0.5


def test_zero_frequency_is_exactly_one():
    r = pressure_ratio(np.array([0.0, 0.0, 10.0]), 1.0, 1.5e-3, 300e-9, ATM)
    assert r.dtype == complex
    assert r[0] == 1.0 + 0.0j and r[1] == 1.0 + 0.0j
    assert np.all(np.isfinite(r))
    r0 = pressure_ratio(0.0, 1.0, 1.5e-3, 300e-9, ATM)
    assert r0.shape == () and r0 == 1.0 + 0.0j


def test_shape_preserved():
    f = np.linspace(1.0, 100.0, 12).reshape(3, 4)
    assert pressure_ratio(f, 1.0, 1.5e-3, 300e-9, ATM).shape == (3, 4)


def test_lossless_blocked_end_quarter_wave():
    gas = Gas(viscosity=1e-12)
    length = 1.0
    c0 = np.sqrt(gas.gamma * gas.gas_constant * T_CHECK)
    f_qw = c0 / (4.0 * length)
    f_pk, g_pk = first_resonance(
        length, 1.5e-3, 0.0, ATM, temperature=T_CHECK, gas=gas,
        end_polytropic_exponent=K_CHECK,
    )
    assert f_pk == pytest.approx(f_qw, rel=0.02)
    assert g_pk > 100.0


def test_lossless_matches_acoustic_line_with_end_compliance():
    # Nearly inviscid gas: p_end/p_in -> 1/(cos t - (Vv/Vt)(gamma/k) t sin t), t = w L / c0
    gas = Gas(viscosity=1e-12)
    length, diameter, volume, k = 1.0, 1.5e-3, 300e-9, 1.2
    c0 = np.sqrt(gas.gamma * gas.gas_constant * T_CHECK)
    vt = np.pi * (diameter / 2) ** 2 * length
    f = np.array([5.0, 20.0, 40.0, 120.0])
    t = 2 * np.pi * f * length / c0
    expected = 1.0 / (np.cos(t) - (volume / vt) * (gas.gamma / k) * t * np.sin(t))
    got = pressure_ratio(f, length, diameter, volume, ATM, temperature=T_CHECK,
                         gas=gas, end_polytropic_exponent=k)
    np.testing.assert_allclose(got, expected, rtol=1e-3)


def test_sigma_acts_like_extra_volume():
    # (sigma + 1/k) multiplies Vv: sigma = 1/k with Vv equals 2 Vv with sigma = 0.
    f = np.linspace(1.0, 300.0, 50)
    a = pressure_ratio(f, 1.0, 1.5e-3, 300e-9, ATM, end_polytropic_exponent=1.25, sigma=0.8)
    b = pressure_ratio(f, 1.0, 1.5e-3, 600e-9, ATM, end_polytropic_exponent=1.25)
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_resonance_peaks_parabolic_refinement():
    f = np.linspace(0.0, 10.0, 11)
    g = 5.0 - (f - 4.3) ** 2  # exact parabola, vertex between samples
    peaks = resonance_peaks(f, g.astype(complex))
    assert len(peaks) == 1
    assert peaks[0][0] == pytest.approx(4.3, abs=1e-12)
    assert peaks[0][1] == pytest.approx(5.0, abs=1e-12)


def test_gain_phase_unwraps():
    phase_true = np.linspace(0.0, -6.0 * np.pi, 400)
    gain, phase = gain_phase(2.0 * np.exp(1j * phase_true))
    np.testing.assert_allclose(gain, 2.0)
    np.testing.assert_allclose(phase, np.degrees(phase_true), atol=1e-9)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(line_length=-1.0), "line_length"),
        (dict(line_length=0.0), "line_length"),
        (dict(line_diameter=0.0), "line_diameter"),
        (dict(end_volume=-1e-9), "end_volume"),
        (dict(mean_pressure=0.0), "mean_pressure"),
        (dict(temperature=-5.0), "temperature"),
        (dict(end_polytropic_exponent=0.5), "end_polytropic_exponent"),
        (dict(end_polytropic_exponent=2.0), "end_polytropic_exponent"),
        (dict(sigma=-0.1), "sigma"),
        (dict(frequency_hz=np.array([1.0, -2.0])), "frequency_hz"),
        (dict(frequency_hz=np.array([np.nan])), "frequency_hz"),
        (dict(line_length=np.inf), "line_length"),
    ],
)
def test_validation_names_parameter(kwargs, name):
    args = dict(frequency_hz=np.array([10.0]), line_length=1.0, line_diameter=1.5e-3,
                end_volume=300e-9, mean_pressure=ATM)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name) as exc:
        pressure_ratio(**args)
    bad_value = next(iter(kwargs.values()))
    if np.ndim(bad_value) == 0:
        assert f"got {bad_value!r}" in str(exc.value)


def test_validation_message_format():
    with pytest.raises(ValueError, match=r"line_length must be > 0 m, got -1"):
        pressure_ratio([1.0], -1, 1.5e-3, 300e-9, ATM)


@pytest.mark.parametrize("field", ["gamma", "gas_constant", "prandtl", "viscosity"])
def test_gas_validation(field):
    with pytest.raises(ValueError, match=field):
        Gas(**{field: 0.0})
