/* Finite-volume pneumatic transmission line (after Krichel & Sawodny 2014, as used by Turkseven & Ueda 2017).
 *
 * Staggered grid of N equal cells of length dx = L/N. Cell i (0..N-1) holds the air mass m_i; face j (1..N) holds
 * the mass flow q_j from cell j-1 to cell j, where "cell N" is the downstream component at pressure p_b. Faces
 * 1..N-1 join two cell centres (length dx); face N joins the last centre to the line's end (length dx/2).
 *
 *   port a (valve side):    takes the mass flow m_flow_a into cell 0, gives p_a = p_0
 *   port b (actuator side): takes the pressure p_b, gives m_flow_b = q_N
 *
 * State vector: [m_0 .. m_{N-1}, q_1 .. q_N], 2N entries. Isothermal: p_i = m_i R T / V_cell. */
#ifndef LINE_H
#define LINE_H

#include <stddef.h>

#define LINE_MAX_SEGMENTS 64

typedef enum {
    LINE_FRICTION_BLENDED = 0, /* Hagen-Poiseuille below Re 2300, Blasius above 4000, smoothstep between (default) */
    LINE_FRICTION_PAPER = 1,   /* Turkseven & Ueda eq. (16)/(43): laminar + turbulent terms added */
    LINE_FRICTION_LAMINAR = 2  /* Hagen-Poiseuille at every Reynolds number */
} LineFriction;

typedef struct {
    double length;      /* m */
    double diameter;    /* m, inner */
    double temperature; /* K, of the air in the line (isothermal) */
    double viscosity;   /* Pa s, dynamic viscosity of air */
    int segments;       /* N */
    int friction;       /* LineFriction */
} LineParams;

static inline size_t line_state_count(const LineParams *p) { return 2 * (size_t)p->segments; }

/* Check the parameters; on a problem write a message naming it and return nonzero. */
int line_check(const LineParams *p, char *message, size_t size);

/* Uniform pressure p0 (Pa), no flow. */
void line_initial_state(const LineParams *p, double p0, double *x);

/* Nominal magnitudes of the states at pressure p_nominal (Pa), for error control. */
void line_state_nominals(const LineParams *p, double p_nominal, double *nominal);

/* Friction coefficient f (1/s) in dq/dt = ... - f q, for mass flow q (kg/s) at density rho (kg/m^3). */
double line_friction_coefficient(int friction, double q, double rho, double diameter, double viscosity);

/* Derivatives dx of the state x, and the port outputs, for the port inputs m_flow_a (kg/s) and p_b (Pa). */
void line_derivatives(const LineParams *p, const double *x, double m_flow_a, double p_b, double *dx, double *p_a,
                      double *m_flow_b);

/* Pressure of the first cell, the port-a pressure (Pa): known from the state alone, before the port-a flow. */
double line_inlet_pressure(const LineParams *p, const double *x);

/* Total air mass in the line, kg. */
double line_mass(const LineParams *p, const double *x);

#endif
