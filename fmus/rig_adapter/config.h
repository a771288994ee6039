/* The rig adapter: a plant contract answered by a rig's I/O server (or the emulator) over the rig protocol
 * (hardware/PROTOCOL.md). A step model: each doStep sends the command and returns the latest measurement.
 * One source, one FMU per contract: the Makefile ("the rig") generates rig_contract.h from
 * fmus/contracts/<plant>.csv (fmus/fmi/contract_header.awk, as for the plant FMUs) into a folder per contract, puts
 * it on the include path and sets MODEL_IDENTIFIER: rig_adapter (the actuator), rig_adapter_robot2dof (the 2-DOF
 * robot). Its inputs and outputs are the contract's by construction, except the inputs of role disturbance: on a
 * rig the load is the physical world's, not a command, so the adapter has no such input (cosim/loop.py). The
 * parameters and the outputs after them are the adapter's own. */
#ifndef CONFIG_H
#define CONFIG_H

#include "rig_contract.h"

#ifndef MODEL_IDENTIFIER
#error "MODEL_IDENTIFIER is set by the Makefile (rig_adapter, rig_adapter_<plant>)"
#endif
#define MODEL_DESCRIPTION                                                                                          \
    "The " RIG_CONTRACT_NAME " contract served by a rig: each doStep sends the command to the rig's I/O server "  \
    "over UDP (hardware/PROTOCOL.md) and returns the latest measurement. A measurement that does not come "        \
    "within receive_timeout is a missed deadline (fmi2Discard, the outputs hold); max_missed in a row end the "   \
    "session (fmi2Error). Contract outputs no rig measures (role diagnostic) are NaN; the contract's disturbance " \
    "inputs are the rig's physical load, not inputs here."
#define MODEL_HAS_DO_STEP
#define MODEL_HAS_TERMINATE
#define MODEL_CONTRACT RIG_CONTRACT_NAME
#define ADAPTER_CONTRACT_ROLES RIG_CONTRACT_ROLES

/* the number of command channels: the inputs of rig_contract.h (the contract's, its disturbance inputs left out) */
#define ADAPTER_IS_INPUT_input 1
#define ADAPTER_IS_INPUT_output 0
#define ADAPTER_COUNT_INPUT(type, field, name, causality, ...) +ADAPTER_IS_INPUT_##causality
#define ADAPTER_COUNT_NONE(...)
#define ADAPTER_COMMANDS (0 RIG_CONTRACT_VARIABLES(ADAPTER_COUNT_INPUT, ADAPTER_COUNT_NONE))
static const double adapter_safe_start[ADAPTER_COMMANDS] = {0.0};

#define MODEL_VARIABLES(X, A)                                                                                      \
    RIG_CONTRACT_VARIABLES(X, A)                                                                                   \
    X(STRING, rig_host, "rig_host", parameter, fixed, "", "127.0.0.1", 0, 0,                                      \
      "Name or address of the rig's I/O server. Default: this computer, where the emulator runs")                  \
    X(INTEGER, rig_port, "rig_port", parameter, fixed, "1", 50000, 1, 65535,                                       \
      "UDP port of the rig's I/O server. Default: 50000, the port of the README's emulator example")               \
    X(REAL, period, "period", parameter, fixed, "s", 1e-3, 1e-4, 10.0,                                              \
      "Communication step: one command per period, and doStep's step size. Default: 1 ms, the 1 kHz of the "      \
      "scenarios' controllers")                                                                                    \
    X(REAL, receive_timeout, "receive_timeout", parameter, fixed, "s", 5e-4, 1e-6, 10.0,                           \
      "How long a doStep waits for its measurement. Default: half the default period; the other half is the "     \
      "controller's")                                                                                              \
    X(INTEGER, max_missed, "max_missed", parameter, fixed, "1", 10, 1, 1000000,                                     \
      "Missed measurements in a row that end the session with fmi2Error. Default: 10: at 10 % loss each way "      \
      "(19 % of the exchanges) 10 misses in a row come once in 0.19^-10 = 1.6e7 steps, 4.6 h at 1 kHz")            \
    A(REAL, safe_command, ADAPTER_COMMANDS, "safe_command", parameter, fixed, "1", adapter_safe_start, -1.0, 1.0,   \
      "Command the rig applies when the session ends or its commands stop (its watchdog), per command channel. "  \
      "Default: 0, every valve centred")                                                                                                   \
    X(REAL, deadline_slack, "deadline_slack", output, discrete, "s", 0, 0, 0,                                      \
      "The step's deadline (first step's start + (k + 1) period) minus the end of its exchange; < 0: an overrun")  \
    X(INTEGER, overruns, "overruns", output, discrete, "1", 0, 0, 0, "Steps whose exchange ended after their deadline") \
    X(INTEGER, lost_frames, "lost_frames", output, discrete, "1", 0, 0, 0,                                          \
      "Steps whose measurement did not come within receive_timeout (fmi2Discard)")                                 \
    X(REAL, last_sample_age, "last_sample_age", output, discrete, "s", 0, 0, 0,                                    \
      "Age of the measurement the outputs hold, at the end of the step")                                           \
    X(REAL, sample_time, "sample_time", output, discrete, "s", 0, 0, 0,                                            \
      "When the rig took the measurement the outputs hold: s since the first step, on this computer's clock")      \
    X(REAL, round_trip, "round_trip", output, discrete, "s", 0, 0, 0,                                              \
      "Command sent to measurement received, minus the rig's processing (the last answered step)")                 \
    X(INTEGER, late_frames, "late_frames", output, discrete, "1", 0, 0, 0,                                          \
      "Measurements that came after their step had given up on them (dropped)")                                    \
    X(INTEGER, rejected_frames, "rejected_frames", output, discrete, "1", 0, 0, 0,                                  \
      "Frames dropped for their checksum, their format or another session's id")                                   \
    X(INTEGER, sensor_dropouts, "sensor_dropouts", output, discrete, "1", 0, 0, 0,                                  \
      "Channel samples the rig marked invalid; the output holds the channel's last valid value")

#endif
