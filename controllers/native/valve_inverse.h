/* The valve command for a desired rate of force (eqs. 5-8 and 27 solved for the conductance).
 *
 * The ports' flows weighted by w_a = R T A1 / V_a and w_b = R T A2 / V_b give a rate of force
 * w_a mdot_a - w_b mdot_b (N/s). For a command of one sign the two opened edges carry C psi each (psi: ISO 6358
 * flow per unit conductance, models/valve.c iso6358_mass_flow with C = 1), so
 *
 *     C = (rate - leak_rate) / psi_T,   psi_T = w_a psi_a + w_b psi_b   (the edges that sign opens)
 *
 * With `leak` the two edges the command leaves closed stay in the model at the table's row-1 (leak) conductance
 * (their flow is leak_rate, known from the same table and pressures); without it leak_rate = 0 as in eq. 8.
 * The sign is the one whose model can deliver `rate`: the net rate is monotone in the signed opening, so `rate`
 * above its value at u = 0 needs u > 0. |C| goes through the table's inverse (valve_opening_for_conductance:
 * smallest opening that reaches it; at or below the leak: 0). The critical ratio of the opened edges depends on
 * the opening: one pass with b at |u_prev|, one with b at the opening found. */
#ifndef CTRL_VALVE_INVERSE_H
#define CTRL_VALVE_INVERSE_H

#include "controller.h"

/* Command u in [-1, 1] for `rate` (N/s) with port pressures p_a, p_b (Pa); writes the signed conductance asked
 * for (m^3/(s Pa), +-inf when the opened edges cannot deliver it) and psi_T. */
CTRL_API double ctrl_command_for_rate(const CtrlPlant *plant, double rate, double w_a, double w_b, double p_a,
                                      double p_b, double u_prev, int leak, double *conductance, double *psi_T);

#endif
