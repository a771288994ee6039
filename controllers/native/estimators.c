#include "estimators.h"

#include <math.h>

#include "line.h"

size_t ctrl_standard_estimator_size(void) { return sizeof(CtrlStandardEstimator); }

void ctrl_standard_estimator_init(CtrlStandardEstimator *e, const CtrlPlant *plant) {
    e->plant = plant;
    ctrl_standard_estimator_reset(e);
}

void ctrl_standard_estimator_reset(CtrlStandardEstimator *e) {
    e->m[0] = e->m[1] = 0.0;
    e->p_valve[0] = e->p_valve[1] = 0.0;
    e->started = 0;
}

void ctrl_standard_volumes(const CtrlPlant *p, double x, double *v_a, double *v_b) {
    ctrl_plant_volumes(p, x, v_a, v_b);
    *v_a += p->line[0].volume;
    *v_b += p->line[1].volume;
}

static void valve_flows(const CtrlPlant *p, double u, double p_a, double p_b, double *m_a, double *m_b) {
    valve_port_flows(&p->table, fmax(-1.0, fmin(1.0, u)), p->p_supply, p->p_atm, p_a, p_b, p->T, p->T, p->T, m_a,
                     m_b);
}

void ctrl_standard_estimator_advance(CtrlStandardEstimator *e, double u, double pva, double pvb, double x, double dt,
                                     double *p_chamber_a, double *p_chamber_b) {
    const CtrlPlant *p = e->plant;
    double V[2];
    ctrl_standard_volumes(p, x, &V[0], &V[1]);
    if (!e->started) {
        e->started = 1;
        e->m[0] = pva * V[0] / p->RT;
        e->m[1] = pvb * V[1] / p->RT;
    } else {
        double a0, b0, a1, b1;
        valve_flows(p, u, e->p_valve[0], e->p_valve[1], &a0, &b0);
        valve_flows(p, u, pva, pvb, &a1, &b1);
        const double floor = 1e-3 * p->p_atm * 1e-9 / p->RT; /* keep the masses positive */
        e->m[0] = fmax(e->m[0] + 0.5 * dt * (a0 + a1), floor);
        e->m[1] = fmax(e->m[1] + 0.5 * dt * (b0 + b1), floor);
    }
    e->p_valve[0] = pva;
    e->p_valve[1] = pvb;
    *p_chamber_a = e->m[0] * p->RT / V[0];
    *p_chamber_b = e->m[1] * p->RT / V[1];
}

size_t ctrl_line_observer_size(void) { return sizeof(CtrlLineObserver); }

void ctrl_line_observer_init(CtrlLineObserver *o, const CtrlPlant *plant, int substeps, int friction) {
    o->plant = plant;
    o->substeps = substeps;
    o->friction = friction;
    ctrl_line_observer_reset(o);
}

void ctrl_line_observer_reset(CtrlLineObserver *o) {
    for (int i = 0; i < 2; i++) o->X[i] = o->q[i] = o->f[i] = o->p_valve[i] = 0.0;
    o->x = 0.0;
    o->started = 0;
}

void ctrl_line_volumes(const CtrlPlant *p, double x, double *v_a, double *v_b) {
    ctrl_plant_volumes(p, x, v_a, v_b);
    *v_a += 0.5 * p->line[0].volume;
    *v_b += 0.5 * p->line[1].volume;
}

static double friction(const CtrlLineObserver *o, int i, double p_valve, double volume) {
    const CtrlPlant *p = o->plant;
    const double rho = 0.5 * (p_valve + o->X[i] / volume) / p->RT;
    return line_friction_coefficient(o->friction, o->q[i], rho, p->line[i].diameter, p->viscosity);
}

double ctrl_line_observer_friction(const CtrlLineObserver *o, int side, double p_valve, double x) {
    double V[2];
    ctrl_line_volumes(o->plant, x, &V[0], &V[1]);
    return friction(o, side, p_valve, V[side]);
}

void ctrl_line_observer_advance(CtrlLineObserver *o, double pva, double pvb, double x, double dt) {
    const CtrlPlant *p = o->plant;
    const double pv[2] = {pva, pvb};
    if (!o->started) {
        double V[2];
        ctrl_line_volumes(p, x, &V[0], &V[1]);
        o->started = 1;
        for (int i = 0; i < 2; i++) {
            o->X[i] = pv[i] * V[i];
            o->q[i] = 0.0;
        }
        for (int i = 0; i < 2; i++) o->f[i] = friction(o, i, pv[i], V[i]);
        o->p_valve[0] = pva;
        o->p_valve[1] = pvb;
        o->x = x;
        return;
    }
    const int n = o->substeps;
    const double h = dt / n;
    const double floor = 1e-3 * p->p_atm * 1e-9;
    double V0[2], V1[2];
    ctrl_line_volumes(p, o->x, &V0[0], &V0[1]);
    ctrl_line_volumes(p, x, &V1[0], &V1[1]); /* linear in x within the stroke */
    for (int i = 0; i < 2; i++) o->f[i] = friction(o, i, o->p_valve[i], V0[i]); /* at the start of the sample */
    for (int i = 0; i < 2; i++) {
        const double gain = p->line[i].area / p->line[i].length;
        double X = o->X[i], q = o->q[i];
        for (int j = 1; j <= n; j++) {
            const double th = (double)j / n;
            const double V = V0[i] + th * (V1[i] - V0[i]);
            const double p_v = o->p_valve[i] + th * (pv[i] - o->p_valve[i]);
            q = (q + h * (p_v - X / V) * gain) / (1.0 + h * o->f[i]);
            X = fmax(X + h * p->RT * q, floor);
        }
        o->X[i] = X;
        o->q[i] = q;
    }
    o->p_valve[0] = pva;
    o->p_valve[1] = pvb;
    o->x = x;
}

void ctrl_line_observer_pressures(const CtrlLineObserver *o, double x, double *p_a, double *p_b) {
    double V[2];
    ctrl_line_volumes(o->plant, x, &V[0], &V[1]);
    *p_a = o->X[0] / V[0];
    *p_b = o->X[1] / V[1];
}
