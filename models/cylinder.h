/* Double-acting cylinder rigidly coupled to a spring-mass-damper contact environment.
 * x in [0, stroke] is the piston position (0: fully retracted; chamber A is on the cap side and grows with x).
 * State [x (m), v (m/s), z (m, LuGre bristle deflection)]. */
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
    double env_stiffness;                /* N/m, its force is the load-cell force */
    double env_mass;                     /* kg */
    double env_damping;                  /* N s/m */
    double env_rest_position;            /* m, piston position at which the environment spring is relaxed */
    double p_atm;                        /* Pa, acting on the rod side of the area balance */
} CylinderParams;

#define CYLINDER_STATES 3

typedef struct {
    double area_a, area_b, area_rod;   /* m^2 */
    double volume_a, volume_b;         /* m^3 */
    double dvolume_a, dvolume_b;       /* m^3/s */
    double load_force;                 /* N, load cell (environment spring) */
    double friction_force;             /* N */
} CylinderOutputs;

int cylinder_check(const CylinderParams *p, char *message, size_t size);

/* Geometry (volumes and their rates) from the state only: available before the chamber pressures. */
void cylinder_geometry(const CylinderParams *p, const double *x, CylinderOutputs *out);

/* Derivatives for chamber pressures p_a, p_b (Pa); fills the force outputs. Call cylinder_geometry first. */
void cylinder_derivatives(const CylinderParams *p, const double *x, double p_a, double p_b, double *dx,
                          CylinderOutputs *out);

#endif
