/* First-order filtered differentiator H(s) = s wc / (s + wc), wc = 2 pi f_c, discretized exactly by the bilinear
 * (Tustin) map s -> (2/T)(z - 1)/(z + 1):
 *
 *     y_k = a y_{k-1} + g (x_k - x_{k-1}),   a = (2 - wc T)/(2 + wc T),   g = 2 wc/(2 + wc T)
 *
 * A differentiator below the cut-off (H ~ s), the constant gain wc above; the DC gain of d/dt is exact (a ramp of
 * slope r gives y -> r). Turkseven & Ueda take their derivatives "by numerical differentiation with a first-order
 * filter at 50 Hz". The first sample starts the filter at rest (y = 0, x_{-1} = x_0): no kick from an offset. */
#ifndef CTRL_FILTERS_H
#define CTRL_FILTERS_H

#include "controller.h"

typedef struct {
    double a, g;     /* coefficients */
    double x, y;     /* previous input, output */
    int started;
} CtrlDerivative;

/* First-order low-pass wc/(s + wc), bilinear: y_k = a y_{k-1} + (1 - a)/2 (x_k + x_{k-1}), a as above. Its zero at
 * z = -1 removes the Nyquist frequency entirely. The first sample starts it at rest (y = x). */
typedef struct {
    double a, x, y;
    int started;
} CtrlLowPass;

CTRL_API void ctrl_low_pass_init(CtrlLowPass *f, double cutoff_hz, double sample_time);
CTRL_API double ctrl_low_pass_update(CtrlLowPass *f, double x);

CTRL_API size_t ctrl_derivative_size(void);
/* Coefficients for cut-off `cutoff_hz` (> 0) at sample time `sample_time` (s, > 0); starts at rest. */
CTRL_API void ctrl_derivative_init(CtrlDerivative *d, double cutoff_hz, double sample_time);
CTRL_API void ctrl_derivative_reset(CtrlDerivative *d);
/* Feed x_k, return y_k (units of x per s). */
CTRL_API double ctrl_derivative_update(CtrlDerivative *d, double x);

#endif
