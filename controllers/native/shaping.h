/* What both force controllers add to the paper's laws on the reference side (named options, SI units):
 *
 *   reference_rate_limit  N/s  (0: off)  the reference's slope is limited to this (a step becomes a ramp; a sine
 *                                         whose slope stays below it passes unchanged)
 *   prefilter_hz          Hz   (0: off)  critically damped second-order prefilter w^2/(s + w)^2, w = 2 pi f,
 *                                         discretized exactly (zero-order hold); its state derivative is the
 *                                         feed-forward rate, so no differentiator acts on the reference
 *   preview_s             s    (0: off)  the feed-forward rate is taken from the reference preview_s ahead (input
 *                                         F_ref_preview = F_ref(t + preview_s), known for a planned trajectory):
 *                                         the line's transport delay L/c is what the lumped models leave out.
 *                                         With a prefilter too, the errors use the prefiltered preview delayed by
 *                                         preview_s - 2/w (the prefilter's group delay 2/w taken back, so that the
 *                                         force is asked to follow the reference itself, not a late copy of it)
 *   prediction_s          s    (0: off)  without a preview input: the feed-forward rate r = dF_D/dt extrapolated
 *                                         prediction_s = tau ahead by its Taylor series r + tau r' + tau^2/2 r''
 *                                         (filtered derivatives); for a 2 Hz sine and tau = 35 ms (10 m) that is
 *                                         e^{j w tau} to 0.4 % in gain and 0.5 degree in phase
 *   feedforward_scale     1    (1)       scales that feed-forward rate dF_D/dt (eqs. 12, 30)
 *   env_stiffness         N/m  (0: off)  the volume term G (eq. 6) from the desired motion z' = (dF_D/dt)/k
 *                                         instead of the measured velocity: the measured z' closes a positive
 *                                         feedback of the force rate through G (G ~ 1-2 dF/dt on the 1000 N/m
 *                                         environment) that amplifies every model error of the line
 *   volume_scale          1    (1)       scales G
 *   integral_band         N    (0: off)  anti-windup: the integral of the force error (eq. 10's, eq. 30's w1) runs
 *                                         only while |e| <= integral_band; a transient the feed-forward does not
 *                                         deliver at once (valve limits, the line's delay) then charges no integral
 *                                         that overshoots afterwards
 *
 * With every option at its "off" value the controllers are the paper's laws (with the corrections documented in
 * controllers/smc.py and mss.py), and the arithmetic is that of the reference of tests/test_controllers_native.py. */
#ifndef CTRL_SHAPING_H
#define CTRL_SHAPING_H

#include "controller.h"
#include "filters.h"

typedef struct {
    double reference_rate_limit, prefilter_hz, preview_s, feedforward_scale, env_stiffness, volume_scale;
    double integral_band, prediction_s;
} CtrlShapingOptions;

#define CTRL_SHAPING_PARAMETERS(Type)                                                                            \
    {"reference_rate_limit", "N/s", offsetof(Type, shaping.options.reference_rate_limit), 0, 1e7, 0,                     \
     "largest slope of the reference, 0: no limit"},                                                            \
    {"prefilter_hz", "Hz", offsetof(Type, shaping.options.prefilter_hz), 0, 0, CTRL_NYQUIST,                              \
     "critically damped second-order reference prefilter, 0: none"},                                            \
    {"preview_s", "s", offsetof(Type, shaping.options.preview_s), 0, 1, 0,                                               \
     "the feed-forward takes the reference this far ahead (input F_ref_preview), 0: none"},                      \
    {"feedforward_scale", "1", offsetof(Type, shaping.options.feedforward_scale), 0, 2, 0,                                \
     "scale of the reference-rate feed-forward dF_D/dt"},                                                        \
    {"env_stiffness", "N/m", offsetof(Type, shaping.options.env_stiffness), 0, 1e7, 0,                                    \
     "environment stiffness for G from the desired motion, 0: G from the measured velocity (eq. 6)"},           \
    {"volume_scale", "1", offsetof(Type, shaping.options.volume_scale), 0, 2, 0, "scale of the volume term G (eq. 6)"}, \
    {"integral_band", "N", offsetof(Type, shaping.options.integral_band), 0, 1e4, 0,                               \
     "the force-error integral runs only while |e| <= this (anti-windup), 0: always"},                          \
    {"prediction_s", "s", offsetof(Type, shaping.options.prediction_s), 0, 1, 0,                                  \
     "the feed-forward rate extrapolated this far ahead from its derivatives (no preview input), 0: none"}

/* One reference stream: rate limiter, then prefilter or filtered differentiator. */
typedef struct {
    double rate_limited;     /* last output of the rate limiter */
    double y, v;             /* prefilter state: value and its derivative */
    CtrlDerivative derivative;
    int started;
} CtrlStream;

#define CTRL_PREVIEW_MAX 1024 /* samples of the delay line of the prefiltered preview (preview_s <= this T) */

typedef struct {
    CtrlShapingOptions options;
    double sample_time;
    double a11, a12, a21, a22, b1, b2; /* prefilter transition (exact for the double pole) */
    CtrlStream now, ahead;
    CtrlDerivative d2, d3;              /* derivatives of the feed-forward rate, for prediction_s */
    int delay;                          /* samples between the prefiltered preview and the errors' reference */
    int head;                           /* ring buffer position */
    double line[CTRL_PREVIEW_MAX];
} CtrlShaping;

/* Coefficients for sample time T (s) and the derivative filter cut-off (Hz) of the paper's differentiator; on a
 * problem (a preview longer than the delay line) write a message and return nonzero. */
int ctrl_shaping_prepare(CtrlShaping *s, double sample_time, double derivative_cutoff_hz, char *message, size_t size);
void ctrl_shaping_reset(CtrlShaping *s);
/* Feed the reference now and the previewed one (equal to it when there is no preview); writes the reference the
 * errors use (F_D), the feed-forward rate (N/s, scaled) and the desired velocity for G (m/s; NAN: use the
 * measured one). */
void ctrl_shaping_update(CtrlShaping *s, double F_ref, double F_ref_preview, double *F_D, double *rate,
                         double *z_dot_desired);

/* 1: integrate the force error e now (integral_band), 0: hold the integral. */
static inline int ctrl_shaping_integrate(const CtrlShaping *s, double e) {
    return !(s->options.integral_band > 0.0 && (e > s->options.integral_band || e < -s->options.integral_band));
}

#endif
