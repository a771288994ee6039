/* Tele-operated actuator: valve + two lines + two chambers + cylinder + its load (environment), one integrator.
 * Its interface is the contract the rig adapter implements. */
#ifndef CONFIG_H
#define CONFIG_H

#include "components.h"
#include "contract_actuator.h" /* generated from fmus/contracts/actuator.csv: the interface variables */

#define MODEL_IDENTIFIER actuator
#define MODEL_DESCRIPTION                                                                                       \
    "Pneumatic cylinder at the end of two long transmission lines, driven by a 4-way proportional valve and "   \
    "pushing a spring-mass environment (Turkseven & Ueda 2017). Pressures absolute."
#define MODEL_STATES (2 * LINE_STATES_PER_SEGMENT_MAX * LINE_MAX_SEGMENTS + 2 * CHAMBER_STATES + CYLINDER_LOAD_STATES + VALVE_SPOOL_STATES)
#define MODEL_HAS_STIFF_PART
#define MODEL_STIFF_SIZE (2 * LINE_STIFF_SIZE(LINE_MAX_SEGMENTS))
#define MODEL_STRUCTURAL_PARAMETERS(S) S(line_a_segments) S(line_b_segments)
#define MODEL_STATE_BLOCKS(FIXED, SIZED)                                                                          \
    SIZED("line_a.x", LINE_STATES_PER_SEGMENT_MAX, line_a_segments, "line A: the line states of line.h")  \
    SIZED("line_b.x", LINE_STATES_PER_SEGMENT_MAX, line_b_segments, "line B: the line states of line.h")  \
    FIXED("chamber_a.x", CHAMBER_STATES, "chamber A: pressure (Pa), temperature (K)")                          \
    FIXED("chamber_b.x", CHAMBER_STATES, "chamber B: pressure (Pa), temperature (K)")                          \
    FIXED("cylinder.x", CYLINDER_LOAD_STATES, "rod position (m), velocity (m/s), LuGre bristle deflection (m)") \
    FIXED("spool.x", VALVE_SPOOL_STATES, "spool position after the spool lag (1)")

#define MODEL_CONTRACT "actuator"
#define MODEL_VARIABLES(X, A)                                                                                     \
    CONTRACT_ACTUATOR_VARIABLES(X, A)                                                                             \
    AIR_PARAMETERS(X, A)                                                                                          \
    SUPPLY_PARAMETERS(X, A)                                                                                       \
    VALVE_PARAMETERS(X, A, valve)                                                                                 \
    LINE_PARAMETERS(X, A, line_a)                                                                                 \
    LINE_PARAMETERS(X, A, line_b)                                                                                 \
    CHAMBER_PARAMETERS(X, A, chamber_a)                                                                           \
    CHAMBER_PARAMETERS(X, A, chamber_b)                                                                           \
    CYLINDER_PARAMETERS(X, A, cylinder)                                                                           \
    LOAD_PARAMETERS(X, A, env)                                                                                    \
    X(REAL, x_initial, "x_initial", parameter, fixed, "m", 0.08, 0.0, 2.0, "Initial piston position. Default: mid-stroke") \
    X(REAL, p_initial_a, "p_initial_a", parameter, fixed, "Pa", 101325.0, 1e3, 2e6,                              \
      "Initial pressure in line A and chamber A. Default: atmospheric, valve and lines vented")                   \
    X(REAL, p_initial_b, "p_initial_b", parameter, fixed, "Pa", 101325.0, 1e3, 2e6,                              \
      "Initial pressure in line B and chamber B. Default: atmospheric")                                           \
    SOLVER_PARAMETERS(X, A)

#endif
