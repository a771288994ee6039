/* The 2-DOF robot assembled from the components: four valves -> four chambers <-> two cylinders (areas, volumes,
 * friction, end stops) -> the linkage (kinematics, dynamics with the payload), one state vector.
 * State layout: [y1 y2 | v1 v2 | chambers p1 n1 p2 n2 (p, T each) | bristles z1 z2 | spools p1 n1 p2 n2] */
#include "model.h"

enum { CHAMBER_P1, CHAMBER_N1, CHAMBER_P2, CHAMBER_N2, CHAMBERS };
enum {
    X_Q = 0,
    X_V = 2,
    X_CHAMBER = 4,
    X_BRISTLE = X_CHAMBER + CHAMBERS * CHAMBER_STATES,
    X_SPOOL = X_BRISTLE + 2 * CYLINDER_STATES,
    X_END = X_SPOOL + CHAMBERS * VALVE_SPOOL_STATES
};

static const char *const chamber_names[CHAMBERS] = {"chamber_p1", "chamber_n1", "chamber_p2", "chamber_n2"};
static const char *const valve_names[CHAMBERS] = {"valve_p1", "valve_n1", "valve_p2", "valve_n2"};
static const char *const cylinder_names[2] = {"cylinder1", "cylinder2"};

typedef struct {
    LinkageParams linkage;
    CylinderParams cylinder[2];
    ChamberParams chamber[CHAMBERS];
    ValveTable valve[CHAMBERS];
    double bandwidth[CHAMBERS], u[CHAMBERS], p_initial[CHAMBERS];
} Robot;

static Robot robot_of(const Variables *v) {
    Robot r;
    r.cylinder[0] = CYLINDER_PARAMS_FROM(v, cylinder1);
    r.cylinder[1] = CYLINDER_PARAMS_FROM(v, cylinder2);
    r.linkage = (LinkageParams){.d3 = v->linkage_d3, .d6 = v->linkage_d6, .gamma3 = v->linkage_gamma3,
                                .k1 = v->linkage_k1, .k2 = v->linkage_k2, .stroke1 = v->cylinder1_stroke,
                                .stroke2 = v->cylinder2_stroke, .mass = v->payload_mass,
                                .rod_mass1 = v->cylinder1_piston_mass, .rod_mass2 = v->cylinder2_piston_mass,
                                .gravity = v->gravity};
    r.chamber[CHAMBER_P1] = CHAMBER_PARAMS_FROM(v, chamber_p1);
    r.chamber[CHAMBER_N1] = CHAMBER_PARAMS_FROM(v, chamber_n1);
    r.chamber[CHAMBER_P2] = CHAMBER_PARAMS_FROM(v, chamber_p2);
    r.chamber[CHAMBER_N2] = CHAMBER_PARAMS_FROM(v, chamber_n2);
    VALVE_TABLE_FROM(&r.valve[CHAMBER_P1], v, valve_p1);
    VALVE_TABLE_FROM(&r.valve[CHAMBER_N1], v, valve_n1);
    VALVE_TABLE_FROM(&r.valve[CHAMBER_P2], v, valve_p2);
    VALVE_TABLE_FROM(&r.valve[CHAMBER_N2], v, valve_n2);
    const double bandwidth[CHAMBERS] = {v->valve_p1_bandwidth, v->valve_n1_bandwidth, v->valve_p2_bandwidth,
                                        v->valve_n2_bandwidth};
    const double u[CHAMBERS] = {v->u_p1, v->u_n1, v->u_p2, v->u_n2};
    const double p0[CHAMBERS] = {v->p_initial_p1, v->p_initial_n1, v->p_initial_p2, v->p_initial_n2};
    for (int j = 0; j < CHAMBERS; j++) r.bandwidth[j] = bandwidth[j], r.u[j] = u[j], r.p_initial[j] = p0[j];
    return r;
}

int model_configure(ModelInstance *inst) {
    const Variables *v = &inst->v;
    Robot r = robot_of(v);
    char *msg = inst->message;
    const size_t size = sizeof inst->message;
    for (int j = 0; j < CHAMBERS; j++)
        if (valve_check(&r.valve[j], valve_names[j], msg, size) ||
            chamber_check(&r.chamber[j], chamber_names[j], msg, size))
            return 1;
    if (cylinder_check(&r.cylinder[0], cylinder_names[0], msg, size) ||
        cylinder_check(&r.cylinder[1], cylinder_names[1], msg, size) || linkage_check(&r.linkage, msg, size))
        return 1;
    if (!(v->p_supply > v->p_atm)) {
        snprintf(msg, size, "p_supply = %g Pa must be greater than p_atm = %g Pa", v->p_supply, v->p_atm);
        return 1;
    }
    double q[2];
    if (linkage_inverse(&r.linkage, v->x_c_initial, v->y_c_initial, q) || fabs(q[0]) > 0.5 * v->cylinder1_stroke ||
        fabs(q[1]) > 0.5 * v->cylinder2_stroke) {
        snprintf(msg, size, "(x_c_initial, y_c_initial) = (%g, %g) m is outside the workspace: the strokes reach "
                 "|y1| <= %g m and |y2| <= %g m", v->x_c_initial, v->y_c_initial, 0.5 * v->cylinder1_stroke,
                 0.5 * v->cylinder2_stroke);
        return 1;
    }
    inst->nx = X_END;
    return 0;
}

void model_initial_state(ModelInstance *inst, double *x, double *nominal) {
    const Variables *v = &inst->v;
    Robot r = robot_of(v);
    linkage_inverse(&r.linkage, v->x_c_initial, v->y_c_initial, x + X_Q); /* reachable: checked in model_configure */
    for (int i = 0; i < 2; i++) {
        x[X_V + i] = 0.0;
        nominal[X_Q + i] = r.cylinder[i].stroke, nominal[X_V + i] = 0.1;
        cylinder_initial_state(x + X_BRISTLE + i, nominal + X_BRISTLE + i);
    }
    for (int j = 0; j < CHAMBERS; j++) {
        chamber_initial_state(r.p_initial[j], v->T_air, v->p_supply, x + X_CHAMBER + 2 * j, nominal + X_CHAMBER + 2 * j);
        valve_spool_initial_state(r.u[j], x + X_SPOOL + j, nominal + X_SPOOL + j);
    }
}

int model_derivatives(ModelInstance *inst, double t, const double *x, double *dx) {
    (void)t;
    Variables *v = &inst->v;
    const Robot r = robot_of(v);
    char *msg = inst->message;
    const size_t size = sizeof inst->message;
    double force[2], mdot[CHAMBERS], air = 0.0;

    LinkagePose pose;
    if (linkage_pose(&r.linkage, x + X_Q, &pose)) {
        snprintf(msg, size, "linkage outside its regular range at y1 = %g m, y2 = %g m", x[X_Q], x[X_Q + 1]);
        return 1;
    }
    for (int i = 0; i < 2; i++) {
        /* the cylinder's own coordinate runs from 0 (retracted) over the stroke: s = y + l/2 (eq. 10) */
        const double s = x[X_Q + i] + 0.5 * r.cylinder[i].stroke, vel = x[X_V + i];
        CylinderOutputs cyl;
        if (cylinder_geometry(&r.cylinder[i], s, vel, &cyl, msg, size)) return 1;
        const double V[2] = {cyl.volume_a, cyl.volume_b}, dV[2] = {cyl.dvolume_a, cyl.dvolume_b};
        for (int k = 0; k < 2; k++) { /* k = 0: chamber P (the cylinder's A), 1: N (B) */
            const int j = 2 * i + k;
            const double *c = x + X_CHAMBER + 2 * j;
            if (chamber_check_state(c, V[k], chamber_names[j], msg, size)) return 1;
            const double opening = valve_spool(r.bandwidth[j], r.u[j], x + X_SPOOL + j, dx + X_SPOOL + j);
            double vented; /* the valve's second working port is open to the atmosphere */
            valve_port_flows(&r.valve[j], opening, v->p_supply, v->p_atm, c[0], v->p_atm, v->T_air, c[1], v->T_air,
                             &mdot[j], &vented);
            chamber_derivatives(&r.chamber[j], c, mdot[j], v->T_air, V[k], dV[k], dx + X_CHAMBER + 2 * j);
            air += chamber_mass(c, V[k]);
        }
        cylinder_force(&r.cylinder[i], s, vel, x + X_BRISTLE + i, x[X_CHAMBER + 4 * i], x[X_CHAMBER + 4 * i + 2],
                       dx + X_BRISTLE + i, &cyl);
        force[i] = cyl.force + cyl.stop_force; /* eqs. 8-9: F_pneu - F_pext - F_f, and the end stops */
    }
    LinkageForces terms;
    linkage_forces(&r.linkage, &pose, x + X_V, v->F_ex, v->F_ey, &terms);
    dx[X_Q] = x[X_V], dx[X_Q + 1] = x[X_V + 1];
    linkage_accelerations(&terms, force, dx + X_V);

    double velocity[2];
    linkage_cartesian_velocity(&pose, x + X_V, velocity);
    v->y1 = x[X_Q], v->y2 = x[X_Q + 1], v->v1 = x[X_V], v->v2 = x[X_V + 1];
    v->x_c = pose.xc, v->y_c = pose.yc, v->vx_c = velocity[0], v->vy_c = velocity[1];
    const double *c = x + X_CHAMBER;
    v->p_p1 = c[0], v->T_p1 = c[1], v->p_n1 = c[2], v->T_n1 = c[3];
    v->p_p2 = c[4], v->T_p2 = c[5], v->p_n2 = c[6], v->T_n2 = c[7];
    v->mdot_p1 = mdot[CHAMBER_P1], v->mdot_n1 = mdot[CHAMBER_N1];
    v->mdot_p2 = mdot[CHAMBER_P2], v->mdot_n2 = mdot[CHAMBER_N2];
    v->air_mass = air;
    return 0;
}
