/* The interface between the rig's I/O server (server.c: protocol, sessions, watchdog, fault injection) and what
 * drives the valve and reads the sensors: the FMU driver (driver_fmu.c, a plant model in real time: the
 * emulator) or a DAQ (driver_daq_stub.c, the template for real hardware). A driver sees only channel values in
 * contract order and rig times; it never sees a frame. Messages go to msg (size DRIVER_MSG_SIZE), NUL-terminated. */
#ifndef RIG_DRIVER_H
#define RIG_DRIVER_H

#include <stddef.h>
#include <stdint.h>

#define DRIVER_MSG_SIZE 1024 /* a plant FMU's message whole: they name the variable, value and range */

typedef struct {
    size_t n_command, n_measure;
    const char *const *command_names; /* contract order */
    const char *const *measure_names;
    int64_t period_ns;              /* the session's communication step */
    const double *safe_command;     /* applied at session end and by the watchdog */
} DriverSession;

typedef struct Driver {
    const char *name;
    int emulated; /* 1: a model answers (reported to the adapter in WELCOME) */
    /* Once, before serving: the driver's own options ("key=value", from --driver-option). */
    int (*open)(struct Driver *d, int n_options, char **options, char *msg);
    /* A session starts: sample the channels (the state the first command acts on). A model driver starts its
     * plant from the initial state; hardware stays where it is. */
    int (*begin)(struct Driver *d, const DriverSession *s, double *values, uint32_t *valid, int64_t *sample_ns,
                 char *msg);
    /* One I/O cycle for command number `sequence` of the session (0, 1, ...; gaps are lost commands), arrived at
     * rig time now_ns: apply command[0..n_command-1], sample values[0..n_measure-1]; valid bit i set when
     * channel i was read; *sample_ns the rig time of the sample. */
    int (*cycle)(struct Driver *d, uint32_t sequence, int64_t now_ns, const double *command, double *values,
                 uint32_t *valid, int64_t *sample_ns, char *msg);
    /* Hold the safe command from now on (session end, watchdog, shutdown). Must not fail on hardware that is
     * already safe; a nonzero return is reported, and the server keeps trying at every watchdog period. */
    int (*safe)(struct Driver *d, const double *command, char *msg);
    void (*close)(struct Driver *d);
    void *state;
} Driver;

extern Driver driver_fmu;      /* driver_fmu.c */
extern Driver driver_daq_stub; /* driver_daq_stub.c */

#endif
