/* Finite-volume pneumatic transmission line (after Krichel & Sawodny 2014, as used by Turkseven & Ueda 2017), with
 * frequency-dependent wall friction (line_friction.h) and heat exchange with the wall (line_thermal.h).
 *
 * Vertex-centred staggered grid of N pressure nodes and N flow faces, dx = L / (N - 1/2):
 *   node 0 at x = 0 holds the half cell [0, dx/2], so p_a is the pressure at the line's inlet;
 *   node i = 1..N-1 at x = i dx holds [i dx - dx/2, i dx + dx/2] (node N-1 ends at x = L);
 *   face j = 0..N-2 joins node j to node j+1 (length dx); face N-1 joins node N-1 to the end x = L (length dx/2),
 *   where the downstream component imposes p_b.
 * The node volumes add up to the tube's volume and the face lengths to its length: compliance and inertance are
 * exact, the line's air stays inside the line (the end component needs no share of it), and both ends are second
 * order (at x = 0 the pressure is taken where it is imposed; at x = L the half face is the ghost-point boundary).
 *
 *   port a (valve side):    takes the mass flow m_flow_a into node 0 (at temperature T_a if it enters), gives p_a
 *   port b (actuator side): takes the pressure p_b (and the temperature T_b of air entering), gives m_flow_b
 *
 * Two models (line_model):
 *   LINE_MODEL_STEADY: isothermal (T = T_wall), steady friction law. State [M (N) | q (N) | zeros].
 *   LINE_MODEL_UNSTEADY_THERMAL: unsteady friction (LINE_FRICTION_TERMS filtered flows per face) and wall heat
 *     exchange (LINE_THERMAL_MODES per node, energy equation in enthalpy form). State
 *     [M (N) | q (N) | theta (N x modes, node-major) | w (N x terms, face-major)].
 * In both, the mass balance is the state equation of M, so the line's air mass is conserved exactly; in the second
 * the internal energy sum M c_v T changes exactly by the enthalpy through the ports plus the wall heat (the face
 * enthalpy fluxes telescope; the air's kinetic energy and frictional heating are neglected). */
#ifndef LINE_H
#define LINE_H

#include <stddef.h>

#include "line_friction.h"
#include "line_thermal.h"

#define LINE_MAX_SEGMENTS 64

typedef enum {
    LINE_MODEL_STEADY = 0,          /* steady friction, isothermal: the model of releases before issue 6 */
    LINE_MODEL_UNSTEADY_THERMAL = 1 /* unsteady friction + wall heat transfer (default) */
} LineModel;
#define LINE_MODELS 2

#define LINE_STATES_PER_SEGMENT_MAX (2 + LINE_THERMAL_MODES + LINE_FRICTION_TERMS)

typedef struct {
    double length;      /* m */
    double diameter;    /* m, inner */
    double temperature; /* K, of the tube wall (and of the air at rest) */
    double viscosity;   /* Pa s, dynamic viscosity of air */
    int segments;       /* N */
    int friction;       /* LineFriction: the steady law */
    int model;          /* LineModel */
} LineParams;

typedef struct {
    double m_flow_a; /* kg/s into the line at port a */
    double T_a;      /* K, of the air entering at port a */
    double p_b;      /* Pa, imposed at port b */
    double T_b;      /* K, of the air entering at port b */
} LinePortInputs;

typedef struct {
    double p_a;      /* Pa, at x = 0 */
    double T_a;      /* K, of node 0 (air leaving at port a) */
    double m_flow_b; /* kg/s out of the line at port b */
    double T_b;      /* K, of the last node (air leaving at port b) */
} LinePortOutputs;

size_t line_state_count(const LineParams *p);

/* Check the parameters; on a problem write a message naming the parameter, its value and the allowed values. */
int line_check(const LineParams *p, char *message, size_t size);

/* Uniform pressure p0 (Pa) at the wall temperature, no flow. */
void line_initial_state(const LineParams *p, double p0, double *x);

/* Nominal magnitudes of the states at pressure p_nominal (Pa), for error control. */
void line_state_nominals(const LineParams *p, double p_nominal, double *nominal);

/* Derivatives dx of the state x, and the port outputs. Nonzero (and a message) if x is not physical (a node's
 * mass or temperature not positive): a trial state of the integrator to reject. */
int line_derivatives(const LineParams *p, const double *x, const LinePortInputs *in, double *dx, LinePortOutputs *out,
                     char *message, size_t size);

/* Pressure at x = 0, the port-a pressure (Pa): known from the state alone, before the port-a flow. */
double line_inlet_pressure(const LineParams *p, const double *x);

/* Total air mass in the line, kg. */
double line_mass(const LineParams *p, const double *x);

/* Internal energy of the line's air, sum M c_v T (J), and the heat flow from the wall into the air (W). */
double line_internal_energy(const LineParams *p, const double *x);
double line_wall_heat_flow(const LineParams *p, const double *x);

/* The stiff part: the per-face friction blocks and the per-node thermal blocks of the Jacobian, frozen at x (for
 * the inputs in), and the inlet node's coupling to what feeds it: inlet_conductance = -d m_flow_a / d p_a
 * (kg/(s Pa), >= 0; 0 for an imposed flow), which with the half-size inlet node makes the fastest decay of the
 * line (e.g. 4.6e3 1/s behind an open valve at 10 m / 4 mm). op holds line_stiff_size(p) doubles. apply/solve act
 * on the line's slice of a state vector: Lv = L v, and r <- (I - g L)^-1 r (solve keeps the factors of the last g
 * in op); L is zero on the masses but the inlet node's. */
#define LINE_STIFF_SIZE(segments) ((4 + LINE_FRICTION_FACTORS + LINE_THERMAL_FACTORS) * (size_t)(segments) + 2)
size_t line_stiff_size(const LineParams *p); /* LINE_STIFF_SIZE(p->segments) */
void line_stiff_freeze(const LineParams *p, const double *x, const LinePortInputs *in, double inlet_conductance,
                       double *op);
void line_stiff_apply(const LineParams *p, const double *op, const double *v, double *Lv);
void line_stiff_solve(const LineParams *p, double *op, double g, double *r);

#endif
