"""One automatic gain-tuning rule for both force controllers.

The paper's protocol is "gains tuned for about 0.4 s settling on a step, fixed across references" (section VI.B).
../shared/papers/ERRATA.md: results swing 2-5x with modest gain changes, so the rule has to be automatic, identical for both
controllers and reported: :func:`tuning_report` returns the gains with every number they came from.

1. Same closed loop on both design models.  StandardSMC on eq. 7 with eq. 12, inside the boundary layer:
   ds/dt = -(k/phi) s with s = e + lambda int e, characteristic polynomial (p + lambda)(p + k/phi).
   MultipleSurfaceController on eq. 31 with e2 = 0: de1/dt = -kp1 e1 - ki1 int e1, polynomial p^2 + kp1 p + ki1.
   Both are type 2 (an integral on top of the pressure integrator); the rule puts a double pole at -a:

       SMC: lambda = a, k = a phi;        MSS: kp1 = 2 a, ki1 = a^2.

   Step response 1 - e^(-a t) + a t e^(-a t): 13.5 % overshoot, within 2 % after a t = 5.4.
   Generalised for the search of cosim.tune (rule keys pole_scale, pole_ratio; both 1 here): poles at -a and
   -r a, (p + a)(p + r a): SMC lambda = a, k = r a phi; MSS kp1 = (1 + r) a, ki1 = r a^2 -- the same closed loop
   on both design models for every (a, r).

2. The force pole a is the 0.4 s target unless a mode of the rig is too close:

       a = min(5.4 / 0.4 s, omega_L / 6, omega_env / 6)

   * omega_L = sqrt(f0 h_bar0) = sqrt(R T A_t / (L_t V_bar)): the natural frequency of the line-chamber mode of
     the two-segment model (eqs. 13-14 linearized), with h_bar0 of eq. 24 and f0 of eq. 16 at rest at mid-stroke
     (V_bar the mean of V_ci = V_pi + V_L/2).  h_bar0 alone is not used: it is quasi-static (ERRATA), and on
     short lines the air's inertia, not its friction, sets how fast the chamber follows the valve (2 m:
     h_bar0 ~ 1200 1/s, omega_L ~ 100 rad/s).
   * omega_env = sqrt(k_env / M): the environment's spring on the moving mass.  A controller that makes the
     actuator a force source leaves this mode with only the environment's damping (zeta ~ 0.25 here); a force
     pole near it rings.  k_env is the tuner's estimate of the environment the rig is tuned on (plant key
     ``env_stiffness``, default 1000 N/m), as the paper tuned on its rig; the controllers use it only through
     the option env_stiffness (item 8).
   * Factor 6 for both.  With G from the measured velocity, 4 rang (SMC on 5 m, MSS on 2 m and 5 m).  With G
     from the desired motion (item 8), 4 shortens the MSS's 2 % settling on the frequency-dependent line
     (5-10 m: 0.8-1.0 s -> 0.6-0.7 s) but holds an 8-11 Hz oscillation (1-2 N) on the steady-friction line,
     whose modes are less damped (measured); 6 is the factor that is stable on both.
   Consequence: the paper's 0.4 s is not reached; a = 5.4-6.9 rad/s predicts 0.8-1.0 s for the feedback alone
   (the feed-forward of item 8 does most of a step faster than that).

3. SMC boundary layer phi = 10 N (the step size of the tests): errors up to it stay in the linear region.

4. MSS inner loop: double pole at omega_i = min(omega_L, 0.075 / T_s, 0.5 c / L): kp2 = 2 omega_i,
   ki2 = omega_i^2, with the valve force low-passed at port_filter_hz = 0.2 / T_s inside the loop (bilinear,
   so with a zero at the Nyquist frequency).  The real valve port is not the V_L/2 volume eq. 32 assumes but the
   inlet of a distributed line: within one sample it answers a change of valve flow with its characteristic
   impedance c / A_t, L / (2 c T_s) times more strongly than the V_L/2 node (10 m, 1 kHz: 17 times).  The
   proportional inner loop then has a per-sample gain kp2 L / (2 c) at the line's high, lightly damped modes;
   above ~0.5 it oscillates at the Nyquist frequency.  That is why the MSS broke down at line_segments >= 56 on
   the steady-friction line (the finer the grid, the closer the first cell comes to the impedance; at N = 20
   the cell volume V_L/N still limited it), and on the 5 and 7.25 m lines of the vertex-centred
   frequency-dependent line at N = 20 (half a cell at the port).  0.5 c / L keeps kp2 L / (2 c) <= 0.5; the
   port filter removes the Nyquist tone that the high modes alias to (without it: 420-500 Hz chatter on 2, 5,
   7.25 m, measured).  0.0375 / T_s (kp2 T_s <= 0.075, half the cap of the first rule): with kp2 = 145 1/s the
   2 m loop chattered at 250 Hz near the valve's null on the steady-friction line (MSE_V 47 N^2 at 0.5 Hz; 0.001
   with kp2 = 72, measured); it binds on short lines only (5-10 m are bound by 0.5 c / L).

5. MSS line-inertia lead (controllers.mss): differentiator cut-off at omega_L, above which the two-segment model
   does not describe the line.

6. Shared: derivative filters at 50 Hz (paper), but never above the line's half-wave mode c/(2L) (10 m: 14.5 Hz):
   the valve port is a pressure antinode of that mode, and a differentiator that passes it feeds it back.  At the
   valve's null pressure (~4.5 bar, to which the leaks charge the lines within ~7 s) friction damps that mode
   least; with 50 Hz filters the MSS went unstable there at ~14 Hz on 10 m (measured).  The inertia terms
   M z''' + B z'' are left out of G (controllers.smc); leak compensation on
   (controllers/native/valve_inverse.h).

7. MSS flow-rate surface: kphi = omega_L (controllers.mss): the observer's flow force rate converges to its
   desired value at f + omega_L instead of at the friction rate f alone, which falls with pressure; at 4.5 bar
   the 2 m loop otherwise drifted into a slow oscillation (measured).

8. The options both controllers add (controllers/native/shaping.h), by the same rule for both:
   * env_stiffness = k_env (item 2) where omega_air L / c >= 1 rad, else 0: the volume term G of eq. 6 from the
     desired motion (dF_D/dt)/k_env instead of the measured velocity.  omega_air = sqrt((k_env + k_air)/M) is the
     piston's mode on the environment and the two air springs k_air = P (A1^2/V_c1 + A2^2/V_c2) (mid-stroke, mean
     pressure): G from the measured velocity cancels those air springs, through the line's delay L / c.  Where
     that delay is short against the mode (2 m: 0.64 rad) the feedback works and is kept: with G from the
     desired motion the 2 m MSS held a 14 Hz oscillation of ~5 N on the frequency-dependent line (measured);
     where it is long (5 m: 1.4 rad, 10 m: 2.4 rad) it is a positive feedback.  With the measured velocity G (1-2 times dF/dt on the 1000 N/m environment) is a
     positive feedback of the force rate: every model error of the line (its resonance, the observer's friction)
     came back amplified; at 2 Hz both controllers amplified the reference 1.4-2 times, the steps overshot
     56-83 % and the MSS held a 20 Hz limit cycle on 10 m.  G scaled by 0 .. 1 moved the 2 Hz amplitude ratio
     from 0.4-0.8 to 1.4-2.0 (measured): the loop through G sits close to its own instability.
   * prediction_s = p L / c (c = sqrt(R T), the longer line; p = prediction_smc, prediction_mss): the feed-forward
     rate extrapolated by (part of) the line's transport delay, which neither lumped model has.  On a step it
     misleads: the Taylor series of the rate's pulse swings negative after it, the valve saturates on the pulse
     only, and the command reverses (undershoot ~70 % on 10 m, flagged; README, "The main job").
   * preview_s (0 in the rule): the same lead from the reference itself, input F_ref_preview, which the loop serves
     from the scenario's reference (cosim.reference).  p = 1 for the SMC (its model has no line at all), 0.6 for
     the MSS, whose two-segment inversion already leads by part of it (p = 1 led the MSS by 15-18 degrees at 2 Hz,
     measured).  With preview_s = L/c and prediction_s = 0 the SMC's 10 m step does not go the wrong way
     (measured: README); the rule keeps the prediction because the study's tuned gains and the golden traces
     were made with it.
   * integral_band = 1.5 N (10 % of the tests' 15 N step): the force-error integral runs only near the
     reference, so a step's first transient (valve at its limits, the line's delay) charges no integral that
     overshoots afterwards (MSS on 10 m: 44 -> 16 % overshoot, measured).
   * feedforward_scale = 0.9, volume_scale = 0.95: the models' feed-forward is a little strong at 2 Hz (MSS on
     10 m: amplitude ratio 1.12 with 1 and 1; 1.10 with 0.9 and 1; 1.07 with 0.9 and 0.95, on both plants).
     Tuned numbers, measured; the loop is far more sensitive to the volume term than to the reference rate.
   * reference_rate_limit = 0, prefilter_hz = 0: off.  A rate limit
     above the 2 Hz sine's slope (188 N/s) turns a step into a ramp that the feed-forward delivers, and that
     excites the environment's 6.6 Hz mode (zeta 0.25) more than the valve-limited impulse does (overshoot
     38-80 % at 250 N/s, measured); a second-order prefilter slow enough to spare that mode (<= 6 Hz) costs the
     2 Hz sine 10-15 % of its amplitude.  They stay available to a tuner.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from .common import SHARED_OPTIONS_OFF, plant_from_dict
from .valve_table import paper_friction

__all__ = ["TUNING_RULE", "KINDS", "default_gains", "tuning_report", "operating_point"]

KINDS = ("smc", "mss")

TUNING_RULE = {
    "settling_time": 0.4,  # s, the paper's target on a step
    "settling_product": 5.4,  # a t_s of the 2 % settling of 1 - e^(-at) + a t e^(-at)
    "line_margin": 6.0,  # a <= omega_L / line_margin
    "env_margin": 6.0,  # a <= omega_env / env_margin (0: not used)
    "inner_max_product": 0.0375,  # omega_i <= inner_max_product / T_s
    "volume_feedback_phase": 1.0,  # rad: G from the measured velocity while omega_air L / c < this
    "inner_wave_product": 0.5,  # omega_i <= inner_wave_product c / L, i.e. kp2 L / (2 c) <= inner_wave_product
    "port_filter_product": 0.2,  # port_filter_hz = port_filter_product / T_s
    "prediction_smc": 0.75,  # prediction_s = prediction_smc L / c
    "prediction_mss": 0.4,  # prediction_s = prediction_mss L / c
    "integral_band_N": 0.75,  # N
    "feedforward_scale": 0.9,
    "volume_scale": 0.95,
    "phi_N": 10.0,  # SMC boundary layer, N
    "cutoff_hz": 50.0,  # filtered differentiators, at most (paper); lowered to the line's half-wave mode
    "observer_substeps": 4,
    "pole_scale": 1.0,  # the force pole a times this (the search of cosim.tune moves it; 1: the analytic rule)
    "pole_ratio": 1.0,  # the second force pole at pole_ratio a (1: the double pole of item 1)
}


def operating_point(plant: Mapping[str, Any] | None) -> dict[str, float]:
    """omega_L (rad/s), h_bar0 (1/s), f0 (1/s) at mid-stroke, at the mean of supply and exhaust, no flow; and
    the line's half-wave frequency c/(2 L) (Hz, isothermal c), its first mode with a pressure antinode at the valve.

    Two lines of different length or diameter enter as in eq. 24: the means of the two sides' A_t/L_t, f and
    V_c; the half-wave mode is the longer line's."""
    p = plant_from_dict(plant)
    v1, v2 = p.chamber_volumes(0.5 * p["cylinder_stroke"])
    V_bar = 0.5 * (v1 + v2) + 0.25 * (p.V_L[0] + p.V_L[1])
    p_mean = 0.5 * (p["p_supply"] + p["p_atm"])
    f0 = 0.5 * sum(paper_friction(0.0, p_mean / p.RT, d, p["air_viscosity"]) for d in p.line_diameter)
    gain = 0.5 * sum(a / length for a, length in zip(p.A_t, p.line_length))
    h_bar0 = p.RT * gain / (f0 * V_bar)
    half_wave_hz = math.sqrt(p.RT) / (2 * max(p.line_length))
    return {"omega_L": math.sqrt(f0 * h_bar0), "h_bar0": h_bar0, "f0": f0, "V_bar": V_bar, "p_mean": p_mean,
            "half_wave_hz": half_wave_hz, "c": math.sqrt(p.RT), "line_length": max(p.line_length)}


def tuning_report(plant: Mapping[str, Any] | None = None, sample_time: float = 1e-3,
                  rule: Mapping[str, float] | None = None) -> dict:
    """The gains of both controllers with their derivation (operating point, candidate poles, formulas)."""
    r = dict(TUNING_RULE, **(rule or {}))
    op = operating_point(plant)
    M = plant_from_dict(plant).M
    k_env = float((plant or {}).get("env_stiffness", 1000.0))
    if not (math.isfinite(k_env) and k_env > 0):
        raise ValueError(f"plant parameter env_stiffness = {k_env!r} N/m is outside the valid range (0, 1e7] N/m")
    omega_env = math.sqrt(k_env / M)
    candidates = {
        "settling target": r["settling_product"] / r["settling_time"],
        "line mode": op["omega_L"] / r["line_margin"],
        "environment mode": omega_env / r["env_margin"] if r["env_margin"] > 0 else math.inf,
    }
    limited_by = min(candidates, key=candidates.get)
    a = candidates[limited_by] * r["pole_scale"]
    ratio = r["pole_ratio"]
    if not (a > 0 and ratio > 0 and math.isfinite(a * ratio)):
        raise ValueError(f"tuning rule pole_scale = {r['pole_scale']!r}, pole_ratio = {ratio!r} are outside the valid "
                         "range (0, inf)")
    transit = op["line_length"] / op["c"]  # s, the line's transport delay L / c
    # the piston's mode on the environment spring and the two air springs P A^2 / V_c (mid-stroke, p_mean)
    pl = plant_from_dict(plant)
    v1, v2 = pl.chamber_volumes(0.5 * pl["cylinder_stroke"])
    k_air = op["p_mean"] * (pl.A1 ** 2 / (v1 + 0.5 * pl.V_L[0]) + pl.A2 ** 2 / (v2 + 0.5 * pl.V_L[1]))
    omega_air = math.sqrt((k_env + k_air) / M)
    volume_from_reference = omega_air * transit >= r["volume_feedback_phase"]
    w_i = min(op["omega_L"], r["inner_max_product"] / sample_time, r["inner_wave_product"] / transit)
    cutoff = min(r["cutoff_hz"], op["half_wave_hz"])
    shared = dict(SHARED_OPTIONS_OFF, env_stiffness=k_env if volume_from_reference else 0.0,
                  integral_band=r["integral_band_N"],
                  feedforward_scale=r["feedforward_scale"], volume_scale=r["volume_scale"])
    smc = {"lambda": a, "k": ratio * a * r["phi_N"], "phi": r["phi_N"], "cutoff_hz": cutoff, "inertia_terms": 0,
           "leak_compensation": 1, **shared, "prediction_s": r["prediction_smc"] * transit}
    mss = {"kp1": (1 + ratio) * a, "ki1": ratio * a * a, "kp2": 2 * w_i, "ki2": w_i * w_i, "cutoff_hz": cutoff,
           "inertia_terms": 0, "line_inertia": 1, "lead_cutoff_hz": op["omega_L"] / (2 * math.pi),
           "kphi": op["omega_L"], "leak_compensation": 1, "observer_friction": 1,
           "observer_substeps": int(r["observer_substeps"]),
           "port_filter_hz": r["port_filter_product"] / sample_time, **shared, "prediction_s": r["prediction_mss"] * transit}
    return {
        "rule": r,
        "operating_point": dict(op, omega_env=omega_env, k_env=k_env, M=M, k_air=k_air, omega_air=omega_air),
        "candidates": candidates,
        "a": a,
        "limited_by": limited_by,
        "omega_inner": w_i,
        "predicted_settling_time": r["settling_product"] / a,
        "smc": smc,
        "mss": mss,
        "derivation": (
            f"a = min(settling {candidates['settling target']:.3g}, omega_L/{r['line_margin']:g} = "
            f"{op['omega_L']:.4g}/{r['line_margin']:g} = {candidates['line mode']:.3g}, omega_env/"
            f"{r['env_margin']:g} = {omega_env:.4g}/{r['env_margin']:g} = {candidates['environment mode']:.3g}) "
            f"x pole_scale {r['pole_scale']:.4g} = {a:.4g} rad/s ({limited_by}), second pole r a with "
            f"r = pole_ratio = {ratio:.4g}; SMC lambda = a, k = r a phi, phi = {r['phi_N']:g} N; "
            f"MSS kp1 = (1 + r) a, ki1 = r a^2, omega_i = min(omega_L, {r['inner_max_product']:g}/T_s, "
            f"{r['inner_wave_product']:g} c/L) = {w_i:.3g} rad/s, port filter {r['port_filter_product']:g}/T_s, "
            f"kp2 = 2 omega_i, ki2 = omega_i^2, lead cut-off omega_L/(2 pi) = {op['omega_L'] / (2 * math.pi):.3g} Hz, "
            f"kphi = omega_L; both: derivative cut-off min({r['cutoff_hz']:g} Hz, c/(2L) = "
            f"{op['half_wave_hz']:.3g} Hz) = {cutoff:.3g} Hz; omega_air L/c = {omega_air * transit:.3g} rad -> "
            f"env_stiffness = {k_env if volume_from_reference else 0.0:g} N/m, prediction_s = "
            f"{r['prediction_smc']:g} (SMC) / {r['prediction_mss']:g} (MSS) x L/c, L/c = {transit * 1e3:.3g} ms, "
            f"integral_band = {r['integral_band_N']:g} N, feedforward_scale = {r['feedforward_scale']:g}, "
            f"volume_scale = {r['volume_scale']:g}"),
    }


def default_gains(plant: Mapping[str, Any] | None, kind: str, sample_time: float = 1e-3) -> dict:
    """Gains of the tuning rule for ``kind`` = "smc" (StandardSMC) or "mss" (MultipleSurfaceController); the
    classes' ``default_gains(plant, sample_time)`` return these."""
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r} is outside the valid range {list(KINDS)}")
    return dict(tuning_report(plant, sample_time)[kind])
