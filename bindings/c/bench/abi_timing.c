/*
 * abi_timing.c: the cost of the C ABI, timed call by call with
 * clock_gettime(CLOCK_MONOTONIC) through libtendon_device.so:
 * tendon_device_publish, tendon_device_force_now (a link open on a private
 * instance, no tendond) and tendon_emg_envelope_push. Prints one line per
 * call: name, calls, median and p99 [ns]. link_timing.rs times the Rust
 * calls the same way; bench/run.sh alternates the two.
 *
 *   abi_timing INSTANCE [CALLS]
 */
#define _POSIX_C_SOURCE 200809L
#include <tendon_device.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static uint64_t now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)t.tv_sec * 1000000000u + (uint64_t)t.tv_nsec;
}

static int by_value(const void *a, const void *b) {
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

static void report(const char *name, uint64_t *ns, size_t n) {
    qsort(ns, n, sizeof ns[0], by_value);
    printf("%s %zu %llu %llu\n", name, n, (unsigned long long)ns[n / 2],
           (unsigned long long)ns[(size_t)((double)n * 0.99)]);
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: abi_timing INSTANCE [CALLS]\n");
        return 2;
    }
    size_t calls = argc > 2 ? (size_t)strtoull(argv[2], NULL, 10) : 100000;
    uint64_t *ns = malloc(calls * sizeof *ns);
    tendon_device *device = NULL;
    tendon_emg_envelope *envelope = NULL;
    if (!ns || tendon_device_open("abi-timing", argv[1], NULL, &device) != TENDON_OK ||
        tendon_emg_envelope_new(2000.0, NULL, &envelope) != TENDON_OK) {
        fprintf(stderr, "abi_timing: %s\n", tendon_last_error());
        return 1;
    }
    tendon_measurement m = {0.0, 1200.0, 0.37, -0.05, 0.4, 0.5, 0.0};
    for (size_t i = 0; i < calls; ++i) {
        m.time_s = (double)i * 0.001;
        uint64_t t0 = now_ns();
        tendon_result r = tendon_device_publish(device, &m);
        ns[i] = now_ns() - t0;
        if (r != TENDON_OK) {
            fprintf(stderr, "abi_timing: publish: %s\n", tendon_last_error());
            return 1;
        }
    }
    report("publish", ns, calls);
    double force, sink = 0.0;
    for (size_t i = 0; i < calls; ++i) {
        uint64_t t0 = now_ns();
        tendon_device_force_now(device, &force);
        ns[i] = now_ns() - t0;
        sink += force;
    }
    report("force_now", ns, calls);
    double e;
    for (size_t i = 0; i < calls; ++i) {
        double raw = sin((double)i * 0.37);
        uint64_t t0 = now_ns();
        tendon_emg_envelope_push(envelope, raw, &e);
        ns[i] = now_ns() - t0;
        sink += e;
    }
    report("envelope_push", ns, calls);
    for (size_t i = 0; i < calls; ++i) {
        uint64_t t0 = now_ns();
        ns[i] = now_ns() - t0;
    }
    report("clock_pair", ns, calls);
    tendon_emg_envelope_free(envelope);
    tendon_device_close(device);
    free(ns);
    return sink == 12345.678 ? 3 : 0; /* keeps `sink` alive */
}
