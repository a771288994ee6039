/* The two chamber-pressure estimators of Turkseven & Ueda (2017), driven by the measured valve pressures and the
 * measured piston position.
 *
 * Standard model (section III, eq. 1, Fig. 2): each line is a dead volume lumped into its chamber,
 * V_ci = V_pi + V_L,i, at one pressure; the valve flow fills it. Integrated in the mass form
 * d m_i/dt = mdot_vi (P_ci = m_i R T / V_ci, exact for any piston motion, no dV/dt needed) with the valve flow of
 * the command held over the last sample (models/valve.c valve_port_flows), the valve pressures interpolated
 * linearly between the two samples (trapezoidal rule on the flow). The first call starts at rest, P_ci = P_vi.
 *
 * Line model (section IV, eqs. 13-18): each side is the valve half of the line (V_L/2, pressure P_vi, measured)
 * and the actuator half plus the chamber (V_ci = V_pi + V_L/2, pressure P_ci), joined by the air column carrying
 * mdot_ci:
 *
 *     d(P_ci V_ci)/dt = mdot_ci R T                                                   (14), mass form (18)
 *     d mdot_ci/dt   = (P_vi - P_ci) A_t/L_t - f(mdot_ci, P_vi, P_ci) mdot_ci          (13)
 *     f: models/line.c line_friction_coefficient (eq. 16 with LINE_FRICTION_PAPER), rho = (P_vi + P_ci)/(2 R T) (17)
 *
 * States X_i = P_ci V_ci and q_i = mdot_ci. Between two samples valve pressure and position are interpolated
 * linearly and the model is integrated in `substeps` steps of symplectic Euler with the friction implicit (its
 * coefficient taken at the start of the sample): q' = (q + h (P_v - P_c) A_t/L_t)/(1 + h f), X' = X + h R T q'.
 * Unconditionally stable in the friction, energy-preserving in the lossless part. The first call starts at rest
 * (P_ci = P_vi, no flow). */
#ifndef CTRL_ESTIMATORS_H
#define CTRL_ESTIMATORS_H

#include "controller.h"

typedef struct {
    const CtrlPlant *plant;
    double m[2];          /* kg of air in line + chamber, per side */
    double p_valve[2];    /* Pa, valve pressures at the previous sample */
    int started;
} CtrlStandardEstimator;

CTRL_API size_t ctrl_standard_estimator_size(void);
CTRL_API void ctrl_standard_estimator_init(CtrlStandardEstimator *e, const CtrlPlant *plant);
CTRL_API void ctrl_standard_estimator_reset(CtrlStandardEstimator *e);
/* V_c1, V_c2 (m^3) of the standard model at x: chamber plus the whole line. */
CTRL_API void ctrl_standard_volumes(const CtrlPlant *plant, double x, double *v_a, double *v_b);
/* Advance over the last sample (length dt, command u held over it) to the valve pressures and position now;
 * writes the chamber pressure estimates (Pa). */
CTRL_API void ctrl_standard_estimator_advance(CtrlStandardEstimator *e, double u, double p_valve_a, double p_valve_b,
                                              double x, double dt, double *p_chamber_a, double *p_chamber_b);

typedef struct {
    const CtrlPlant *plant;
    int substeps;         /* integration steps per sample */
    int friction;         /* LineFriction of models/line.h; LINE_FRICTION_PAPER = eq. 16 */
    double X[2];          /* P_ci V_ci, Pa m^3 */
    double q[2];          /* mdot_ci, kg/s, positive into the chamber */
    double f[2];          /* friction coefficient used over the last sample, 1/s */
    double p_valve[2], x; /* previous sample */
    int started;
} CtrlLineObserver;

CTRL_API size_t ctrl_line_observer_size(void);
CTRL_API void ctrl_line_observer_init(CtrlLineObserver *o, const CtrlPlant *plant, int substeps, int friction);
CTRL_API void ctrl_line_observer_reset(CtrlLineObserver *o);
/* V_c1, V_c2 (m^3) of the line model at x: chamber plus the actuator half of the line. */
CTRL_API void ctrl_line_volumes(const CtrlPlant *plant, double x, double *v_a, double *v_b);
/* Integrate from the previous sample to this one (valve pressures and position interpolated). */
CTRL_API void ctrl_line_observer_advance(CtrlLineObserver *o, double p_valve_a, double p_valve_b, double x,
                                         double dt);
CTRL_API void ctrl_line_observer_pressures(const CtrlLineObserver *o, double x, double *p_a, double *p_b);
/* f_i (1/s) at the current flow, density from the mean of p_valve and the chamber pressure at x (eq. 17). */
CTRL_API double ctrl_line_observer_friction(const CtrlLineObserver *o, int side, double p_valve, double x);

#endif
