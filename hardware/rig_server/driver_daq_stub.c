/* The DAQ driver template: where a real rig's valve output and sensor inputs go. It is a stub: it drives no
 * hardware and reports every channel invalid (sensor dropout), so the server, the protocol and the adapter's
 * dropout handling can be exercised without a plant. Copy it to driver_<your daq>.c and fill in the marked places
 * (PROTOCOL.md, "Rig side: a Linux DAQ PC"). `rig_server --driver daq-stub` selects it.
 *
 * What a real driver does in each call:
 *   open   open the device (e.g. comedi_open("/dev/comedi0"), or DAQmxCreateTask + channels), configure ranges and
 *          the calibration of each channel (Pa per volt of the pressure transmitters, N per volt of the load cell,
 *          m per count of the encoder), and write the rig's own safe output (valve centred, dump valve open).
 *   begin  nothing physical: the rig is where it is; sample once for the initial measurement.
 *   cycle  sample first, then write: read every measured channel (ADC, encoder) and convert to SI; then write
 *          the command (the valve's analog output, -1..1 mapped to the amplifier's -10..10 V). A channel that
 *          fails to read (ADC timeout, sensor wire break detected by an out-of-range voltage) clears its valid
 *          bit instead of failing the cycle. The sample precedes the command: a DAQ returns the state the new
 *          command acts on (what the FMU driver calls sampling=arrival).
 *   safe   write the safe command (valve centred), and on rigs with a dump valve also open it (vented). Must
 *          succeed on a rig that is already safe; the server retries it at every watchdog period on failure.
 *   close  write the safe output once more, then release the device. */
#include <stdio.h>
#include <string.h>

#include "driver.h"

typedef struct {
    size_t n_measure;
} DaqStub;

static DaqStub daq_state;

static int daq_open(Driver *d, int n_options, char **options, char *msg) {
    (void)d;
    if (n_options > 0) { /* a real driver parses device=..., channel maps and calibrations here */
        snprintf(msg, DRIVER_MSG_SIZE, "daq-stub: unknown option '%s' (the stub takes none)", options[0]);
        return 1;
    }
    fprintf(stderr, "rig_server: daq-stub drives no hardware; every channel is reported invalid\n");
    return 0;
}

static int daq_sample(DaqStub *s, double *values, uint32_t *valid) {
    /* real driver: read each channel, convert to SI, set bit i of *valid for each channel read */
    for (size_t i = 0; i < s->n_measure; i++) values[i] = 0.0;
    *valid = 0;
    return 0;
}

static int daq_begin(Driver *d, const DriverSession *session, double *values, uint32_t *valid, int64_t *sample_ns,
                     char *msg) {
    (void)msg;
    DaqStub *s = d->state;
    s->n_measure = session->n_measure;
    *sample_ns = 0; /* the server stamps it with its clock; a DAQ with hardware timestamps writes them here */
    return daq_sample(s, values, valid);
}

static int daq_cycle(Driver *d, uint32_t sequence, int64_t now_ns, const double *command, double *values,
                     uint32_t *valid, int64_t *sample_ns, char *msg) {
    (void)sequence, (void)command, (void)msg;
    DaqStub *s = d->state;
    daq_sample(s, values, valid);
    *sample_ns = now_ns;
    /* real driver: write command[0..n_command-1] to the valve output(s) here, after the sample */
    return 0;
}

static int daq_safe(Driver *d, const double *command, char *msg) {
    (void)d, (void)command, (void)msg;
    /* real driver: write the safe command; open the dump valve where the rig has one */
    return 0;
}

static void daq_close(Driver *d) { (void)d; /* real driver: safe output, then release the device */ }

Driver driver_daq_stub = {.name = "daq-stub", .emulated = 0, .open = daq_open, .begin = daq_begin,
                          .cycle = daq_cycle, .safe = daq_safe, .close = daq_close, .state = &daq_state};
