#include "filters.h"

#define PI 3.14159265358979323846

size_t ctrl_derivative_size(void) { return sizeof(CtrlDerivative); }

void ctrl_derivative_init(CtrlDerivative *d, double cutoff_hz, double sample_time) {
    const double wc = 2.0 * PI * cutoff_hz, T = sample_time;
    d->a = (2.0 - wc * T) / (2.0 + wc * T);
    d->g = 2.0 * wc / (2.0 + wc * T);
    ctrl_derivative_reset(d);
}

void ctrl_derivative_reset(CtrlDerivative *d) {
    d->x = d->y = 0.0;
    d->started = 0;
}

double ctrl_derivative_update(CtrlDerivative *d, double x) {
    if (!d->started) {
        d->started = 1;
        d->x = x;
        d->y = 0.0;
        return 0.0;
    }
    d->y = d->a * d->y + d->g * (x - d->x);
    d->x = x;
    return d->y;
}

void ctrl_low_pass_init(CtrlLowPass *f, double cutoff_hz, double sample_time) {
    const double wc = 2.0 * PI * cutoff_hz, T = sample_time;
    f->a = (2.0 - wc * T) / (2.0 + wc * T);
    f->x = f->y = 0.0;
    f->started = 0;
}

double ctrl_low_pass_update(CtrlLowPass *f, double x) {
    if (!f->started) {
        f->started = 1;
        f->x = f->y = x;
        return x;
    }
    f->y = f->a * f->y + 0.5 * (1.0 - f->a) * (x + f->x);
    f->x = x;
    return f->y;
}
