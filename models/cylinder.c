#include "cylinder.h"

#include <math.h>
#include <stdio.h>

#define PI 3.14159265358979323846

#define REQUIRE(cond, ...)                            \
    do {                                              \
        if (!(cond)) {                                \
            snprintf(message, size, __VA_ARGS__);     \
            return 1;                                 \
        }                                             \
    } while (0)

int cylinder_check(const CylinderParams *p, char *message, size_t size) {
    REQUIRE(p->bore > 0.0, "cylinder_bore = %g m must be > 0", p->bore);
    REQUIRE(p->rod_diameter >= 0.0 && p->rod_diameter < p->bore,
            "cylinder_rod_diameter = %g m must be in [0, cylinder_bore = %g m)", p->rod_diameter, p->bore);
    REQUIRE(p->stroke > 0.0, "cylinder_stroke = %g m must be > 0", p->stroke);
    REQUIRE(p->dead_volume_a > 0.0, "cylinder_dead_volume_a = %g m3 must be > 0", p->dead_volume_a);
    REQUIRE(p->dead_volume_b > 0.0, "cylinder_dead_volume_b = %g m3 must be > 0", p->dead_volume_b);
    REQUIRE(p->piston_mass + p->env_mass > 0.0, "piston_mass + env_mass = %g kg must be > 0", p->piston_mass + p->env_mass);
    REQUIRE(p->friction >= 0 && p->friction <= 2, "cylinder_friction_model = %d is outside [0, 2]", p->friction);
    REQUIRE(p->stiction >= p->coulomb, "cylinder_stiction = %g N must be >= cylinder_coulomb = %g N", p->stiction, p->coulomb);
    REQUIRE(p->smoothing_velocity > 0.0, "cylinder_smoothing_velocity = %g m/s must be > 0", p->smoothing_velocity);
    REQUIRE(p->stribeck_velocity > 0.0, "cylinder_stribeck_velocity = %g m/s must be > 0", p->stribeck_velocity);
    REQUIRE(p->env_rest_position >= 0.0 && p->env_rest_position <= p->stroke,
            "env_rest_position = %g m must be in [0, cylinder_stroke = %g m]", p->env_rest_position, p->stroke);
    return 0;
}

void cylinder_geometry(const CylinderParams *p, const double *x, CylinderOutputs *out) {
    out->area_a = 0.25 * PI * p->bore * p->bore;
    out->area_rod = 0.25 * PI * p->rod_diameter * p->rod_diameter;
    out->area_b = out->area_a - out->area_rod;
    out->volume_a = p->dead_volume_a + out->area_a * x[0];
    out->volume_b = p->dead_volume_b + out->area_b * (p->stroke - x[0]);
    out->dvolume_a = out->area_a * x[1];
    out->dvolume_b = -out->area_b * x[1];
}

/* Stribeck curve g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2), N */
static double stribeck(const CylinderParams *p, double v) {
    const double r = v / p->stribeck_velocity;
    return p->coulomb + (p->stiction - p->coulomb) * exp(-r * r);
}

void cylinder_derivatives(const CylinderParams *p, const double *x, double p_a, double p_b, double *dx,
                          CylinderOutputs *out) {
    const double s = x[0], v = x[1], z = x[2];
    double friction, dz = 0.0;
    switch (p->friction) {
    case FRICTION_LUGRE: {
        const double g = stribeck(p, v);
        dz = g > 0.0 ? v - p->lugre_stiffness * fabs(v) * z / g : 0.0; /* no friction: the bristles stay relaxed */
        friction = p->lugre_stiffness * z + p->lugre_damping * dz + p->viscous * v;
        break;
    }
    case FRICTION_STRIBECK:
        friction = stribeck(p, v) * tanh(v / p->smoothing_velocity) + p->viscous * v;
        break;
    default:
        friction = p->coulomb * tanh(v / p->smoothing_velocity) + p->viscous * v;
    }
    double stop = 0.0; /* one-sided spring-damper contacts at both ends of the stroke */
    if (s < 0.0) stop = -p->stop_stiffness * s - (v < 0.0 ? p->stop_damping * v : 0.0);
    if (s > p->stroke) stop = -p->stop_stiffness * (s - p->stroke) - (v > 0.0 ? p->stop_damping * v : 0.0);

    out->load_force = p->env_stiffness * (s - p->env_rest_position);
    out->friction_force = friction;
    /* F_P - P_atm A_rod (eqs. 3-4) against friction, environment, end stops */
    const double pneumatic = p_a * out->area_a - p_b * out->area_b - p->p_atm * out->area_rod;
    dx[0] = v;
    dx[1] = (pneumatic - friction - out->load_force - p->env_damping * v + stop) / (p->piston_mass + p->env_mass);
    dx[2] = dz;
}
