/* The parameters of each component, declared once and shared by every FMU that contains the component: the
 * component's own FMU and the assemblies. Every default names its source.
 *
 * Instances. A component list takes the instance prefix P, an identifier, as its third argument:
 *
 *     LINE_PARAMETERS(X, A, line)      line_length, line_diameter, ...       (the line FMU: today's names)
 *     LINE_PARAMETERS(X, A, line_a)    line_a_length, line_a_diameter, ...   (line A of the actuator)
 *
 * Each entry is written once as X(type, P##_suffix, #P "_suffix", ...): token pasting makes the Variables field
 * and the vr_ name (line_a_length, vr_line_a_length), stringizing makes the name in modelDescription.xml
 * ("line_a" "_length" is the string literal "line_a_length"). P must be a plain identifier passed directly (it is
 * used only with # and ##, so it is never macro-expanded). The *_PARAMS_FROM(v, P) helpers fill the component's
 * parameter struct (models/<component>.h) from the instance P of any Variables struct that holds it. The shared
 * environment (AIR_PARAMETERS, SUPPLY_PARAMETERS) and the solver settings have no prefix: one per FMU. */
#ifndef COMPONENTS_H
#define COMPONENTS_H

#include "chamber.h"
#include "cylinder.h"
#include "line.h"
#include "load.h"
#include "valve.h"
#include "valve_tables.h" /* generated from the CSV tables in models/valves */

/* Per-instance defaults. The default (start value) and the description of every entry of the instance lists below
 * pass through COMPONENT_DEFAULT and COMPONENT_SOURCE. An FMU whose instance P needs another default gives it one,
 * with its source, by defining before its MODEL_VARIABLES list is expanded
 *
 *     #define <P>_<suffix>_DEFAULT ~, value, "description with the source of the value"
 *
 * e.g. #define cylinder1_bore_DEFAULT ~, 0.025, "Piston diameter. Default: 25 mm, Herzig et al. (2018) Table 1".
 * Without it the list's own default and description hold. The shared lists take P = air (AIR_PARAMETERS) and
 * P = supply (SUPPLY_PARAMETERS): air_T_air_DEFAULT, supply_p_supply_DEFAULT. (The preprocessor's probe idiom:
 * only a defined <P>_<suffix>_DEFAULT expands to several arguments, which shifts the override into place.) */
#define COMPONENT_ARG2_(a, b, ...) b
#define COMPONENT_ARG3_(a, b, c, ...) c
#define COMPONENT_ARG2(...) COMPONENT_ARG2_(__VA_ARGS__)
#define COMPONENT_ARG3(...) COMPONENT_ARG3_(__VA_ARGS__)
#define COMPONENT_DEFAULT(P, suffix, value) COMPONENT_ARG2(P##_##suffix##_DEFAULT, value, ~)
#define COMPONENT_SOURCE(P, suffix, text) COMPONENT_ARG3(P##_##suffix##_DEFAULT, text, text, ~)

/* Ambient air, shared by every component of an FMU. */
#define AIR_PARAMETERS(X, A)                                                                                           \
    X(REAL, p_atm, "p_atm", parameter, fixed, "Pa", COMPONENT_DEFAULT(air, p_atm, 101325.0), 5e4, 1.2e5,               \
      COMPONENT_SOURCE(air, p_atm, "Atmospheric (exhaust) pressure, abs. Default: ISO 2533 standard atmosphere"))      \
    X(REAL, T_air, "T_air", parameter, fixed, "K", COMPONENT_DEFAULT(air, T_air, 293.15), 250.0, 350.0,                \
      COMPONENT_SOURCE(air, T_air, "Air temperature: supply, lines, chamber walls. Default: ISO 8778 reference "       \
        "temperature, a lab at 20 C"))                                                                                 \
    X(REAL, air_viscosity, "air_viscosity", parameter, fixed, "Pa.s", COMPONENT_DEFAULT(air, air_viscosity, 1.81e-5),  \
      1e-6, 1e-4,                                                                                                      \
      COMPONENT_SOURCE(air, air_viscosity, "Dynamic viscosity of air. Default: 1.81e-5 Pa s at 20 C (VDI Heat Atlas)"))

/* The compressed-air supply feeding the valves' P ports (one supply for every valve of an FMU). */
#define SUPPLY_PARAMETERS(X, A)                                                                                        \
    X(REAL, p_supply, "p_supply", parameter, fixed, "Pa", COMPONENT_DEFAULT(supply, p_supply, 6e5), 1.5e5, 2e6,        \
      COMPONENT_SOURCE(supply, p_supply, "Supply pressure at the valve's P port, abs. Default: estimated, a "          \
        "regulated 5 bar(g) lab supply; the paper does not state it"))

#define VALVE_PARAMETERS(X, A, P)                                                                                      \
    X(INTEGER, P##_preset, #P "_preset", parameter, fixed, "1", COMPONENT_DEFAULT(P, preset, 1), 0, 2,                 \
      COMPONENT_SOURCE(P, preset,                                                                                      \
        "Calibration table: 1 Enfield LH-05 (estimated, models/valves/enfield_lh05.csv), 2 Festo MPYE-5-M5-010-B "     \
        "(models/valves/festo_mpye5_m5_010b.csv), 0 the table given by " #P "_opening/" #P "_conductance/" #P          \
        "_critical_ratio"))                                                                                            \
    X(INTEGER, P##_table_points, #P "_table_points", parameter, fixed, "1",                                            \
      COMPONENT_DEFAULT(P, table_points, VALVE_ENFIELD_LH05_POINTS), 2, VALVE_TABLE_MAX,                               \
      COMPONENT_SOURCE(P, table_points, "Rows of the custom table used when " #P "_preset = 0"))                       \
    A(REAL, P##_opening, VALVE_TABLE_MAX, #P "_opening", parameter, fixed, "1",                                        \
      COMPONENT_DEFAULT(P, opening, VALVE_ENFIELD_LH05_OPENING), 0.0, 1.0,                                             \
      COMPONENT_SOURCE(P, opening,                                                                                     \
        "Custom table: edge opening s (|u| on the opening edges), from 0 to 1, increasing. Default: LH-05 table"))     \
    A(REAL, P##_conductance, VALVE_TABLE_MAX, #P "_conductance", parameter, fixed, "m3/(s.Pa)",                        \
      COMPONENT_DEFAULT(P, conductance, VALVE_ENFIELD_LH05_CONDUCTANCE), 0.0, 1e-6,                                    \
      COMPONENT_SOURCE(P, conductance,                                                                                 \
        "Custom table: ISO 6358 sonic conductance C(s) of one metering edge (row 1: null leakage). "                   \
        "Default: LH-05 table"))                                                                                       \
    A(REAL, P##_critical_ratio, VALVE_TABLE_MAX, #P "_critical_ratio", parameter, fixed, "1",                          \
      COMPONENT_DEFAULT(P, critical_ratio, VALVE_ENFIELD_LH05_CRITICAL_RATIO), 0.01, 0.95,                             \
      COMPONENT_SOURCE(P, critical_ratio,                                                                              \
        "Custom table: ISO 6358 critical pressure ratio b(s). Default: LH-05 table"))                                  \
    X(REAL, P##_laminar_ratio, #P "_laminar_ratio", parameter, fixed, "1",                                             \
      COMPONENT_DEFAULT(P, laminar_ratio, VALVE_LAMINAR_RATIO_DEFAULT), 0.9, 0.9999,                                   \
      COMPONENT_SOURCE(P, laminar_ratio,                                                                               \
        "Pressure ratio above which the flow is linear in the pressure drop. Default: 0.995, the low end of the range "\
        "0.995-0.999 used in practice (../shared/papers/ERRATA.md), which keeps the valve-side cells least stiff"))    \
    X(REAL, P##_bandwidth, #P "_bandwidth", parameter, fixed, "Hz", COMPONENT_DEFAULT(P, bandwidth, 0.0), 0.0, 1e4,    \
      COMPONENT_SOURCE(P, bandwidth,                                                                                   \
        "Spool first-order bandwidth; 0 = no spool dynamics. Default 0: neglected in the paper (Appendix A)"))

static inline void valve_table_from(ValveTable *t, int preset, int points, const double *opening,
                                    const double *conductance, const double *critical_ratio, double laminar_ratio) {
    const double *o = opening, *c = conductance, *b = critical_ratio;
    switch (preset) {
    case 1: points = VALVE_ENFIELD_LH05_POINTS, o = VALVE_ENFIELD_LH05_OPENING, c = VALVE_ENFIELD_LH05_CONDUCTANCE,
            b = VALVE_ENFIELD_LH05_CRITICAL_RATIO; break;
    case 2: points = VALVE_FESTO_MPYE5_M5_010B_POINTS, o = VALVE_FESTO_MPYE5_M5_010B_OPENING,
            c = VALVE_FESTO_MPYE5_M5_010B_CONDUCTANCE, b = VALVE_FESTO_MPYE5_M5_010B_CRITICAL_RATIO; break;
    default: break;
    }
    t->points = points;
    for (int i = 0; i < VALVE_TABLE_MAX; i++) {
        t->opening[i] = o[i];
        t->conductance[i] = c[i];
        t->critical_ratio[i] = b[i];
    }
    t->laminar_ratio = laminar_ratio;
}
#define VALVE_TABLE_FROM(t, v, P)                                                                                       \
    valve_table_from((t), (v)->P##_preset, (v)->P##_table_points, (v)->P##_opening, (v)->P##_conductance,              \
                     (v)->P##_critical_ratio, (v)->P##_laminar_ratio)

#define LINE_PARAMETERS(X, A, P)                                                                                          \
    X(REAL, P##_length, #P "_length", parameter, fixed, "m", 10.0, 0.01, 100.0,                                          \
      "Length of each transmission line. Default: the 10 m setup of Turkseven & Ueda (2017)")                           \
    X(REAL, P##_diameter, #P "_diameter", parameter, fixed, "m", 0.004, 1e-4, 0.05,                                      \
      "Inner diameter of the lines. Default: 4 mm, Turkseven & Ueda (2017) section VI.A")                               \
    X(INTEGER, P##_segments, #P "_segments", parameter, fixed, "1", 24, 1, LINE_MAX_SEGMENTS,                            \
      "Pressure nodes (and flow faces) per line, vertex-centred: node 0 at the inlet. Default: 24, the smallest N "      \
      "tried that meets every Bergh-Tijdeman target on the 360 cases of python -m cosim freqresp --grid (20: 358, "    \
      "README)")                                                                                                         \
    X(INTEGER, P##_model, #P "_model", parameter, fixed, "1", 1, 0, 1,                                                   \
      "Line physics: 1 unsteady (frequency-dependent) wall friction, Zielke / Vardy-Brown, and wall heat transfer "      \
      "(default: matches Bergh-Tijdeman within a few %), 0 steady friction and isothermal air (the model before "       \
      "issue 6: far less damped line modes)")                                                                            \
    X(INTEGER, P##_friction, #P "_friction", parameter, fixed, "1", 0, 0, 2,                                             \
      "Steady wall friction law: 0 Hagen-Poiseuille / Blasius blended over Re 2300-4000, 1 Turkseven & Ueda eq. (16) "   \
      "(laminar + turbulent added), 2 laminar only. With " #P "_model = 1 the unsteady part follows Vardy-Brown in the " \
      "turbulent range of laws 0 and 1")

#define LINE_PARAMS_FROM(v, P)                                                                                          \
    ((LineParams){.length = (v)->P##_length, .diameter = (v)->P##_diameter, .temperature = (v)->T_air,                \
                  .viscosity = (v)->air_viscosity, .segments = (v)->P##_segments, .friction = (v)->P##_friction,        \
                  .model = (v)->P##_model})

#define CHAMBER_PARAMETERS(X, A, P)                                                                                    \
    X(INTEGER, P##_heat_model, #P "_heat_model", parameter, fixed, "1", COMPONENT_DEFAULT(P, heat_model, 0), 0, 2,     \
      COMPONENT_SOURCE(P, heat_model,                                                                                  \
        "Chamber thermodynamics: 0 isothermal (Turkseven & Ueda), 1 polytropic (the energy equation with exponent n "  \
        "and no wall term: a closed chamber keeps p V^n and T V^(n-1) constant), 2 adiabatic with convective wall "    \
        "exchange (Herzig et al. 2018, eq. 11)"))                                                                      \
    X(REAL, P##_polytropic_exponent, #P "_polytropic_exponent", parameter, fixed, "1",                                 \
      COMPONENT_DEFAULT(P, polytropic_exponent, 1.2), 1.0, 1.4,                                                        \
      COMPONENT_SOURCE(P, polytropic_exponent, "Polytropic exponent for " #P                                           \
        "_heat_model = 1. Default: 1.2, the value that matches Herzig et al.'s initial "                               \
        "stiffnesses (../shared/papers/ERRATA.md)"))                                                                   \
    X(REAL, P##_heat_conductance, #P "_heat_conductance", parameter, fixed, "W/K",                                     \
      COMPONENT_DEFAULT(P, heat_conductance, 0.15), 0.0, 100.0,                                                        \
      COMPONENT_SOURCE(P, heat_conductance, "Wall heat conductance h*S for " #P                                        \
        "_heat_model = 2. Default: estimated, h = 20 W/(m2 K) natural convection "                                     \
        "over the 0.0075 m2 inner surface of a 24 mm x 80 mm chamber"))

#define CHAMBER_PARAMS_FROM(v, P)                                                                                       \
    ((ChamberParams){.heat = (v)->P##_heat_model, .polytropic_exponent = (v)->P##_polytropic_exponent,                  \
                     .heat_conductance = (v)->P##_heat_conductance, .wall_temperature = (v)->T_air})

#define CYLINDER_PARAMETERS(X, A, P)                                                                                   \
    X(REAL, P##_bore, #P "_bore", parameter, fixed, "m", COMPONENT_DEFAULT(P, bore, 0.024), 1e-3, 0.5,                 \
      COMPONENT_SOURCE(P, bore, "Piston diameter. Default: 24 mm, Airpel E24DU (Turkseven & Ueda section VI.A)"))      \
    X(REAL, P##_rod_diameter, #P "_rod_diameter", parameter, fixed, "m",                                               \
      COMPONENT_DEFAULT(P, rod_diameter, 0.00635), 0.0, 0.49,                                                          \
      COMPONENT_SOURCE(P, rod_diameter,                                                                                \
        "Rod diameter. Default: estimated, the 1/4-inch rod of Airpel's 24 mm cylinders (not given in the paper)"))    \
    X(REAL, P##_stroke, #P "_stroke", parameter, fixed, "m", COMPONENT_DEFAULT(P, stroke, 0.16), 1e-3, 2.0,            \
      COMPONENT_SOURCE(P, stroke,                                                                                      \
        "Stroke. Default: estimated, < 4 cm was about a quarter of the stroke (../shared/papers/ERRATA.md)"))          \
    X(REAL, P##_dead_volume_a, #P "_dead_volume_a", parameter, fixed, "m3",                                            \
      COMPONENT_DEFAULT(P, dead_volume_a, 2e-6), 1e-9, 1e-2,                                                           \
      COMPONENT_SOURCE(P, dead_volume_a,                                                                               \
        "Volume of chamber A at x = 0, fitting included. Default: estimated, a 1/8-inch port fitting and end-cap recess"))\
    X(REAL, P##_dead_volume_b, #P "_dead_volume_b", parameter, fixed, "m3",                                            \
      COMPONENT_DEFAULT(P, dead_volume_b, 2e-6), 1e-9, 1e-2,                                                           \
      COMPONENT_SOURCE(P, dead_volume_b,                                                                               \
        "Volume of chamber B at x = stroke, fitting included. Default: estimated as for chamber A"))                   \
    X(REAL, P##_piston_mass, #P "_piston_mass", parameter, fixed, "kg",                                                \
      COMPONENT_DEFAULT(P, piston_mass, 0.08), 0.0, 100.0,                                                             \
      COMPONENT_SOURCE(P, piston_mass,                                                                                 \
        "Piston and rod mass. Default: estimated, graphite piston and a 0.2 m steel rod of 1/4 inch"))                 \
    X(INTEGER, P##_friction_model, #P "_friction_model", parameter, fixed, "1",                                        \
      COMPONENT_DEFAULT(P, friction_model, 0), 0, 2,                                                                   \
      COMPONENT_SOURCE(P, friction_model,                                                                              \
        "Piston friction: 0 viscous + smoothed Coulomb, 1 viscous + Stribeck, 2 LuGre (stick-slip)"))                  \
    X(REAL, P##_viscous, #P "_viscous", parameter, fixed, "N.s/m", COMPONENT_DEFAULT(P, viscous, 2.0), 0.0, 1e4,       \
      COMPONENT_SOURCE(P, viscous,                                                                                     \
        "Viscous friction. Default: estimated; the graphite piston has negligible friction (paper section III.B)"))    \
    X(REAL, P##_coulomb, #P "_coulomb", parameter, fixed, "N", COMPONENT_DEFAULT(P, coulomb, 0.2), 0.0, 1e4,           \
      COMPONENT_SOURCE(P, coulomb,                                                                                     \
        "Coulomb (sliding) friction. Default: estimated, negligible for a graphite piston"))                           \
    X(REAL, P##_stiction, #P "_stiction", parameter, fixed, "N", COMPONENT_DEFAULT(P, stiction, 0.3), 0.0, 1e4,        \
      COMPONENT_SOURCE(P, stiction,                                                                                    \
        "Breakaway friction of the Stribeck and LuGre models. Default: estimated, 1.5x Coulomb"))                      \
    X(REAL, P##_stribeck_velocity, #P "_stribeck_velocity", parameter, fixed, "m/s",                                   \
      COMPONENT_DEFAULT(P, stribeck_velocity, 0.005), 1e-6, 1.0,                                                       \
      COMPONENT_SOURCE(P, stribeck_velocity,                                                                           \
        "Stribeck velocity. Default: estimated, typical of pneumatic cylinders (a few mm/s)"))                         \
    X(REAL, P##_smoothing_velocity, #P "_smoothing_velocity", parameter, fixed, "m/s",                                 \
      COMPONENT_DEFAULT(P, smoothing_velocity, 1e-3), 1e-6, 1.0,                                                       \
      COMPONENT_SOURCE(P, smoothing_velocity,                                                                          \
        "Width of the tanh that smooths sign(v). Default: 1 mm/s, below the Stribeck velocity"))                       \
    X(REAL, P##_lugre_stiffness, #P "_lugre_stiffness", parameter, fixed, "N/m",                                       \
      COMPONENT_DEFAULT(P, lugre_stiffness, 1e4), 0.0, 1e8,                                                            \
      COMPONENT_SOURCE(P, lugre_stiffness,                                                                             \
        "LuGre bristle stiffness sigma0. Default: estimated, microslip of 20 um at the Coulomb force"))                \
    X(REAL, P##_lugre_damping, #P "_lugre_damping", parameter, fixed, "N.s/m",                                         \
      COMPONENT_DEFAULT(P, lugre_damping, 50.0), 0.0, 1e6,                                                             \
      COMPONENT_SOURCE(P, lugre_damping,                                                                               \
        "LuGre bristle damping sigma1. Default: estimated, near critical for the bristle-mass mode"))                  \
    X(REAL, P##_stop_stiffness, #P "_stop_stiffness", parameter, fixed, "N/m",                                         \
      COMPONENT_DEFAULT(P, stop_stiffness, 1e6), 0.0, 1e9,                                                             \
      COMPONENT_SOURCE(P, stop_stiffness,                                                                              \
        "End-stop contact stiffness. Default: estimated, keeps the overrun below 0.3 mm at full force"))               \
    X(REAL, P##_stop_damping, #P "_stop_damping", parameter, fixed, "N.s/m",                                           \
      COMPONENT_DEFAULT(P, stop_damping, 500.0), 0.0, 1e7,                                                             \
      COMPONENT_SOURCE(P, stop_damping,                                                                                \
        "End-stop contact damping (acts while in contact and moving in). Default: estimated"))

#define CYLINDER_PARAMS_FROM(v, P)                                                                                      \
    ((CylinderParams){.bore = (v)->P##_bore, .rod_diameter = (v)->P##_rod_diameter, .stroke = (v)->P##_stroke,         \
                      .dead_volume_a = (v)->P##_dead_volume_a, .dead_volume_b = (v)->P##_dead_volume_b,                 \
                      .piston_mass = (v)->P##_piston_mass, .friction = (v)->P##_friction_model,                         \
                      .viscous = (v)->P##_viscous, .coulomb = (v)->P##_coulomb, .stiction = (v)->P##_stiction,          \
                      .stribeck_velocity = (v)->P##_stribeck_velocity,                                                  \
                      .smoothing_velocity = (v)->P##_smoothing_velocity,                                                \
                      .lugre_stiffness = (v)->P##_lugre_stiffness, .lugre_damping = (v)->P##_lugre_damping,             \
                      .stop_stiffness = (v)->P##_stop_stiffness, .stop_damping = (v)->P##_stop_damping,                 \
                      .p_atm = (v)->p_atm})

/* The spring-mass-damper contact environment of Turkseven & Ueda's rig, moving rigidly with a cylinder's rod. */
#define LOAD_PARAMETERS(X, A, P)                                                                                          \
    X(REAL, P##_stiffness, #P "_stiffness", parameter, fixed, "N/m", 1000.0, 0.0, 1e7,                                   \
      "Environment spring; its force is the load-cell force. Default: estimated so that +-30 N needs +-3 cm, the "      \
      "paper's < 4 cm displacement")                                                                                     \
    X(REAL, P##_mass, #P "_mass", parameter, fixed, "kg", 0.5, 0.0, 1000.0,                                              \
      "Environment mass moving with the rod. Default: estimated, a slider carriage")                                    \
    X(REAL, P##_damping, #P "_damping", parameter, fixed, "N.s/m", 10.0, 0.0, 1e5,                                       \
      "Environment damping. Default: estimated, 'only the contact friction of the sliders' (paper section VI.A)")        \
    X(REAL, P##_rest_position, #P "_rest_position", parameter, fixed, "m", 0.08, 0.0, 2.0,                               \
      "Piston position at which the environment spring is relaxed. Default: mid-stroke")

#define LOAD_PARAMS_FROM(v, P)                                                                                          \
    ((LoadParams){.stiffness = (v)->P##_stiffness, .mass = (v)->P##_mass, .damping = (v)->P##_damping,                  \
                  .rest_position = (v)->P##_rest_position})

#define SOLVER_PARAMETERS(X, A)                                                                                           \
    X(REAL, solver_tolerance, "solver_tolerance", parameter, fixed, "1", 1e-6, 1e-12, 1e-2,                              \
      "Relative error tolerance of the embedded Dormand-Prince 5(4) solver (co-simulation; the importer's "             \
      "SetupExperiment tolerance overrides it). Default: 1e-6, within 1 % of span of a 1e-9 reference; 1e-8 for 1e-4 "    \
      "(tests/test_assembly.py)")

#endif
