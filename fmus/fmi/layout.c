/* Writes layout.json: the size and field offsets of the model structs that Python uses through ctypes, and the
 * constants of the model headers that Python needs, so that neither is mirrored by hand (cosim/cstructs.py reads
 * it; controllers/clib.py builds its ctypes Structures from it). Built and run by the Makefile with the same
 * compiler and headers as libpneumatic.so. C11 (_Generic). Usage: layout > fmus/build/layout.json
 *
 * A field missing from a list below leaves a gap or a short struct, which cstructs.py refuses; a field listed
 * that the struct does not have stops the build. */
#include <stddef.h>
#include <stdio.h>

#include "air.h"
#include "chamber.h"
#include "cylinder.h"
#include "linkage2dof.h"
#include "load.h"
#include "valve.h"

/* an array member decays to a pointer in _Generic: its element type and count come from it */
#define TYPE_NAME(e) _Generic((e), int: "int", double: "double", int *: "int", double *: "double")
#define ELEMENT_SIZE(e) _Generic((e), int: sizeof(int), double: sizeof(double), int *: sizeof(int), double *: sizeof(double))
#define MEMBER(S, f) (((S *)0)->f)
#define FIELD(S, f) {#f, TYPE_NAME(MEMBER(S, f)), offsetof(S, f), sizeof MEMBER(S, f) / ELEMENT_SIZE(MEMBER(S, f))},

typedef struct {
    const char *name, *type;
    size_t offset, count;
} Field;

static const Field valve_table[] = {FIELD(ValveTable, points) FIELD(ValveTable, opening)
    FIELD(ValveTable, conductance) FIELD(ValveTable, critical_ratio) FIELD(ValveTable, laminar_ratio)};
static const Field chamber_params[] = {FIELD(ChamberParams, heat) FIELD(ChamberParams, polytropic_exponent)
    FIELD(ChamberParams, heat_conductance) FIELD(ChamberParams, wall_temperature)};
static const Field cylinder_params[] = {FIELD(CylinderParams, bore) FIELD(CylinderParams, rod_diameter)
    FIELD(CylinderParams, stroke) FIELD(CylinderParams, dead_volume_a) FIELD(CylinderParams, dead_volume_b)
    FIELD(CylinderParams, piston_mass) FIELD(CylinderParams, friction) FIELD(CylinderParams, viscous)
    FIELD(CylinderParams, coulomb) FIELD(CylinderParams, stiction) FIELD(CylinderParams, stribeck_velocity)
    FIELD(CylinderParams, smoothing_velocity) FIELD(CylinderParams, lugre_stiffness)
    FIELD(CylinderParams, lugre_damping) FIELD(CylinderParams, stop_stiffness) FIELD(CylinderParams, stop_damping)
    FIELD(CylinderParams, p_atm)};
static const Field cylinder_outputs[] = {FIELD(CylinderOutputs, area_a) FIELD(CylinderOutputs, area_b)
    FIELD(CylinderOutputs, area_rod) FIELD(CylinderOutputs, volume_a) FIELD(CylinderOutputs, volume_b)
    FIELD(CylinderOutputs, dvolume_a) FIELD(CylinderOutputs, dvolume_b) FIELD(CylinderOutputs, friction_force)
    FIELD(CylinderOutputs, force) FIELD(CylinderOutputs, stop_force)};
static const Field linkage_params_fields[] = {FIELD(LinkageParams, d3) FIELD(LinkageParams, d6) FIELD(LinkageParams, gamma3)
    FIELD(LinkageParams, k1) FIELD(LinkageParams, k2) FIELD(LinkageParams, stroke1) FIELD(LinkageParams, stroke2)
    FIELD(LinkageParams, mass) FIELD(LinkageParams, rod_mass1) FIELD(LinkageParams, rod_mass2)
    FIELD(LinkageParams, gravity)};
static const Field linkage_pose_fields[] = {FIELD(LinkagePose, theta1) FIELD(LinkagePose, theta3) FIELD(LinkagePose, theta5)
    FIELD(LinkagePose, r2) FIELD(LinkagePose, r4) FIELD(LinkagePose, dtheta1) FIELD(LinkagePose, ddtheta1)
    FIELD(LinkagePose, xc) FIELD(LinkagePose, yc) FIELD(LinkagePose, jacobian)};
static const Field linkage_forces_fields[] = {FIELD(LinkageForces, inertia) FIELD(LinkageForces, coriolis)
    FIELD(LinkageForces, gravity) FIELD(LinkageForces, external)};
static const Field load_params[] = {FIELD(LoadParams, stiffness) FIELD(LoadParams, mass) FIELD(LoadParams, damping)
    FIELD(LoadParams, rest_position)};

#define STRUCT(S, fields) {#S, sizeof(S), fields, sizeof fields / sizeof fields[0]}
static const struct {
    const char *name;
    size_t size;
    const Field *fields;
    size_t n;
} structs[] = {STRUCT(ValveTable, valve_table), STRUCT(ChamberParams, chamber_params),
               STRUCT(CylinderParams, cylinder_params), STRUCT(CylinderOutputs, cylinder_outputs),
               STRUCT(LoadParams, load_params), STRUCT(LinkageParams, linkage_params_fields),
               STRUCT(LinkagePose, linkage_pose_fields), STRUCT(LinkageForces, linkage_forces_fields)};

#define CONSTANT(c) {#c, (double)(c)},
static const struct {
    const char *name;
    double value;
} constants[] = {CONSTANT(AIR_GAS_CONSTANT) CONSTANT(AIR_GAMMA) CONSTANT(ISO8778_DENSITY)
    CONSTANT(ISO8778_TEMPERATURE) CONSTANT(VALVE_TABLE_MAX) CONSTANT(VALVE_LAMINAR_RATIO_DEFAULT)
    CONSTANT(VALVE_CONDUCTANCE_UNIT) CONSTANT(CHAMBER_STATES) CONSTANT(CYLINDER_STATES) CONSTANT(LOAD_STATES)};

int main(void) {
    printf("{\n  \"generator\": \"fmus/fmi/layout.c\",\n  \"structs\": {");
    for (size_t i = 0; i < sizeof structs / sizeof structs[0]; i++) {
        printf("%s\n    \"%s\": {\"size\": %zu, \"fields\": [", i ? "," : "", structs[i].name, structs[i].size);
        for (size_t j = 0; j < structs[i].n; j++) {
            const Field *f = &structs[i].fields[j];
            printf("%s\n      {\"name\": \"%s\", \"type\": \"%s\", \"offset\": %zu, \"count\": %zu}", j ? "," : "",
                   f->name, f->type, f->offset, f->count);
        }
        printf("\n    ]}");
    }
    printf("\n  },\n  \"constants\": {");
    for (size_t i = 0; i < sizeof constants / sizeof constants[0]; i++)
        printf("%s\n    \"%s\": %.17g", i ? "," : "", constants[i].name, constants[i].value);
    printf("\n  }\n}\n");
    return 0;
}
