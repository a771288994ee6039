/* Line FMU: the line component with its two ports as FMU inputs and outputs. */
#include "model.h"

int model_configure(ModelInstance *inst) {
    const LineParams p = LINE_PARAMS_FROM(&inst->v, line);
    if (line_check(&p, inst->message, sizeof inst->message)) return 1;
    inst->nx = line_state_count(&p);
    return 0;
}

void model_initial_state(ModelInstance *inst, double *x, double *nominal) {
    const LineParams p = LINE_PARAMS_FROM(&inst->v, line);
    line_initial_state(&p, inst->v.p_initial, x);
    line_state_nominals(&p, fmax(inst->v.p_initial, 1e5), nominal);
}

/* Air entering at either port is at T_air (the valve's supply; the component at port b is taken at the wall
 * temperature, as the chamber FMU's isothermal default; the actuator passes its chambers' temperatures). */
static int port_inputs(ModelInstance *inst, LinePortInputs *in) {
    const Variables *v = &inst->v;
    if (!(v->port_b_p > 0.0)) {
        snprintf(inst->message, sizeof inst->message, "port_b.p = %g Pa must be > 0", v->port_b_p);
        return 1;
    }
    *in = (LinePortInputs){.m_flow_a = v->port_a_m_flow, .T_a = v->T_air, .p_b = v->port_b_p, .T_b = v->T_air};
    return 0;
}

int model_derivatives(ModelInstance *inst, double t, const double *x, double *dx) {
    (void)t;
    Variables *v = &inst->v;
    const LineParams p = LINE_PARAMS_FROM(v, line);
    LinePortInputs in;
    LinePortOutputs out;
    if (port_inputs(inst, &in) || line_derivatives(&p, x, &in, dx, &out, inst->message, sizeof inst->message))
        return 1;
    v->port_a_p = out.p_a;
    v->port_b_m_flow = out.m_flow_b;
    v->port_b_T_out = out.T_b;
    v->air_mass = line_mass(&p, x);
    v->air_internal_energy = line_internal_energy(&p, x);
    v->wall_heat_flow = line_wall_heat_flow(&p, x);
    return 0;
}

int model_stiff_freeze(ModelInstance *inst, double t, const double *x) {
    (void)t;
    const LineParams p = LINE_PARAMS_FROM(&inst->v, line);
    LinePortInputs in;
    if (port_inputs(inst, &in)) return 1;
    line_stiff_freeze(&p, x, &in, 0.0, inst->stiff_operator); /* port a takes an imposed flow */
    return 0;
}

void model_stiff_apply(ModelInstance *inst, const double *v, double *Lv) {
    const LineParams p = LINE_PARAMS_FROM(&inst->v, line);
    line_stiff_apply(&p, inst->stiff_operator, v, Lv);
}

int model_stiff_solve(ModelInstance *inst, double g, double *r) {
    const LineParams p = LINE_PARAMS_FROM(&inst->v, line);
    line_stiff_solve(&p, inst->stiff_operator, g, r);
    return 0;
}
