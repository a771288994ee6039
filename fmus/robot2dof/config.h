/* The 2-DOF pneumatic robot of Herzig et al. (2018): two cylinders closing a planar linkage with a 2 kg payload at
 * the end effector, each of the four chambers fed by its own proportional valve. Instances of the component lists
 * (fmus/fmi/components.h) with the robot's own defaults; the interface is the contract fmus/contracts/robot2dof.csv.
 * Cylinder 1 is the vertical DSNU-25-200-PPV-A, cylinder 2 the horizontal DSNU-25-400-PPV-A-Q (Table 1); chamber P
 * is a cylinder's cap side (its chamber A), N its rod side (B). Every default the paper does not give is an
 * estimate with its reason. */
#ifndef CONFIG_H
#define CONFIG_H

#include "components.h"
#include "contract_robot2dof.h" /* generated from fmus/contracts/robot2dof.csv: the interface variables */
#include "linkage2dof.h"

#define MODEL_IDENTIFIER robot2dof
#define MODEL_DESCRIPTION                                                                                          \
    "2-DOF closed-chain pneumatic robot (Herzig et al. 2018): two double-acting cylinders on a planar linkage with " \
    "a point payload, four chambers with the energy equation and wall heat exchange, one proportional valve per "   \
    "chamber. Pressures absolute; gravity along -y."
/* linkage y1 y2 v1 v2, four chambers (p, T), the cylinders' LuGre bristles, four spools */
#define MODEL_STATES (4 + 4 * CHAMBER_STATES + 2 * CYLINDER_STATES + 4 * VALVE_SPOOL_STATES)
#define MODEL_CONTRACT "robot2dof"

/* --- the robot's defaults (components.h, "Per-instance defaults") --- */
#define air_p_atm_DEFAULT ~, 1e5, "Atmospheric (exhaust) pressure, abs. Default: Table 3"
#define air_T_air_DEFAULT ~, 298.0, "Temperature of the supply air and of the chamber walls (T_s, T_env of eq. 11). " \
    "Default: Table 3"
#define supply_p_supply_DEFAULT ~, 7e5, "Supply pressure of the four valves, abs. Default: estimated, ~7 bar abs " \
    "(../shared/papers/ERRATA.md): K_pneu1 = 6000 N/m of section 7.2 needs about 6 bar in one chamber"

#define ROBOT_VALVE_PRESET "Calibration table: 2 Festo MPYE-5-M5-010-B (models/valves/festo_mpye5_m5_010b.csv), 1 " \
    "Enfield LH-05, 0 the custom table. The valve feeds one chamber through one working port, the other is vented. " \
    "Default: 2, the robot's valves (section 2)"
#define ROBOT_VALVE_POINTS "Rows of the custom table used when the preset is 0. Default: the LH-05 table's"
#define valve_p1_preset_DEFAULT ~, 2, ROBOT_VALVE_PRESET
#define valve_n1_preset_DEFAULT ~, 2, ROBOT_VALVE_PRESET
#define valve_p2_preset_DEFAULT ~, 2, ROBOT_VALVE_PRESET
#define valve_n2_preset_DEFAULT ~, 2, ROBOT_VALVE_PRESET
#define valve_p1_table_points_DEFAULT ~, VALVE_ENFIELD_LH05_POINTS, ROBOT_VALVE_POINTS
#define valve_n1_table_points_DEFAULT ~, VALVE_ENFIELD_LH05_POINTS, ROBOT_VALVE_POINTS
#define valve_p2_table_points_DEFAULT ~, VALVE_ENFIELD_LH05_POINTS, ROBOT_VALVE_POINTS
#define valve_n2_table_points_DEFAULT ~, VALVE_ENFIELD_LH05_POINTS, ROBOT_VALVE_POINTS

#define ROBOT_HEAT_MODEL "Chamber thermodynamics: 2 the energy equation with wall exchange (eq. 11), 1 polytropic, 0 " \
    "isothermal. Default: 2, the paper's simulation model (section 3.3)"
#define ROBOT_HEAT_CONDUCTANCE(area) "Wall heat conductance h S_conv (eq. 11). Default: estimated, h = 20 W/(m2 K) " \
    "(natural convection; the paper gives neither h nor S_conv) over the " area " m2 inner surface at mid-stroke"
#define chamber_p1_heat_model_DEFAULT ~, 2, ROBOT_HEAT_MODEL
#define chamber_n1_heat_model_DEFAULT ~, 2, ROBOT_HEAT_MODEL
#define chamber_p2_heat_model_DEFAULT ~, 2, ROBOT_HEAT_MODEL
#define chamber_n2_heat_model_DEFAULT ~, 2, ROBOT_HEAT_MODEL
#define chamber_p1_heat_conductance_DEFAULT ~, 0.2, ROBOT_HEAT_CONDUCTANCE("0.01")
#define chamber_n1_heat_conductance_DEFAULT ~, 0.2, ROBOT_HEAT_CONDUCTANCE("0.01")
#define chamber_p2_heat_conductance_DEFAULT ~, 0.35, ROBOT_HEAT_CONDUCTANCE("0.0175")
#define chamber_n2_heat_conductance_DEFAULT ~, 0.35, ROBOT_HEAT_CONDUCTANCE("0.0175")

#define ROBOT_BORE "Piston diameter. Default: 25 mm, Table 1 (S_p = 4.91e-4 m2, Table 3)"
#define ROBOT_DEAD_VOLUME "Chamber volume at the end of the stroke, fittings included. Default: estimated, the end-cap " \
    "recess and cushioning of a DSNU-25 (about 2.5 cm3), an M5 fitting and 0.2 m of 2.5 mm tube to the valve (1 cm3)"
#define ROBOT_PISTON_MASS "Piston and rod mass, moving along the joint. Default: 0, the paper's model (only the " \
    "end-effector mass, section 3.2)"
#define ROBOT_FRICTION_MODEL "Piston friction: 0 viscous + smoothed Coulomb, 1 viscous + Stribeck, 2 LuGre (stick-slip). " \
    "Default: 0, the paper's model (eq. 9); section 8.1 saw stick-slip on the rig"
#define ROBOT_VISCOUS "Viscous friction F_v. Default: Table 3 (labels per ../shared/papers/ERRATA.md)"
#define ROBOT_COULOMB "Coulomb friction F_c. Default: Table 3 (labels per ../shared/papers/ERRATA.md)"
#define ROBOT_STICTION "Breakaway friction (Stribeck and LuGre models). Default: estimated, 1.5x Coulomb"
#define ROBOT_LUGRE_STIFFNESS "LuGre bristle stiffness sigma0. Default: estimated, microslip of 0.1 mm at the " \
    "15 N Coulomb force"
#define ROBOT_LUGRE_DAMPING "LuGre bristle damping sigma1. Default: estimated, near critical for sigma0 with the 2 kg payload"
#define cylinder1_bore_DEFAULT ~, 0.025, ROBOT_BORE
#define cylinder2_bore_DEFAULT ~, 0.025, ROBOT_BORE
#define cylinder1_rod_diameter_DEFAULT ~, 0.010, "Rod diameter. Default: 10 mm, Table 1 (S_n1 = 4.12e-4 m2, Table 3)"
#define cylinder2_rod_diameter_DEFAULT ~, 0.010155, "Rod diameter of the round rod of the same area. Default: the " \
    "9 mm x 9 mm square rod of Table 1 (S_n2 = 4.10e-4 m2, Table 3)"
#define cylinder1_stroke_DEFAULT ~, 0.2, "Stroke l1. Default: Table 1"
#define cylinder2_stroke_DEFAULT ~, 0.4, "Stroke l2. Default: Table 1"
#define cylinder1_dead_volume_a_DEFAULT ~, 4e-6, ROBOT_DEAD_VOLUME
#define cylinder1_dead_volume_b_DEFAULT ~, 4e-6, ROBOT_DEAD_VOLUME
#define cylinder2_dead_volume_a_DEFAULT ~, 4e-6, ROBOT_DEAD_VOLUME
#define cylinder2_dead_volume_b_DEFAULT ~, 4e-6, ROBOT_DEAD_VOLUME
#define cylinder1_piston_mass_DEFAULT ~, 0.0, ROBOT_PISTON_MASS
#define cylinder2_piston_mass_DEFAULT ~, 0.0, ROBOT_PISTON_MASS
#define cylinder1_friction_model_DEFAULT ~, 0, ROBOT_FRICTION_MODEL
#define cylinder2_friction_model_DEFAULT ~, 0, ROBOT_FRICTION_MODEL
#define ROBOT_SMOOTHING "Width of the tanh that smooths sign(v) of the Coulomb term. Default: 5 mm/s, a regularization " \
    "of eq. 9's sgn: its slope F_c/v_s = 3 kN.s/m stays within one explicit solver step per ms (1 mm/s took five, " \
    "18 % of the closed loop's instructions); the closed-loop stiffness does not depend on it (tests)"
#define cylinder1_smoothing_velocity_DEFAULT ~, 5e-3, ROBOT_SMOOTHING
#define cylinder2_smoothing_velocity_DEFAULT ~, 5e-3, ROBOT_SMOOTHING
#define cylinder1_viscous_DEFAULT ~, 50.0, ROBOT_VISCOUS
#define cylinder2_viscous_DEFAULT ~, 50.0, ROBOT_VISCOUS
#define cylinder1_coulomb_DEFAULT ~, 15.0, ROBOT_COULOMB
#define cylinder2_coulomb_DEFAULT ~, 15.0, ROBOT_COULOMB
#define cylinder1_stiction_DEFAULT ~, 22.5, ROBOT_STICTION
#define cylinder2_stiction_DEFAULT ~, 22.5, ROBOT_STICTION
#define cylinder1_lugre_stiffness_DEFAULT ~, 1.5e5, ROBOT_LUGRE_STIFFNESS
#define cylinder2_lugre_stiffness_DEFAULT ~, 1.5e5, ROBOT_LUGRE_STIFFNESS
#define cylinder1_lugre_damping_DEFAULT ~, 500.0, ROBOT_LUGRE_DAMPING
#define cylinder2_lugre_damping_DEFAULT ~, 500.0, ROBOT_LUGRE_DAMPING

#define ROBOT_INITIAL_PRESSURE(X, name)                                                                            \
    X(REAL, p_initial_##name, "p_initial_" #name, parameter, fixed, "Pa", 1e5, 1e3, 2e6,                           \
      "Initial pressure in chamber " #name ". Default: atmospheric (Table 3), the initial stiffnesses K_pneu1(0) = " \
      "1091 N/m and K_pneu2(0) = 540 N/m of section 7.1")

#define MODEL_VARIABLES(X, A)                                                                                      \
    CONTRACT_ROBOT2DOF_VARIABLES(X, A)                                                                             \
    AIR_PARAMETERS(X, A)                                                                                           \
    SUPPLY_PARAMETERS(X, A)                                                                                        \
    VALVE_PARAMETERS(X, A, valve_p1)                                                                               \
    VALVE_PARAMETERS(X, A, valve_n1)                                                                               \
    VALVE_PARAMETERS(X, A, valve_p2)                                                                               \
    VALVE_PARAMETERS(X, A, valve_n2)                                                                               \
    CHAMBER_PARAMETERS(X, A, chamber_p1)                                                                           \
    CHAMBER_PARAMETERS(X, A, chamber_n1)                                                                           \
    CHAMBER_PARAMETERS(X, A, chamber_p2)                                                                           \
    CHAMBER_PARAMETERS(X, A, chamber_n2)                                                                           \
    CYLINDER_PARAMETERS(X, A, cylinder1)                                                                           \
    CYLINDER_PARAMETERS(X, A, cylinder2)                                                                           \
    X(REAL, linkage_d3, "linkage_d3", parameter, fixed, "m", 0.644, 1e-3, 10.0,                                     \
      "Distance from the arm pivot O to the fixed joint of cylinder 1. Default: Table 3")                         \
    X(REAL, linkage_d6, "linkage_d6", parameter, fixed, "m", 0.4775, 1e-3, 10.0,                                    \
      "Distance from the arm pivot O to the joint of cylinder 1 on the arm. Default: Table 3")                    \
    X(REAL, linkage_gamma3, "linkage_gamma3", parameter, fixed, "1", 0.7401, -3.2, 3.2,                             \
      "Angle gamma3 of Table 2, rad. Default: Table 3 (printed as gamma5, ../shared/papers/ERRATA.md)")             \
    X(REAL, linkage_k1, "linkage_k1", parameter, fixed, "m", 0.457, 1e-3, 10.0,                                     \
      "Length r4 of cylinder 1 at mid-stroke (eq. 10). Default: Table 3")                                         \
    X(REAL, linkage_k2, "linkage_k2", parameter, fixed, "m", 0.25, 1e-3, 10.0,                                      \
      "Arm length r2 at mid-stroke of cylinder 2 (eq. 10). Default: Table 3")                                      \
    X(REAL, payload_mass, "payload_mass", parameter, fixed, "kg", 2.0, 1e-3, 100.0,                                 \
      "Point mass M at the end effector (links massless, section 3.2). Default: Table 3")                         \
    X(REAL, gravity, "gravity", parameter, fixed, "m/s2", 9.81, 0.0, 20.0, "Gravity along -y. Default: Table 3")  \
    X(REAL, x_c_initial, "x_c_initial", parameter, fixed, "m", 0.35, -2.0, 2.0,                                     \
      "Initial end-effector x, at rest. Default: the reference of section 7.2")                                   \
    X(REAL, y_c_initial, "y_c_initial", parameter, fixed, "m", -0.005, -2.0, 2.0,                                   \
      "Initial end-effector y, at rest. Default: the reference of section 7.2")                                   \
    ROBOT_INITIAL_PRESSURE(X, p1)                                                                                  \
    ROBOT_INITIAL_PRESSURE(X, n1)                                                                                  \
    ROBOT_INITIAL_PRESSURE(X, p2)                                                                                  \
    ROBOT_INITIAL_PRESSURE(X, n2)                                                                                  \
    SOLVER_PARAMETERS(X, A)

#endif
