#include "shaping.h"

#include <math.h>
#include <stdio.h>

#define PI 3.14159265358979323846

int ctrl_shaping_prepare(CtrlShaping *s, double T, double cutoff_hz, char *message, size_t size) {
    s->sample_time = T;
    if (s->options.preview_s > (CTRL_PREVIEW_MAX - 1) * T) {
        snprintf(message, size, "preview_s = %g s is longer than %d samples (%g s)", s->options.preview_s,
                 CTRL_PREVIEW_MAX - 1, (CTRL_PREVIEW_MAX - 1) * T);
        return 1;
    }
    const double w = 2.0 * PI * s->options.prefilter_hz, e = exp(-w * T);
    /* x' = A x + B u, A = [0 1; -w^2 -2w], B = [0; w^2]: e^{AT} = e^{-wT} [1 + wT, T; -w^2 T, 1 - wT] */
    s->a11 = e * (1.0 + w * T);
    s->a12 = e * T;
    s->a21 = -e * w * w * T;
    s->a22 = e * (1.0 - w * T);
    s->b1 = 1.0 - e * (1.0 + w * T);
    s->b2 = e * w * w * T;
    ctrl_derivative_init(&s->now.derivative, cutoff_hz, T);
    ctrl_derivative_init(&s->ahead.derivative, cutoff_hz, T);
    ctrl_derivative_init(&s->d2, cutoff_hz, T);
    ctrl_derivative_init(&s->d3, cutoff_hz, T);
    const double group_delay = s->options.prefilter_hz > 0.0 ? 2.0 / w : 0.0;
    s->delay = (int)floor(fmax(s->options.preview_s - group_delay, 0.0) / T + 0.5);
    ctrl_shaping_reset(s);
    return 0;
}

static void stream_reset(CtrlStream *st) {
    st->rate_limited = st->y = st->v = 0.0;
    st->started = 0;
    ctrl_derivative_reset(&st->derivative);
}

void ctrl_shaping_reset(CtrlShaping *s) {
    stream_reset(&s->now);
    stream_reset(&s->ahead);
    ctrl_derivative_reset(&s->d2);
    ctrl_derivative_reset(&s->d3);
    s->head = -1; /* empty: the first sample fills the line */
}

/* the prefiltered preview `delay` samples ago (at the start: its first value) */
static double delayed(CtrlShaping *s, double x) {
    if (s->head < 0)
        for (int i = 0; i < CTRL_PREVIEW_MAX; i++) s->line[i] = x;
    s->head = (s->head + 1) % CTRL_PREVIEW_MAX;
    s->line[s->head] = x;
    return s->line[(s->head - s->delay + CTRL_PREVIEW_MAX) % CTRL_PREVIEW_MAX];
}

/* value and derivative of one stream */
static double stream_update(CtrlShaping *s, CtrlStream *st, double x, double *rate) {
    const CtrlShapingOptions *o = &s->options;
    if (o->reference_rate_limit > 0.0) {
        const double step = o->reference_rate_limit * s->sample_time;
        x = st->started ? st->rate_limited + fmin(fmax(x - st->rate_limited, -step), step) : x;
        st->rate_limited = x;
    }
    if (o->prefilter_hz > 0.0) {
        if (!st->started) {
            st->y = x;
            st->v = 0.0;
        } else {
            const double y = s->a11 * st->y + s->a12 * st->v + s->b1 * x;
            st->v = s->a21 * st->y + s->a22 * st->v + s->b2 * x;
            st->y = y;
        }
        st->started = 1;
        *rate = st->v;
        return st->y;
    }
    st->started = 1;
    *rate = ctrl_derivative_update(&st->derivative, x);
    return x;
}

void ctrl_shaping_update(CtrlShaping *s, double F_ref, double F_ref_preview, double *F_D, double *rate,
                         double *z_dot_desired) {
    const CtrlShapingOptions *o = &s->options;
    double rate_now, rate_ahead;
    if (o->preview_s > 0.0 && o->prefilter_hz > 0.0) {
        *F_D = delayed(s, stream_update(s, &s->ahead, F_ref_preview, &rate_ahead));
    } else {
        *F_D = stream_update(s, &s->now, F_ref, &rate_now);
        if (o->preview_s > 0.0) stream_update(s, &s->ahead, F_ref_preview, &rate_ahead);
        else rate_ahead = rate_now;
    }
    if (o->prediction_s > 0.0) {
        const double tau = o->prediction_s, r1 = ctrl_derivative_update(&s->d2, rate_ahead);
        const double r2 = ctrl_derivative_update(&s->d3, r1);
        rate_ahead += tau * r1 + 0.5 * tau * tau * r2;
    }
    *z_dot_desired = o->env_stiffness > 0.0 ? rate_ahead / o->env_stiffness : NAN;
    *rate = o->feedforward_scale * rate_ahead;
}
