"""The wall heat-transfer modes (models/line_thermal.c): the fit against Bergh-Tijdeman's polytropic factor, the
adiabatic and isothermal limits, and the stiff block's solve."""
import numpy as np
import pytest
from scipy.special import ive

from line_c import lib, thermal_c, thermal_d, vec

PR, GAMMA = 0.707, 1.4
BETA = (GAMMA - 1) / GAMMA


def F_exact(s):
    """1/n = 1 - beta F with F = I2(sqrt s) / I0(sqrt s), s = s^ Pr (Bergh-Tijdeman's J2/J0 at alpha sqrt(Pr))."""
    z = np.sqrt(s)
    return ive(2, z) / ive(0, z)


def F_model(s):
    return sum(c * s / (s + d) for c, d in zip(thermal_c, thermal_d))


def test_modes_sum_to_one_adiabatic_at_high_frequency():
    assert thermal_c.sum() == pytest.approx(1.0, abs=1e-12)
    assert F_model(1e9j) == pytest.approx(1.0, rel=1e-5)


def test_fit_matches_bergh_tijdeman_polytropic_factor():
    """The documented quality of the fitT4 set: max |F_m - F| / |F| = 0.73 % over s^ Pr in [0.07, 1.4e4]."""
    s = 1j * np.logspace(np.log10(0.07), np.log10(1.4e4), 2000)
    err = np.abs(F_model(s) - F_exact(s)) / np.abs(F_exact(s))
    assert err.max() < 0.0075
    # and so the node compliance (1 - beta F), isothermal (1) at rest and adiabatic (1/gamma) fast, within
    # beta / (1 - beta) x 0.75 % = 0.3 % (|1 - beta F| >= 1 - beta)
    n_err = np.abs((1 - BETA * F_model(s)) / (1 - BETA * F_exact(s)) - 1)
    assert n_err.max() < BETA / (1 - BETA) * 0.0075


@pytest.mark.parametrize("g", [1e-6, 1e-3, 1.0])
def test_block_solve_inverts_i_minus_g_l(g):
    kappa_R2 = 21.4
    z = np.random.default_rng(2).normal(size=4)
    Lz = (np.ctypeslib.ctypes.c_double * 4)()
    lib.line_thermal_apply(kappa_R2, vec(z), Lz)
    lam = thermal_d * kappa_R2
    np.testing.assert_allclose(list(Lz), -lam * z - (GAMMA - 1) * thermal_c * lam.dot(z), rtol=1e-12)
    r = vec(z - g * np.array(list(Lz)))
    lib.line_thermal_solve(kappa_R2, g, r)
    np.testing.assert_allclose(list(r), z, rtol=1e-10, atol=1e-12)
