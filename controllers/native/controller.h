/* The interface every native force controller implements, and what the controllers know of the actuator.
 *
 * A controller is a plain struct (its parameters, its state) described by a CtrlClass: named ports, named
 * parameters with unit, range and description, and five functions. Python (controllers/native_lib.py) creates one
 * through this table alone, by name, so no struct layout is written twice. Units are SI throughout. */
#ifndef CTRL_CONTROLLER_H
#define CTRL_CONTROLLER_H

#include <stddef.h>

#include "cylinder.h"
#include "valve.h"

#define CTRL_API __attribute__((visibility("default")))

/* What a controller knows of the actuator: what a rig's engineer knows (geometry, supply, air, lines, the moving
 * mass and the damping ahead of the load cell). Set by name with ctrl_set, derived by ctrl_prepare. */
typedef struct {
    double length, diameter; /* m, one line (index 0: valve port A to chamber A, 1: B to B) */
    double area, volume;     /* m^2 cross-section, m^3 (derived) */
} CtrlLine;

typedef struct {
    CylinderParams cylinder; /* geometry only: bore, rod_diameter, stroke, dead_volume_a/b (models/cylinder.c) */
    ValveTable table;        /* the valve's calibration (models/valve.c), laminar_ratio included */
    CtrlLine line[2];
    double p_supply, p_atm;  /* Pa abs */
    double T;                /* K, air (isothermal) */
    double viscosity;        /* Pa s */
    double mass, damping;    /* kg and N s/m ahead of the load cell (eq. 4) */
    /* derived */
    double RT;                           /* J/kg */
    double area_a, area_b, area_rod;     /* m^2: A1, A2, A_p of the paper */
} CtrlPlant;

/* A named port (signal) of a controller. */
typedef struct {
    const char *name, *unit, *description;
} CtrlPort;

enum {
    CTRL_LO_OPEN = 1,   /* the range is (lo, hi] instead of [lo, hi] */
    CTRL_INTEGER = 2,   /* an integer (a choice or a count) */
    CTRL_NYQUIST = 4    /* hi is the Nyquist frequency 0.5 / sample_time (Hz) instead of `hi` */
};

/* A named double of a controller struct: a gain/option (range checked by the caller) or a recorded variable. */
typedef struct {
    const char *name, *unit;
    size_t offset;
    double lo, hi;
    int flags;
    const char *description;
} CtrlField;

typedef struct {
    const char *kind, *description;
    size_t size;
    const CtrlPort *inputs, *outputs;
    int n_inputs, n_outputs;
    const CtrlField *parameters, *variables;
    int n_parameters, n_variables;
    size_t plant_offset, sample_time_offset;      /* where its CtrlPlant and its sample time (s) are */
    int (*prepare)(void *self, char *message, size_t size); /* derive coefficients from parameters; 0: ok */
    void (*reset)(void *self);
    void (*step)(void *self, const double *inputs, double *outputs);
} CtrlClass;

/* The CtrlClass `symbol` of struct `Type` from the file's INPUTS, OUTPUTS, PARAMETERS, VARIABLES tables and its
 * prepare, reset and step functions; Type has members `plant` (CtrlPlant) and `sample_time` (s). */
#define CTRL_DEFINE_CLASS(symbol, Type, kind_, description_)                                                     \
    const CtrlClass symbol = {                                                                                 \
        .kind = kind_, .description = description_, .size = sizeof(Type), .inputs = INPUTS, .outputs = OUTPUTS, \
        .n_inputs = sizeof INPUTS / sizeof INPUTS[0], .n_outputs = sizeof OUTPUTS / sizeof OUTPUTS[0],          \
        .parameters = PARAMETERS, .variables = VARIABLES,                                                      \
        .n_parameters = sizeof PARAMETERS / sizeof PARAMETERS[0],                                              \
        .n_variables = sizeof VARIABLES / sizeof VARIABLES[0], .plant_offset = offsetof(Type, plant),          \
        .sample_time_offset = offsetof(Type, sample_time), .prepare = prepare, .reset = reset, .step = step}

/* The inputs of every actuator force controller, in this order. */
#define CTRL_ACTUATOR_INPUTS                                                          \
    {"F_ref", "N", "desired force F_D"},                                              \
    {"p_valve_a", "Pa", "measured pressure at valve port A, abs"},                    \
    {"p_valve_b", "Pa", "measured pressure at valve port B, abs"},                    \
    {"x_piston", "m", "measured piston position"},                                    \
    {"F_load", "N", "measured load-cell force F_E"},                                  \
    {"F_ref_preview", "N", "the reference preview_s ahead, F_ref(t + preview_s); read when preview_s > 0"}
enum { IN_F_REF, IN_P_VALVE_A, IN_P_VALVE_B, IN_X_PISTON, IN_F_LOAD, IN_F_REF_PREVIEW, CTRL_ACTUATOR_INPUT_COUNT };

/* -- the generic entry points (Python calls these) ---------------------------------------------------------- */

/* The class of controller `kind` ("smc", "mss"); NULL if there is none. */
CTRL_API const CtrlClass *ctrl_find(const char *kind);
CTRL_API size_t ctrl_size(const CtrlClass *cls);
/* which: 0 inputs, 1 outputs, 2 parameters, 3 variables. NULL past the end. */
CTRL_API int ctrl_count(const CtrlClass *cls, int which);
CTRL_API const char *ctrl_name(const CtrlClass *cls, int which, int i);
CTRL_API const char *ctrl_unit(const CtrlClass *cls, int which, int i);
CTRL_API const char *ctrl_description(const CtrlClass *cls, int which, int i);
/* Range of parameter i: lo, hi and flags (CTRL_LO_OPEN, CTRL_INTEGER, CTRL_NYQUIST). */
CTRL_API void ctrl_range(const CtrlClass *cls, int i, double *lo, double *hi, int *flags);
CTRL_API const char *ctrl_class_description(const CtrlClass *cls);
/* Zero the struct. */
CTRL_API void ctrl_init(const CtrlClass *cls, void *self);
/* Set a parameter, a plant quantity (see ctrl_plant_set) or "sample_time" by name: 0 ok, 1 unknown name. */
CTRL_API int ctrl_set(const CtrlClass *cls, void *self, const char *name, double value);
/* Read a parameter, a variable, a plant quantity or "sample_time" by name: 0 ok, 1 unknown name. */
CTRL_API int ctrl_get(const CtrlClass *cls, const void *self, const char *name, double *value);
CTRL_API void ctrl_set_table(const CtrlClass *cls, void *self, const ValveTable *table);
/* Derive what the step needs; on a problem write a message naming it and return nonzero. Then reset. */
CTRL_API int ctrl_prepare(const CtrlClass *cls, void *self, char *message, size_t size);
CTRL_API void ctrl_reset(const CtrlClass *cls, void *self);
CTRL_API void ctrl_step(const CtrlClass *cls, void *self, const double *inputs, double *outputs);

/* -- the plant data ----------------------------------------------------------------------------------------- */

/* Names: line_a_length, line_b_length, line_a_diameter, line_b_diameter (m), p_supply, p_atm (Pa), T_air (K),
 * air_viscosity (Pa s), cylinder_bore, cylinder_rod_diameter, cylinder_stroke (m), cylinder_dead_volume_a,
 * cylinder_dead_volume_b (m^3), moving_mass (kg), damping (N s/m). 0 ok, 1 unknown name. */
CTRL_API int ctrl_plant_set(CtrlPlant *plant, const char *name, double value);
CTRL_API int ctrl_plant_get(const CtrlPlant *plant, const char *name, double *value);
CTRL_API size_t ctrl_plant_size(void);
CTRL_API void ctrl_plant_set_table(CtrlPlant *plant, const ValveTable *table);
/* Areas, RT, line cross-sections and volumes from the set quantities. */
CTRL_API void ctrl_plant_prepare(CtrlPlant *plant);
/* Cylinder chamber volumes (m^3) at piston position x (m, clipped to the stroke): models/cylinder.c. */
CTRL_API void ctrl_plant_volumes(const CtrlPlant *plant, double x, double *volume_a, double *volume_b);

#endif
