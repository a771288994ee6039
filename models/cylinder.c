#include "cylinder.h"

#include <math.h>

#include "require.h"

#define PI 3.14159265358979323846

int cylinder_check(const CylinderParams *p, const char *name, char *message, size_t size) {
    REQUIRE(p->bore > 0.0, "%s_bore = %g m must be > 0", name, p->bore);
    REQUIRE(p->rod_diameter >= 0.0 && p->rod_diameter < p->bore,
            "%s_rod_diameter = %g m must be in [0, %s_bore = %g m)", name, p->rod_diameter, name, p->bore);
    REQUIRE(p->stroke > 0.0, "%s_stroke = %g m must be > 0", name, p->stroke);
    REQUIRE(p->dead_volume_a > 0.0, "%s_dead_volume_a = %g m3 must be > 0", name, p->dead_volume_a);
    REQUIRE(p->dead_volume_b > 0.0, "%s_dead_volume_b = %g m3 must be > 0", name, p->dead_volume_b);
    REQUIRE(p->piston_mass >= 0.0, "%s_piston_mass = %g kg must be >= 0", name, p->piston_mass);
    REQUIRE(p->friction >= 0 && p->friction <= 2, "%s_friction_model = %d is outside [0, 2]", name, p->friction);
    REQUIRE(p->stiction >= p->coulomb, "%s_stiction = %g N must be >= %s_coulomb = %g N", name, p->stiction, name,
            p->coulomb);
    REQUIRE(p->smoothing_velocity > 0.0, "%s_smoothing_velocity = %g m/s must be > 0", name, p->smoothing_velocity);
    REQUIRE(p->stribeck_velocity > 0.0, "%s_stribeck_velocity = %g m/s must be > 0", name, p->stribeck_velocity);
    return 0;
}

void cylinder_initial_state(double *z, double *nominal) {
    z[0] = 0.0;
    nominal[0] = 1e-5; /* m: bristle deflections are microns */
}

int cylinder_geometry(const CylinderParams *p, double s, double v, CylinderOutputs *out, char *message, size_t size) {
    out->area_a = 0.25 * PI * p->bore * p->bore;
    out->area_rod = 0.25 * PI * p->rod_diameter * p->rod_diameter;
    out->area_b = out->area_a - out->area_rod;
    /* The gas does not follow the piston all the way into a deflected end stop: the contact's compliance is the
     * bumper's, not the chamber's. With the volume following s, a 19 bar chamber drove the piston 4.8 mm into the
     * stop at 10 m/s and V_b to 0. Beyond an end the gas position bends over smoothly,
     * s_gas = end + b tanh(overrun / b), b = half the dead volume's length V_dead / A: it follows the piston for
     * the stop's usual sub-mm deflections (0.3 mm: V differs by 0.1 % of V_dead) and never squeezes a chamber below
     * half its dead volume. Smooth on purpose: a clamp (a kink in V(s)) let the integrator's error through unseen
     * (a sealed actuator's air mass drifted 2.7e-8 at solver tolerance 1e-10). */
    double s_gas = s, ds_gas = 1.0;
    if (s < 0.0 || s > p->stroke) {
        const int at_b = s > 0.0; /* beyond the end where chamber B is smallest */
        const double over = at_b ? s - p->stroke : -s;
        /* a stop deflected by a whole stroke holds nothing (stop_stiffness 0 or far too soft): the piston has left */
        REQUIRE(over <= p->stroke, "piston position %g m is more than a stroke (%g m) beyond the stroke's end: the end "
                "stop (stop_stiffness = %g N/m) does not hold the piston", s, p->stroke, p->stop_stiffness);
        const double blend = 0.5 * (at_b ? p->dead_volume_b / out->area_b : p->dead_volume_a / out->area_a);
        const double bent = blend * tanh(over / blend), slope = 1.0 - (bent / blend) * (bent / blend);
        s_gas = at_b ? p->stroke + bent : -bent;
        ds_gas = slope;
    }
    const double v_gas = ds_gas * v;
    out->volume_a = p->dead_volume_a + out->area_a * s_gas;
    out->volume_b = p->dead_volume_b + out->area_b * (p->stroke - s_gas);
    out->dvolume_a = out->area_a * v_gas;
    out->dvolume_b = -out->area_b * v_gas;
    REQUIRE(out->volume_a > 0.0 && out->volume_b > 0.0,
            "chamber volume not positive (V_a = %g m3, V_b = %g m3) at piston position %g m", out->volume_a,
            out->volume_b, s);
    return 0;
}

/* Stribeck curve g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2), N */
static double stribeck(const CylinderParams *p, double v) {
    const double r = v / p->stribeck_velocity;
    return p->coulomb + (p->stiction - p->coulomb) * exp(-r * r);
}

void cylinder_force(const CylinderParams *p, double s, double v, const double *z, double p_a, double p_b,
                    double *dz, CylinderOutputs *out) {
    double friction;
    dz[0] = 0.0;
    switch (p->friction) {
    case FRICTION_LUGRE: {
        const double g = stribeck(p, v);
        dz[0] = g > 0.0 ? v - p->lugre_stiffness * fabs(v) * z[0] / g : 0.0; /* no friction: the bristles stay relaxed */
        friction = p->lugre_stiffness * z[0] + p->lugre_damping * dz[0] + p->viscous * v;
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
    out->friction_force = friction;
    out->stop_force = stop;
    /* F_P - P_atm A_rod (eqs. 3-4) against friction */
    out->force = p_a * out->area_a - p_b * out->area_b - p->p_atm * out->area_rod - friction;
}
