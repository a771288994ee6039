#include "valve_inverse.h"

#include <math.h>

/* psi of the four edges P->A, A->T, P->B, B->T at critical ratio b */
static void edges(const CtrlPlant *p, double b, double p_a, double p_b, double psi[4]) {
    const double r = p->table.laminar_ratio, ps = p->p_supply, pe = p->p_atm, T = p->T;
    psi[0] = iso6358_mass_flow(1.0, b, r, ps, p_a, T, T);
    psi[1] = iso6358_mass_flow(1.0, b, r, p_a, pe, T, T);
    psi[2] = iso6358_mass_flow(1.0, b, r, ps, p_b, T, T);
    psi[3] = iso6358_mass_flow(1.0, b, r, p_b, pe, T, T);
}

static double signed_opening(const ValveTable *t, double C) {
    if (C >= 0.0) return C > 0.0 ? valve_opening_for_conductance(t, C) : 0.0;
    return -valve_opening_for_conductance(t, -C);
}

double ctrl_command_for_rate(const CtrlPlant *p, double rate, double w_a, double w_b, double p_a, double p_b,
                             double u_prev, int leak, double *conductance, double *psi_T) {
    double C_leak, b_leak, b, unused, psi[4];
    valve_edge(&p->table, -1.0, &C_leak, &b_leak);
    double leak_pos = 0.0, leak_neg = 0.0;
    if (leak) { /* u > 0 leaves A->T and P->B closed; u < 0 leaves P->A and B->T closed */
        edges(p, b_leak, p_a, p_b, psi);
        leak_pos = C_leak * (-w_a * psi[1] - w_b * psi[2]);
        leak_neg = C_leak * (w_a * psi[0] + w_b * psi[3]);
    }
    valve_edge(&p->table, fabs(u_prev), &unused, &b);
    double u = 0.0, C = 0.0, psi_total = 0.0;
    for (int pass = 0; pass < 2; pass++) {
        edges(p, b, p_a, p_b, psi);
        const double pos = fmax(w_a * psi[0] + w_b * psi[3], 0.0);
        const double neg = fmax(w_a * psi[1] + w_b * psi[2], 0.0);
        if (rate >= C_leak * pos + leak_pos) { /* the model's rate at u = 0 (all four edges at the leak) */
            psi_total = pos;
            C = pos > 0.0 ? (rate - leak_pos) / pos : INFINITY;
        } else {
            psi_total = neg;
            C = -(neg > 0.0 ? (leak_neg - rate) / neg : INFINITY);
        }
        u = signed_opening(&p->table, C);
        valve_edge(&p->table, fabs(u), &unused, &b);
    }
    *conductance = C;
    *psi_T = psi_total;
    return fmax(-1.0, fmin(1.0, u));
}
