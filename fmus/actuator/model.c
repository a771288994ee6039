/* The assembled actuator: components chained valve -> line -> chamber <-> cylinder -> load, one state vector.
 * Packed state layout for N_a, N_b segments:
 *   [line A (n_a) | line B (n_b) | chamber A (2) | chamber B (2) | load s, v (2) + cylinder z (1) | spool (1)],
 * n the line's state count (line.h). The stiff part (model_stiff_*) is the two lines' friction and thermal blocks. */
#include "model.h"

typedef struct {
    ValveTable valve;
    LineParams line_a, line_b;
    ChamberParams chamber_a, chamber_b;
    CylinderParams cylinder;
    LoadParams env;
    size_t x_line_a, x_line_b, x_chamber_a, x_chamber_b, x_cylinder, x_spool; /* offsets in the state vector */
} Assembly;

static Assembly assembly_of(const Variables *v) {
    Assembly a;
    VALVE_TABLE_FROM(&a.valve, v, valve);
    a.line_a = LINE_PARAMS_FROM(v, line_a);
    a.line_b = LINE_PARAMS_FROM(v, line_b);
    a.chamber_a = CHAMBER_PARAMS_FROM(v, chamber_a);
    a.chamber_b = CHAMBER_PARAMS_FROM(v, chamber_b);
    a.cylinder = CYLINDER_PARAMS_FROM(v, cylinder);
    a.env = LOAD_PARAMS_FROM(v, env);
    a.x_line_a = 0;
    a.x_line_b = a.x_line_a + line_state_count(&a.line_a);
    a.x_chamber_a = a.x_line_b + line_state_count(&a.line_b);
    a.x_chamber_b = a.x_chamber_a + CHAMBER_STATES;
    a.x_cylinder = a.x_chamber_b + CHAMBER_STATES;
    a.x_spool = a.x_cylinder + CYLINDER_LOAD_STATES;
    return a;
}

int model_configure(ModelInstance *inst) {
    const Variables *v = &inst->v;
    Assembly a = assembly_of(v);
    char *msg = inst->message;
    const size_t size = sizeof inst->message;
    if (valve_check(&a.valve, "valve", msg, size) || line_check(&a.line_a, msg, size) ||
        line_check(&a.line_b, msg, size) || chamber_check(&a.chamber_a, "chamber_a", msg, size) ||
        chamber_check(&a.chamber_b, "chamber_b", msg, size) ||
        cylinder_load_check(&a.cylinder, "cylinder", &a.env, "env", v->x_initial, "x_initial", msg, size))
        return 1;
    if (!(v->p_supply > v->p_atm)) {
        snprintf(msg, size, "p_supply = %g Pa must be greater than p_atm = %g Pa", v->p_supply, v->p_atm);
        return 1;
    }
    inst->nx = a.x_spool + VALVE_SPOOL_STATES;
    return 0;
}

void model_initial_state(ModelInstance *inst, double *x, double *nominal) {
    const Variables *v = &inst->v;
    Assembly a = assembly_of(v);
    line_initial_state(&a.line_a, v->p_initial_a, x + a.x_line_a);
    line_initial_state(&a.line_b, v->p_initial_b, x + a.x_line_b);
    line_state_nominals(&a.line_a, v->p_supply, nominal + a.x_line_a);
    line_state_nominals(&a.line_b, v->p_supply, nominal + a.x_line_b);
    chamber_initial_state(v->p_initial_a, v->T_air, v->p_supply, x + a.x_chamber_a, nominal + a.x_chamber_a);
    chamber_initial_state(v->p_initial_b, v->T_air, v->p_supply, x + a.x_chamber_b, nominal + a.x_chamber_b);
    cylinder_load_initial_state(&a.cylinder, v->x_initial, x + a.x_cylinder, nominal + a.x_cylinder);
    valve_spool_initial_state(v->u, x + a.x_spool, nominal + a.x_spool);
}

int model_derivatives(ModelInstance *inst, double t, const double *x, double *dx) {
    (void)t;
    Variables *v = &inst->v;
    const Assembly a = assembly_of(v);
    char *msg = inst->message;
    const size_t size = sizeof inst->message;
    const double *cha = x + a.x_chamber_a, *chb = x + a.x_chamber_b;

    /* the mechanism first: the chamber volumes come from the piston position */
    CylinderOutputs cyl;
    if (cylinder_load_derivatives(&a.cylinder, &a.env, x + a.x_cylinder, cha[0], chb[0], dx + a.x_cylinder, &cyl,
                                  &v->F_load, msg, size) ||
        chamber_check_state(cha, cyl.volume_a, "chamber_a", msg, size) ||
        chamber_check_state(chb, cyl.volume_b, "chamber_b", msg, size))
        return 1;

    /* valve: port pressures are the lines' inlet nodes (x = 0) */
    double m_valve_a, m_valve_b;
    const double p_valve_a = line_inlet_pressure(&a.line_a, x + a.x_line_a);
    const double p_valve_b = line_inlet_pressure(&a.line_b, x + a.x_line_b);
    if (!(p_valve_a > 0.0 && p_valve_b > 0.0)) {
        snprintf(msg, size, "line pressure not positive at the valve (p_a = %g Pa, p_b = %g Pa)", p_valve_a, p_valve_b);
        return 1;
    }
    const double opening = valve_spool(v->valve_bandwidth, v->u, x + a.x_spool, dx + a.x_spool);
    /* the valve sees T_air on every side, as the valve FMU does (it has no temperature inputs): the lines' inlet
     * air differs from it by a few K at most (sqrt(T0/T) in the flow: < 1 %) */
    valve_port_flows(&a.valve, opening, v->p_supply, v->p_atm, p_valve_a, p_valve_b, v->T_air, v->T_air, v->T_air,
                     &m_valve_a, &m_valve_b);
    LinePortOutputs out_a, out_b;
    const LinePortInputs in_a = {.m_flow_a = m_valve_a, .T_a = v->T_air, .p_b = cha[0], .T_b = cha[1]};
    const LinePortInputs in_b = {.m_flow_a = m_valve_b, .T_a = v->T_air, .p_b = chb[0], .T_b = chb[1]};
    if (line_derivatives(&a.line_a, x + a.x_line_a, &in_a, dx + a.x_line_a, &out_a, msg, size) ||
        line_derivatives(&a.line_b, x + a.x_line_b, &in_b, dx + a.x_line_b, &out_b, msg, size))
        return 1;
    const double m_chamber_a = out_a.m_flow_b, m_chamber_b = out_b.m_flow_b;
    chamber_derivatives(&a.chamber_a, cha, m_chamber_a, out_a.T_b, cyl.volume_a, cyl.dvolume_a, dx + a.x_chamber_a);
    chamber_derivatives(&a.chamber_b, chb, m_chamber_b, out_b.T_b, cyl.volume_b, cyl.dvolume_b, dx + a.x_chamber_b);

    v->p_valve_a = p_valve_a;
    v->p_valve_b = p_valve_b;
    v->p_chamber_a = cha[0];
    v->p_chamber_b = chb[0];
    v->T_chamber_a = cha[1];
    v->T_chamber_b = chb[1];
    v->x_piston = x[a.x_cylinder];
    v->v_piston = x[a.x_cylinder + 1];
    v->mdot_valve_a = m_valve_a;
    v->mdot_valve_b = m_valve_b;
    v->mdot_chamber_a = m_chamber_a;
    v->mdot_chamber_b = m_chamber_b;
    v->air_mass = line_mass(&a.line_a, x + a.x_line_a) + line_mass(&a.line_b, x + a.x_line_b) +
                  chamber_mass(cha, cyl.volume_a) + chamber_mass(chb, cyl.volume_b);
    return 0;
}

/* -d m / d p of a valve port at its line's inlet pressure (central difference; the flows are continuous in p and
 * smooth but at the laminar/critical ratio switches): the lines' inlet coupling of the stiff operator. */
static void valve_conductances(const Variables *v, const Assembly *a, const double *x, double *G_a, double *G_b) {
    const double p_a = line_inlet_pressure(&a->line_a, x + a->x_line_a);
    const double p_b = line_inlet_pressure(&a->line_b, x + a->x_line_b);
    double unused;
    const double opening = valve_spool(v->valve_bandwidth, v->u, x + a->x_spool, &unused);
    const double dp_a = 1e-6 * p_a, dp_b = 1e-6 * p_b;
    double ma_plus, mb_plus, ma_minus, mb_minus;
    valve_port_flows(&a->valve, opening, v->p_supply, v->p_atm, p_a + dp_a, p_b + dp_b, v->T_air, v->T_air, v->T_air,
                     &ma_plus, &mb_plus);
    valve_port_flows(&a->valve, opening, v->p_supply, v->p_atm, p_a - dp_a, p_b - dp_b, v->T_air, v->T_air, v->T_air,
                     &ma_minus, &mb_minus);
    /* each port's flow depends on its own pressure only (4/3-way edges), so one perturbation serves both */
    *G_a = fmax(0.0, -(ma_plus - ma_minus) / (2.0 * dp_a));
    *G_b = fmax(0.0, -(mb_plus - mb_minus) / (2.0 * dp_b));
}

/* The stiff operator: line A's blocks, then line B's (line.h); zero on the chambers, cylinder and spool. */
int model_stiff_freeze(ModelInstance *inst, double t, const double *x) {
    (void)t;
    const Variables *v = &inst->v;
    const Assembly a = assembly_of(v);
    const double *cha = x + a.x_chamber_a, *chb = x + a.x_chamber_b;
    if (!(cha[0] > 0.0 && chb[0] > 0.0 && cha[1] > 0.0 && chb[1] > 0.0)) {
        snprintf(inst->message, sizeof inst->message, "chamber state not physical: p_a = %g Pa, p_b = %g Pa, "
                 "T_a = %g K, T_b = %g K", cha[0], chb[0], cha[1], chb[1]);
        return 1;
    }
    double G_a, G_b;
    valve_conductances(v, &a, x, &G_a, &G_b);
    /* the valve flow itself does not enter the frozen blocks */
    const LinePortInputs in_a = {.m_flow_a = 0.0, .T_a = v->T_air, .p_b = cha[0], .T_b = cha[1]};
    const LinePortInputs in_b = {.m_flow_a = 0.0, .T_a = v->T_air, .p_b = chb[0], .T_b = chb[1]};
    line_stiff_freeze(&a.line_a, x + a.x_line_a, &in_a, G_a, inst->stiff_operator);
    line_stiff_freeze(&a.line_b, x + a.x_line_b, &in_b, G_b, inst->stiff_operator + line_stiff_size(&a.line_a));
    return 0;
}

void model_stiff_apply(ModelInstance *inst, const double *vec, double *Lv) {
    const Assembly a = assembly_of(&inst->v);
    line_stiff_apply(&a.line_a, inst->stiff_operator, vec + a.x_line_a, Lv + a.x_line_a);
    line_stiff_apply(&a.line_b, inst->stiff_operator + line_stiff_size(&a.line_a), vec + a.x_line_b, Lv + a.x_line_b);
    for (size_t i = a.x_chamber_a; i < inst->nx; i++) Lv[i] = 0.0;
}

int model_stiff_solve(ModelInstance *inst, double g, double *r) {
    const Assembly a = assembly_of(&inst->v);
    line_stiff_solve(&a.line_a, inst->stiff_operator, g, r + a.x_line_a);
    line_stiff_solve(&a.line_b, inst->stiff_operator + line_stiff_size(&a.line_a), g, r + a.x_line_b);
    return 0;
}
