/* Double-acting pneumatic cylinder: a force element between its barrel and its rod. From the two chamber
 * pressures and the rod's position s and velocity v, which are states of the mechanism the rod drives (a load,
 * models/load.h, or a linkage), it gives the force on the rod, force + stop_force (area balance and friction; the
 * end-stop contacts), and the chamber volumes and their rates. s in [0, stroke] (0: fully retracted; chamber A is on the cap side and grows
 * with s). Own state: [z (m), the LuGre bristle deflection]. The piston mass moves with the rod: the mechanism adds
 * it to its inertia. */
#ifndef CYLINDER_H
#define CYLINDER_H

#include <stddef.h>

typedef enum { FRICTION_COULOMB_VISCOUS = 0, FRICTION_STRIBECK = 1, FRICTION_LUGRE = 2 } CylinderFriction;

typedef struct {
    double bore, rod_diameter, stroke;   /* m */
    double dead_volume_a, dead_volume_b; /* m^3, chamber volume at the end of the stroke, port fittings included */
    double piston_mass;                  /* kg, piston and rod */
    int friction;                        /* CylinderFriction */
    double viscous;                      /* N s/m */
    double coulomb, stiction;            /* N: sliding (Coulomb) and breakaway (static) force */
    double stribeck_velocity;            /* m/s */
    double smoothing_velocity;           /* m/s, width of the tanh that smooths sign(v) */
    double lugre_stiffness, lugre_damping; /* sigma0 N/m, sigma1 N s/m */
    double stop_stiffness, stop_damping; /* end stops: N/m, N s/m */
    double p_atm;                        /* Pa, acting on the rod side of the area balance */
} CylinderParams;

#define CYLINDER_STATES 1

typedef struct {
    double area_a, area_b, area_rod;   /* m^2 */
    double volume_a, volume_b;         /* m^3 */
    double dvolume_a, dvolume_b;       /* m^3/s */
    double friction_force;             /* N, against the motion */
    double force;                      /* N, on the rod along +s: area balance - friction */
    double stop_force;                 /* N, on the rod along +s: end-stop contacts (0 inside the stroke) */
} CylinderOutputs;

/* Check the parameters of the instance `name` (its parameter prefix, e.g. "cylinder"); on a problem write a
 * message naming the parameter and return nonzero. */
int cylinder_check(const CylinderParams *p, const char *name, char *message, size_t size);

/* Initial state (relaxed bristles) and its nominal magnitude. */
void cylinder_initial_state(double *z, double *nominal);

/* Areas, volumes and volume rates at rod position s (m) and velocity v (m/s): available before the pressures.
 * Beyond a stop the volumes stay near their end values (the contact deforms the stop, not the gas). Returns nonzero,
 * with a message, when the piston is more than a stroke beyond an end (no stop holds it) or a volume is not
 * positive. */
int cylinder_geometry(const CylinderParams *p, double s, double v, CylinderOutputs *out, char *message, size_t size);

/* Force on the rod for chamber pressures p_a, p_b (Pa), and the rate dz of the own state z. Call
 * cylinder_geometry first. */
void cylinder_force(const CylinderParams *p, double s, double v, const double *z, double p_a, double p_b,
                    double *dz, CylinderOutputs *out);

#endif
