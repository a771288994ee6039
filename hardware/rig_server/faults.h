/* Fault injection of the rig server (the emulator's --loss, --delay-ms, --jitter-ms, --dropout): a seeded random
 * stream, so that a run's faults repeat with its seed, and a queue that holds outgoing frames until their time. */
#ifndef RIG_FAULTS_H
#define RIG_FAULTS_H

#include <stddef.h>
#include <stdint.h>
#include <sys/socket.h>

#include "protocol.h"

typedef struct {
    double loss_in;   /* probability that an arriving frame is dropped */
    double loss_out;  /* probability that a reply is dropped */
    int64_t delay_ns; /* added to every reply */
    int64_t jitter_ns; /* plus a uniform random delay in [0, jitter] (replies may overtake each other) */
    double dropout;   /* probability, per channel and sample, that a sensor reads nothing */
    uint64_t rng;     /* splitmix64 state */
} Faults;

/* Uniform in [0, 1). */
double faults_uniform(Faults *f);
/* 1 with probability p. */
int faults_hit(Faults *f, double p);
/* The delay of one reply, ns. */
int64_t faults_delay(Faults *f);

#define QUEUE_SIZE 256

typedef struct {
    int64_t due_ns;
    size_t length;
    struct sockaddr_storage to;
    socklen_t to_length;
    uint8_t bytes[PL_MAX_FRAME];
} QueuedFrame;

typedef struct {
    QueuedFrame frames[QUEUE_SIZE]; /* sorted by due_ns */
    size_t n;
} FrameQueue;

/* 0, or -1 when the queue is full (the frame is dropped). */
int queue_push(FrameQueue *q, int64_t due_ns, const uint8_t *bytes, size_t length, const struct sockaddr_storage *to,
               socklen_t to_length);
/* The earliest frame, or NULL when the queue is empty. */
const QueuedFrame *queue_head(const FrameQueue *q);
void queue_pop(FrameQueue *q);

#endif
