/* Fault injection: seeded randomness and the reply delay queue (faults.h). */
#include "faults.h"

#include <string.h>

static uint64_t splitmix64(uint64_t *state) {
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double faults_uniform(Faults *f) { return (double)(splitmix64(&f->rng) >> 11) * 0x1.0p-53; }

int faults_hit(Faults *f, double p) { return p > 0.0 && faults_uniform(f) < p; }

int64_t faults_delay(Faults *f) {
    return f->delay_ns + (f->jitter_ns > 0 ? (int64_t)(faults_uniform(f) * (double)f->jitter_ns) : 0);
}

int queue_push(FrameQueue *q, int64_t due_ns, const uint8_t *bytes, size_t length, const struct sockaddr_storage *to,
               socklen_t to_length) {
    if (q->n == QUEUE_SIZE || length > PL_MAX_FRAME) return -1;
    size_t i = q->n;
    while (i > 0 && q->frames[i - 1].due_ns > due_ns) { /* insertion keeps equal due times in arrival order */
        q->frames[i] = q->frames[i - 1];
        i--;
    }
    QueuedFrame *f = &q->frames[i];
    f->due_ns = due_ns;
    f->length = length;
    f->to = *to;
    f->to_length = to_length;
    memcpy(f->bytes, bytes, length);
    q->n++;
    return 0;
}

const QueuedFrame *queue_head(const FrameQueue *q) { return q->n ? &q->frames[0] : NULL; }

void queue_pop(FrameQueue *q) {
    if (!q->n) return;
    memmove(&q->frames[0], &q->frames[1], (q->n - 1) * sizeof q->frames[0]);
    q->n--;
}
