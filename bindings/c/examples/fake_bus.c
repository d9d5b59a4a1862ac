/*
 * fake_bus.c: the shape of a real C driver, paced by CLOCK_MONOTONIC at
 * 1 kHz against a fake bus: raw EMG at 2 kHz through the library's
 * envelope, one sample published per millisecond, the link's force written
 * back, events logged. Runs SECONDS seconds against a running tendond and
 * prints the link's counters; exits 1 if no command ever arrived.
 *
 *   fake_bus INSTANCE [SECONDS]
 */
#define _POSIX_C_SOURCE 200809L
#include <tendon_device.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

/* The fake bus: a hopping person's joint, a raw EMG amplifier, an actuator. */
static double bus_raw_emg_mv(uint64_t j) {
    double s = (double)j / 2000.0;
    double burst = fmax(0.0, sin(2.0 * 3.141592653589793 * s / 0.4));
    return burst * sin((double)j * 1.7) * 1.2 + 0.01 * cos((double)j * 0.3);
}
static double applied_n;
static void bus_write_force(double force_n) { applied_n = force_n; }

static void next_period(struct timespec *t) {
    t->tv_nsec += 1000000;
    if (t->tv_nsec >= 1000000000) {
        t->tv_nsec -= 1000000000;
        t->tv_sec += 1;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, t, NULL);
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: fake_bus INSTANCE [SECONDS]\n");
        return 2;
    }
    uint64_t periods = (uint64_t)((argc > 2 ? atof(argv[2]) : 2.0) * 1000.0);
    tendon_device *link = NULL;
    tendon_emg_envelope *emg = NULL;
    if (tendon_device_open("fake-bus-c", argv[1], NULL, &link) != TENDON_OK ||
        tendon_emg_envelope_new(2000.0, NULL, &emg) != TENDON_OK) {
        fprintf(stderr, "fake_bus: %s\n", tendon_last_error());
        return 1;
    }
    bool present = false;
    for (int i = 0; i < 1000 && !present; ++i) { /* up to 20 s for tendond */
        tendon_device_controller_present(link, &present);
        nanosleep(&(struct timespec){.tv_nsec = 20 * 1000 * 1000}, NULL);
    }
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    double excitation = 0.0;
    for (uint64_t n = 0; n < periods; ++n) {
        for (uint64_t j = 2 * n; j < 2 * n + 2; ++j) /* two raw EMG samples per ms */
            tendon_emg_envelope_push(emg, bus_raw_emg_mv(j), &excitation);
        tendon_measurement m = {
            .time_s = (double)n * 0.001,
            .tendon_force_n = 1030.0 + 1500.0 * excitation,
            .mtu_length_m = 0.366,
            .mtu_velocity_mps = 0.0,
            .activation = excitation,
            .excitation = excitation,
            .applied_actuator_force_n = applied_n,
        };
        if (tendon_device_publish(link, &m) != TENDON_OK)
            fprintf(stderr, "fake_bus: %s\n", tendon_last_error()); /* counted; go on */
        double force_n = 0.0;
        tendon_device_force_now(link, &force_n); /* held command, ramp to zero, or zero */
        bus_write_force(force_n);
        tendon_event event;
        while (tendon_device_next_event(link, &event) == TENDON_OK)
            fprintf(stderr, "fake_bus: event %d\n", (int)event.kind);
        next_period(&t);
    }
    tendon_counters c;
    tendon_device_counters(link, &c);
    printf("fake_bus: %llu samples, %llu ticks, %llu on time, %llu misses, %llu commands\n",
           (unsigned long long)c.samples_published, (unsigned long long)c.decision_ticks,
           (unsigned long long)c.ticks_on_time, (unsigned long long)c.misses,
           (unsigned long long)c.commands_received);
    tendon_emg_envelope_free(emg);
    tendon_device_close(link);
    return c.commands_received > 0 ? 0 : 1;
}
