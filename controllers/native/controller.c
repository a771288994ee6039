/* The generic entry points and the plant data (controller.h). */
#include "controller.h"

#include <math.h>
#include <string.h>

#include "air.h"

#define PI 3.14159265358979323846

extern const CtrlClass CTRL_SMC, CTRL_MSS;
static const CtrlClass *const CLASSES[] = {&CTRL_SMC, &CTRL_MSS};

const CtrlClass *ctrl_find(const char *kind) {
    for (size_t i = 0; i < sizeof CLASSES / sizeof CLASSES[0]; i++)
        if (strcmp(CLASSES[i]->kind, kind) == 0) return CLASSES[i];
    return NULL;
}

size_t ctrl_size(const CtrlClass *cls) { return cls->size; }
const char *ctrl_class_description(const CtrlClass *cls) { return cls->description; }

int ctrl_count(const CtrlClass *c, int which) {
    switch (which) {
    case 0: return c->n_inputs;
    case 1: return c->n_outputs;
    case 2: return c->n_parameters;
    case 3: return c->n_variables;
    default: return 0;
    }
}

static const CtrlPort *port(const CtrlClass *c, int which, int i) {
    if (which == 0 && i >= 0 && i < c->n_inputs) return &c->inputs[i];
    if (which == 1 && i >= 0 && i < c->n_outputs) return &c->outputs[i];
    return NULL;
}

static const CtrlField *field(const CtrlClass *c, int which, int i) {
    if (which == 2 && i >= 0 && i < c->n_parameters) return &c->parameters[i];
    if (which == 3 && i >= 0 && i < c->n_variables) return &c->variables[i];
    return NULL;
}

const char *ctrl_name(const CtrlClass *c, int which, int i) {
    const CtrlPort *p = port(c, which, i);
    const CtrlField *f = field(c, which, i);
    return p ? p->name : f ? f->name : NULL;
}

const char *ctrl_unit(const CtrlClass *c, int which, int i) {
    const CtrlPort *p = port(c, which, i);
    const CtrlField *f = field(c, which, i);
    return p ? p->unit : f ? f->unit : NULL;
}

const char *ctrl_description(const CtrlClass *c, int which, int i) {
    const CtrlPort *p = port(c, which, i);
    const CtrlField *f = field(c, which, i);
    return p ? p->description : f ? f->description : NULL;
}

void ctrl_range(const CtrlClass *c, int i, double *lo, double *hi, int *flags) {
    const CtrlField *f = field(c, 2, i);
    *lo = f ? f->lo : NAN;
    *hi = f ? f->hi : NAN;
    *flags = f ? f->flags : 0;
}

void ctrl_init(const CtrlClass *c, void *self) { memset(self, 0, c->size); }

static CtrlPlant *plant_of(const CtrlClass *c, void *self) { return (CtrlPlant *)((char *)self + c->plant_offset); }

static double *find_field(const CtrlField *fields, int n, const char *name, void *self) {
    for (int i = 0; i < n; i++)
        if (strcmp(fields[i].name, name) == 0) return (double *)((char *)self + fields[i].offset);
    return NULL;
}

static double *sample_time(const CtrlClass *c, void *self, const char *name) {
    return strcmp(name, "sample_time") == 0 ? (double *)((char *)self + c->sample_time_offset) : NULL;
}

int ctrl_set(const CtrlClass *c, void *self, const char *name, double value) {
    double *slot = find_field(c->parameters, c->n_parameters, name, self);
    if (!slot) slot = sample_time(c, self, name);
    if (slot) {
        *slot = value;
        return 0;
    }
    return ctrl_plant_set(plant_of(c, self), name, value);
}

int ctrl_get(const CtrlClass *c, const void *self, const char *name, double *value) {
    void *s = (void *)self;
    double *slot = find_field(c->parameters, c->n_parameters, name, s);
    if (!slot) slot = find_field(c->variables, c->n_variables, name, s);
    if (!slot) slot = sample_time(c, s, name);
    if (slot) {
        *value = *slot;
        return 0;
    }
    return ctrl_plant_get(plant_of(c, s), name, value);
}

void ctrl_set_table(const CtrlClass *c, void *self, const ValveTable *table) {
    ctrl_plant_set_table(plant_of(c, self), table);
}

int ctrl_prepare(const CtrlClass *c, void *self, char *message, size_t size) {
    ctrl_plant_prepare(plant_of(c, self));
    const int status = c->prepare(self, message, size);
    if (status == 0) c->reset(self);
    return status;
}

void ctrl_reset(const CtrlClass *c, void *self) { c->reset(self); }

void ctrl_step(const CtrlClass *c, void *self, const double *inputs, double *outputs) {
    c->step(self, inputs, outputs);
}

/* -- plant data ------------------------------------------------------------------------------------------------ */

#define PLANT_FIELD(name, member) {name, "", offsetof(CtrlPlant, member), 0, 0, 0, ""}
static const CtrlField PLANT_FIELDS[] = {
    PLANT_FIELD("line_a_length", line[0].length),
    PLANT_FIELD("line_b_length", line[1].length),
    PLANT_FIELD("line_a_diameter", line[0].diameter),
    PLANT_FIELD("line_b_diameter", line[1].diameter),
    PLANT_FIELD("p_supply", p_supply),
    PLANT_FIELD("p_atm", p_atm),
    PLANT_FIELD("T_air", T),
    PLANT_FIELD("air_viscosity", viscosity),
    PLANT_FIELD("cylinder_bore", cylinder.bore),
    PLANT_FIELD("cylinder_rod_diameter", cylinder.rod_diameter),
    PLANT_FIELD("cylinder_stroke", cylinder.stroke),
    PLANT_FIELD("cylinder_dead_volume_a", cylinder.dead_volume_a),
    PLANT_FIELD("cylinder_dead_volume_b", cylinder.dead_volume_b),
    PLANT_FIELD("moving_mass", mass),
    PLANT_FIELD("damping", damping),
    /* derived, read only by convention */
    PLANT_FIELD("RT", RT),
    PLANT_FIELD("area_a", area_a),
    PLANT_FIELD("area_b", area_b),
    PLANT_FIELD("area_rod", area_rod),
    PLANT_FIELD("line_a_area", line[0].area),
    PLANT_FIELD("line_b_area", line[1].area),
    PLANT_FIELD("line_a_volume", line[0].volume),
    PLANT_FIELD("line_b_volume", line[1].volume),
};
#define N_PLANT_FIELDS ((int)(sizeof PLANT_FIELDS / sizeof PLANT_FIELDS[0]))

size_t ctrl_plant_size(void) { return sizeof(CtrlPlant); }

int ctrl_plant_set(CtrlPlant *p, const char *name, double value) {
    double *slot = find_field(PLANT_FIELDS, N_PLANT_FIELDS, name, p);
    if (!slot) return 1;
    *slot = value;
    return 0;
}

int ctrl_plant_get(const CtrlPlant *p, const char *name, double *value) {
    double *slot = find_field(PLANT_FIELDS, N_PLANT_FIELDS, name, (void *)p);
    if (!slot) return 1;
    *value = *slot;
    return 0;
}

void ctrl_plant_set_table(CtrlPlant *p, const ValveTable *table) { p->table = *table; }

void ctrl_plant_prepare(CtrlPlant *p) {
    CylinderOutputs out;
    char message[160];
    cylinder_geometry(&p->cylinder, 0.0, 0.0, &out, message, sizeof message);
    p->area_a = out.area_a;
    p->area_b = out.area_b;
    p->area_rod = out.area_rod;
    p->RT = AIR_GAS_CONSTANT * p->T;
    for (int i = 0; i < 2; i++) {
        CtrlLine *l = &p->line[i];
        l->area = 0.25 * PI * l->diameter * l->diameter;
        l->volume = l->area * l->length;
    }
}

void ctrl_plant_volumes(const CtrlPlant *p, double x, double *volume_a, double *volume_b) {
    CylinderOutputs out;
    char message[160]; /* within the stroke both volumes are at least the dead volumes: no error to report */
    cylinder_geometry(&p->cylinder, fmin(fmax(x, 0.0), p->cylinder.stroke), 0.0, &out, message, sizeof message);
    *volume_a = out.volume_a;
    *volume_b = out.volume_b;
}
