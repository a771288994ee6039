"""The friction module (models/line_friction.c): steady laws, the unsteady weighting-function fit against the exact
laminar (Womersley) solution, the Vardy-Brown turbulent shift, and the stiff block's solve."""
import ctypes
import math

import numpy as np
import pytest
from scipy.special import ive

from line_c import LineFrictionFace, friction_m, friction_n, lib, vec

D, MU = 0.004, 1.81e-5


def G_exact(s_hat):
    """-A dp/dx = s q G: Womersley's G = I0(sqrt s^) / I2(sqrt s^) (exponentially scaled Bessels cancel)."""
    z = np.sqrt(s_hat)
    return ive(0, z) / ive(2, z)


def G_model(s_hat):
    return 1 + 8 / s_hat + 4 * sum(m / (s_hat + n) for m, n in zip(friction_m, friction_n))


def test_steady_laws():
    rho = 3.5
    nu_D2 = MU / (rho * D * D)
    q_lam = 1e-5  # Re 176
    assert lib.line_friction_coefficient(0, q_lam, rho, D, MU) == pytest.approx(32 * nu_D2, rel=1e-12)
    q_turb = 1e4 * math.pi * D * MU / 4  # Re 1e4: Blasius, f = (nu/D^2) 0.3164 Re^(3/4) / 2
    assert lib.line_friction_coefficient(0, q_turb, rho, D, MU) == pytest.approx(nu_D2 * 0.1582 * 1e4 ** 0.75, rel=1e-12)
    assert lib.line_friction_coefficient(2, q_turb, rho, D, MU) == pytest.approx(32 * nu_D2, rel=1e-12)


def test_weighting_function_fit_matches_womersley():
    """The documented quality of the fit5 set (../shared/data/line-model-feasibility.md): max |G_m - G| / |G - 1|
    = 2.1 % over s^ = j w^, w^ in [0.1, 2e4], the band that holds every feature of the issue's grid (0.91 .. 5.7e3)."""
    s_hat = 1j * np.logspace(-1, np.log10(2e4), 2000)
    err = np.abs(G_model(s_hat) - G_exact(s_hat)) / np.abs(G_exact(s_hat) - 1)
    assert err.max() < 0.022


def test_low_frequency_limit_is_steady_law_plus_four_thirds_inertance():
    # sum m/n = 1/12 gives the parabolic profile's 4/3 inertance; the fit's 0.0823 is 1.2 % off, a 0.3 % inertance
    assert np.sum(friction_m / friction_n) == pytest.approx(1 / 12, rel=0.015)
    s_hat = 1e-4j
    assert G_model(s_hat) - 8 / s_hat == pytest.approx(1 + 4 * np.sum(friction_m / friction_n), rel=1e-3)


def vardy_brown_B(Re):
    kappa = math.log10(15.29 / Re ** 0.0567)
    return Re ** kappa / 12.86


@pytest.mark.parametrize("Re, weight", [(1000, 0.0), (2300, 0.0), (3150, 0.5), (4000, 1.0), (1e4, 1.0), (1e5, 1.0)])
def test_turbulent_shift_is_vardy_brown_blended(Re, weight):
    assert lib.line_friction_turbulent_shift(0, Re) == pytest.approx(weight * vardy_brown_B(Re), rel=1e-12, abs=1e-12)
    assert lib.line_friction_turbulent_shift(2, Re) == 0.0  # laminar law: Zielke at every Re
    assert lib.line_friction_turbulent_shift(1, Re) == pytest.approx(weight * vardy_brown_B(Re), rel=1e-12, abs=1e-12)


def test_unsteady_term_vanishes_in_steady_flow_and_filters_follow_q():
    face = LineFrictionFace(10.0, 1.3, 0.0)
    w = vec([2e-4] * 5)
    dw = (ctypes.c_double * 5)()
    assert lib.line_friction_unsteady(ctypes.byref(face), 2e-4, w, dw) == 0.0
    assert list(dw) == [0.0] * 5
    assert lib.line_friction_unsteady(ctypes.byref(face), 3e-4, w, dw) == pytest.approx(4 * 1.3 * friction_m.sum() * 1e-4)
    np.testing.assert_allclose(list(dw), friction_n * 1.3 * 1e-4)


@pytest.mark.parametrize("g", [1e-6, 1e-3, 1.0])
def test_block_solve_inverts_i_minus_g_l(g):
    face = LineFrictionFace(25.0, 15.1, 263.0)
    rng = np.random.default_rng(1)
    z = rng.normal(size=6)
    Lq, Lw = ctypes.c_double(), (ctypes.c_double * 5)()
    lib.line_friction_apply(ctypes.byref(face), z[0], vec(z[1:]), ctypes.byref(Lq), Lw)
    r = z - g * np.concatenate([[Lq.value], list(Lw)])
    rq, rw = ctypes.c_double(r[0]), vec(r[1:])
    lib.line_friction_solve(ctypes.byref(face), g, ctypes.byref(rq), rw)
    np.testing.assert_allclose(np.concatenate([[rq.value], list(rw)]), z, rtol=1e-10, atol=1e-12)
