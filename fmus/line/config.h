/* One finite-volume transmission line: flow in at port a (valve side), pressure in at port b (actuator side). */
#ifndef CONFIG_H
#define CONFIG_H

#include "components.h"
#include "contract_line.h" /* generated from fmus/contracts/line.csv: the interface variables */

#define MODEL_IDENTIFIER line
#define MODEL_DESCRIPTION                                                                                          \
    "Finite-volume pneumatic transmission line (vertex-centred staggered grid, air inertia, unsteady wall "        \
    "friction and wall heat transfer, or steady friction and isothermal air: line_model). Port a takes a mass "     \
    "flow and gives the pressure at x = 0; port b takes a pressure and gives a mass flow."
#define MODEL_STATES (LINE_STATES_PER_SEGMENT_MAX * LINE_MAX_SEGMENTS)
#define MODEL_STRUCTURAL_PARAMETERS(S) S(line_segments)
#define MODEL_STATE_BLOCKS(FIXED, SIZED) \
    SIZED("x", LINE_STATES_PER_SEGMENT_MAX, line_segments, "line.h: N node masses (kg), N face mass flows (kg/s), " \
          "then with line_model = 1 the N x 4 thermal modes (K) and N x 5 filtered flows (kg/s)")
#define MODEL_HAS_STIFF_PART
#define MODEL_STIFF_SIZE LINE_STIFF_SIZE(LINE_MAX_SEGMENTS)

#define MODEL_CONTRACT "line"
#define MODEL_VARIABLES(X, A)                                                                                     \
    CONTRACT_LINE_VARIABLES(X, A)                                                                                 \
    X(REAL, port_b_T_out, "port_b.T_out", output, continuous, "K", 0, 0, 0,                                    \
      "Temperature of the air leaving the line at port b (its last node)")                                      \
    X(REAL, air_internal_energy, "air_internal_energy", output, continuous, "J", 0, 0, 0,                       \
      "Internal energy of the air in the line, sum M c_v T (diagnostic)")                                       \
    X(REAL, wall_heat_flow, "wall_heat_flow", output, continuous, "W", 0, 0, 0,                                 \
      "Heat flow from the tube wall into the air (diagnostic)")                                                 \
    AIR_PARAMETERS(X, A)                                                                                          \
    LINE_PARAMETERS(X, A, line)                                                                                   \
    X(REAL, p_initial, "p_initial", parameter, fixed, "Pa", 101325.0, 1e3, 2e6, "Initial uniform pressure. Default: atmospheric") \
    SOLVER_PARAMETERS(X, A)

#endif
