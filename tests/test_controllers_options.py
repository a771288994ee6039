"""The options both force controllers add to the paper's laws (controllers/native/shaping.h) and the MSS's inner-
loop port filter, each against what it is defined to do: exact prefilter response, slope limit, preview delay
line, the volume term from the desired motion, the integral band, the Nyquist zero of the port filter."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from cosim.blocks import Sine
from cosim.reference import Reference
from cosim.run import run_scenario
from cosim.scenario import REPO, load_scenario
from controllers import native_lib
from controllers.mss import MultipleSurfaceController
from controllers.smc import StandardSMC

T = 1e-3
CLASSES = (StandardSMC, MultipleSurfaceController)
AT_REST = {"p_valve_a": 4.5e5, "p_valve_b": 4.76e5, "x_piston": 0.08, "F_load": 5.0}


def make(cls, **options):
    """``cls`` on a 5 m line with every added option off (the paper's laws) but ``options``."""
    return cls({"line_length": 5.0}, {**cls.paper_options(), **options})


def drive(ctrl, F_ref, **signals):
    """Step ``ctrl`` through the reference samples F_ref (other inputs at rest or given as arrays); returns
    {variable: array} of F_D, dF_D, G and the command u."""
    ctrl.reset()
    out = {k: [] for k in ("F_D", "dF_D", "G", "u")}
    for k, r in enumerate(F_ref):
        inputs = dict(AT_REST, F_ref=float(r), **{n: float(v[k]) for n, v in signals.items()})
        out["u"].append(ctrl.step(k * T, inputs)["u"])
        for n in ("F_D", "dF_D", "G"):
            out[n].append(ctrl.get(n))
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("cls", CLASSES)
def test_prefilter_is_the_exact_critically_damped_step_response(cls):
    f_p = 5.0
    w = 2 * math.pi * f_p
    ctrl = make(cls, prefilter_hz=f_p)
    F = np.r_[np.full(10, 5.0), np.full(600, 20.0)]
    d = drive(ctrl, F)
    # the input is held over each sample (zero-order hold, taken at the sample's end), so at sample 10 + j the
    # filter has seen the step for (j + 1) T: y = 5 + 15 (1 - (1 + w t) e^{-wt}), y' = 15 w^2 t e^{-wt}
    t = (np.arange(600) + 1) * T
    np.testing.assert_allclose(d["F_D"][10:], 5 + 15 * (1 - (1 + w * t) * np.exp(-w * t)), rtol=0, atol=1e-9)
    np.testing.assert_allclose(d["dF_D"][10:], 15 * w * w * t * np.exp(-w * t), rtol=0, atol=1e-7)
    assert np.all(d["F_D"][:10] == 5.0) and np.all(d["dF_D"][:10] == 0.0)  # started at rest: no kick


@pytest.mark.parametrize("cls", CLASSES)
def test_rate_limit_ramps_a_step_and_passes_a_slower_sine(cls):
    ctrl = make(cls, reference_rate_limit=300.0)
    d = drive(ctrl, np.r_[np.full(5, 5.0), np.full(100, 20.0)])
    np.testing.assert_allclose(np.diff(d["F_D"][4:55]), 0.3, rtol=1e-9)  # 300 N/s x 1 ms until 20 N is reached
    assert d["F_D"][-1] == 20.0
    t = np.arange(1000) * T
    sine = 5 + 15 * np.sin(2 * np.pi * 2.0 * t)  # largest slope 188 N/s < 300 N/s
    assert np.array_equal(drive(ctrl, sine)["F_D"], sine)


@pytest.mark.parametrize("cls", CLASSES)
def test_preview_feeds_forward_the_reference_ahead_and_errors_use_it_delayed(cls):
    f_p, horizon = 10.0, 0.05
    ctrl = make(cls, prefilter_hz=f_p, preview_s=horizon)
    assert "F_ref_preview" in ctrl.input_names
    t = np.arange(800) * T
    ref = lambda tt: 5 + 15 * np.sin(2 * np.pi * 2.0 * tt)  # noqa: E731
    d = drive(ctrl, ref(t), F_ref_preview=ref(t + horizon))
    alone = drive(make(cls, prefilter_hz=f_p), ref(t + horizon))
    # the feed-forward is the prefiltered preview, the errors' reference the same delayed by horizon - 2/w
    np.testing.assert_array_equal(d["dF_D"], alone["dF_D"])
    n = round((horizon - 2 / (2 * np.pi * f_p)) / T)
    np.testing.assert_array_equal(d["F_D"][n:], alone["F_D"][:-n])
    # so that the errors' reference is the reference itself at low frequency: within the prefilter's
    # second-order phase error at 2 Hz (|H| = 1/(1 + (f/f_p)^2) = 0.96, phase 2 atan(f/f_p) - 2 w/w_p ~ 0.2 deg)
    late = slice(300, None)
    assert np.max(np.abs(d["F_D"][late] - ref(t[late]))) < 0.05 * 15 + 0.1
    # without a preview the input is not declared; with it, the loop's reference block serves it
    assert "F_ref_preview" not in make(cls).input_names
    ref = Reference(Sine(amplitude=15.0, frequency_hz=2.0, offset=5.0), "F_ref", "N", preview_s=horizon)
    assert [p.name for p in ref.outputs] == ["F_ref", "F_ref_preview"]
    ctrl.reset()
    for k in range(800):
        ctrl.step(k * T, dict(AT_REST, **ref.step(k * T, {})))
    assert ctrl.get("dF_D") == pytest.approx(d["dF_D"][-1], rel=1e-9)


@pytest.mark.parametrize("kind", ["smc", "mss"])
def test_a_scenario_with_preview_s_gets_the_reference_ahead(kind):
    """controller.gains.preview_s in a scenario: the loop wires F_ref_preview = F_ref(t + preview_s)."""
    horizon = 0.03
    sc = load_scenario(REPO / "scenarios" / f"turkseven_{kind}.toml",
                       ["duration=0.3", "window=[0.1, 0.3]", f"controller.gains.preview_s={horizon}"])
    r = run_scenario(sc, None, plots=False)
    assert r.ok, r.error
    t = r.trace.index.to_numpy()
    expected = 5 + 15 * np.sin(2 * np.pi * 1.0 * (t + horizon))
    np.testing.assert_allclose(r.trace["ref.F_ref_preview"].to_numpy(), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.trace["ref.F_ref"].to_numpy(), 5 + 15 * np.sin(2 * np.pi * t), rtol=0, atol=1e-12)


@pytest.mark.parametrize("cls", CLASSES)
def test_volume_term_from_the_desired_motion_equals_the_measured_one_when_the_piston_follows(cls):
    """With env_stiffness = k, G uses z' = (dF_D/dt)/k; when the piston moves exactly as a spring of stiffness k
    asks (x = x0 + F_D/k) the two are the same linear filter of the same signal, so G and u agree."""
    k = 1500.0
    t = np.arange(600) * T
    F = 5 + 12 * np.sin(2 * np.pi * 1.5 * t)
    x = 0.08 + (F - F[0]) / k
    measured = drive(make(cls), F, x_piston=x)
    desired = drive(make(cls, env_stiffness=k), F, x_piston=x)
    np.testing.assert_allclose(desired["G"], measured["G"], rtol=1e-9, atol=1e-9 * np.max(np.abs(measured["G"])))
    np.testing.assert_allclose(desired["u"], measured["u"], rtol=0, atol=1e-9)
    assert np.max(np.abs(measured["G"])) > 10.0  # N/s: the term matters here
    # feedforward_scale scales the reference rate, volume_scale the volume term (the line observer's pressures
    # do not depend on the commands, so for the MSS G is exactly halved)
    scaled = drive(make(cls, env_stiffness=k, volume_scale=0.5, feedforward_scale=0.8),
                   F, x_piston=x)
    np.testing.assert_allclose(scaled["dF_D"], 0.8 * desired["dF_D"], rtol=1e-12, atol=1e-12)
    if cls is MultipleSurfaceController:
        np.testing.assert_allclose(scaled["G"], 0.5 * desired["G"], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("cls", CLASSES)
def test_prediction_extrapolates_the_feed_forward_rate(cls):
    """prediction_s = tau: the feed-forward rate r + tau r' + tau^2/2 r'' is the rate tau ahead to the Taylor
    remainder (w tau)^3/6 = 1.3 % (2 Hz, 35 ms) plus the filtered derivatives' own lag at 2 Hz
    (atan(2/29) = 4 degrees on r' and r'': ~ w tau sin 4 deg = 3 %): within 5 % of the rate's amplitude."""
    tau, n = 0.035, 35
    t = np.arange(1500) * T
    F = 5 + 15 * np.sin(2 * np.pi * 2.0 * t)
    plain = drive(make(cls), F)["dF_D"]
    predicted = drive(make(cls, prediction_s=tau), F)["dF_D"]
    late = slice(500, -n)
    amplitude = 15 * 2 * np.pi * 2.0
    assert np.max(np.abs(predicted[late] - plain[500 + n:])) < 0.05 * amplitude
    assert np.max(np.abs(plain[late] - plain[500 + n:])) > 0.3 * amplitude  # without it: 25 degrees behind


def test_integral_band_holds_the_integral_outside_the_band():
    ctrl = make(StandardSMC, integral_band=2.0)
    ctrl.reset()
    for k, e in enumerate([3.0] * 20 + [1.0] * 20):  # error F_D - F_E
        ctrl.step(k * T, dict(AT_REST, F_ref=AT_REST["F_load"] + e))
        if k == 19:
            assert ctrl.get("w") == 0.0
    assert ctrl.get("w") == pytest.approx(20 * 1.0 * T, rel=1e-12)
    mss = make(MultipleSurfaceController, integral_band=2.0)
    mss.reset()
    for k in range(20):
        mss.step(k * T, dict(AT_REST, F_ref=AT_REST["F_load"] + 3.0))
    assert mss.get("w1") == 0.0


def test_port_filter_has_a_zero_at_nyquist_and_unit_dc_gain():
    lib = native_lib.library()
    lib.ctrl_low_pass_init.restype, lib.ctrl_low_pass_init.argtypes = None, [ctypes.c_void_p, ctypes.c_double,
                                                                          ctypes.c_double]
    lib.ctrl_low_pass_update.restype = ctypes.c_double
    lib.ctrl_low_pass_update.argtypes = [ctypes.c_void_p, ctypes.c_double]
    state = ctypes.create_string_buffer(64)
    lib.ctrl_low_pass_init(state, 200.0, T)
    y = [lib.ctrl_low_pass_update(state, 3.0 + (-1) ** k) for k in range(200)]  # mean 3 plus the Nyquist tone
    assert y[-1] == pytest.approx(3.0, abs=1e-9) and y[-2] == pytest.approx(3.0, abs=1e-9)
    # the sine response at the cut-off is the bilinear map's: -3 dB at the prewarped frequency
    lib.ctrl_low_pass_init(state, 200.0, T)
    f = 2000 / (2 * np.pi) * np.arctan(2 * np.pi * 200.0 * T / 2)  # digital frequency of the analog 200 Hz
    n = np.arange(4000)
    out = np.array([lib.ctrl_low_pass_update(state, v) for v in np.sin(2 * np.pi * f * n * T)])
    assert np.max(np.abs(out[2000:])) == pytest.approx(1 / math.sqrt(2), rel=2e-3)


def test_observer_friction_can_follow_the_plant():
    assert MultipleSurfaceController({"line_friction": 2}, {"observer_friction": -1}).gains["observer_friction"] == 2
    assert MultipleSurfaceController({}, {"observer_friction": -1}).gains["observer_friction"] == 0
    with pytest.raises(ValueError, match="gain observer_friction = 3"):
        MultipleSurfaceController({}, {"observer_friction": 3})
