/*
 * slew.c: the device's slew limit seen from C. A controller that answers
 * every tick with 1500 N at once (bindings/ci.sh starts tendon-probe under
 * the name tendond, which the link's publisher policy admits from this
 * uid) reaches the actuator no faster than tendon_device_config's
 * slew_limit_n_per_s: between two asks the force grows at most the rate
 * times the time between them, 0 to 1500 N takes at least 1500 / rate, and
 * the link counts the limited samples and reports TENDON_EVENT_SLEW_LIMITED.
 * A limit of zero or NaN is refused at open, naming the field.
 *
 *   slew INSTANCE RATE_N_PER_S      exit 0 when every check holds
 */
#define _POSIX_C_SOURCE 200809L
#include <tendon_device.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define STEP_N 1500.0

static uint64_t now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)t.tv_sec * 1000000000u + (uint64_t)t.tv_nsec;
}

static int fail(const char *what) {
    fprintf(stderr, "slew: %s (%s)\n", what, tendon_last_error());
    return 1;
}

static int refuses(const char *instance, double rate) {
    tendon_device_config c;
    tendon_device_config_default(&c);
    c.slew_limit_n_per_s = rate;
    tendon_device *link = NULL;
    if (tendon_device_open("slew-bad-c", instance, &c, &link) == TENDON_OK) {
        tendon_device_close(link);
        return 0;
    }
    return strstr(tendon_last_error(), "slew_limit_n_per_s") != NULL;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: slew INSTANCE RATE_N_PER_S\n");
        return 2;
    }
    double rate = atof(argv[2]);
    if (!refuses(argv[1], 0.0) || !refuses(argv[1], NAN))
        return fail("a slew limit of zero or NaN was not refused naming it");
    tendon_device_config config;
    tendon_device_config_default(&config);
    if (config.slew_limit_n_per_s != 50000.0)
        return fail("the default slew limit is not 50000 N/s");
    config.slew_limit_n_per_s = rate;
    tendon_device *link = NULL;
    if (tendon_device_open("slew-c", argv[1], &config, &link) != TENDON_OK)
        return fail("open");
    bool present = false;
    for (int i = 0; i < 1000 && !present; ++i) {
        tendon_device_controller_present(link, &present);
        nanosleep(&(struct timespec){.tv_nsec = 20 * 1000 * 1000}, NULL);
    }
    if (!present)
        return fail("no controller");
    double before = 0.0, force = 0.0, first_n = 0.0;
    uint64_t t_before = now_ns(), first_nonzero = 0, reached = 0;
    for (int n = 0; n < 10000 && !reached; ++n) {
        tendon_measurement m = {.time_s = n * 1e-3, .tendon_force_n = 1030.0,
                                .mtu_length_m = 0.366, .activation = 0.05,
                                .excitation = 0.05, .applied_actuator_force_n = before};
        if (tendon_device_publish(link, &m) != TENDON_OK)
            return fail("publish");
        if (tendon_device_force_now(link, &force) != TENDON_OK)
            return fail("force_now");
        uint64_t t = now_ns();
        /* The link reads its clock inside force_now: 2 ms of slack. */
        if (force - before > rate * ((double)(t - t_before) * 1e-9 + 0.002)) {
            fprintf(stderr, "slew: %.1f N to %.1f N in %.3f ms\n", before, force,
                    (double)(t - t_before) * 1e-6);
            return 1;
        }
        if (force > 0.0 && !first_nonzero) {
            first_nonzero = t;
            first_n = force;
        }
        if (force == STEP_N)
            reached = t;
        before = force;
        t_before = t;
        nanosleep(&(struct timespec){.tv_nsec = 1000 * 1000}, NULL);
    }
    if (!reached)
        return fail("the force never reached the step");
    /* From the first force seen on, the rest of the way took at least its
     * share of the rate (2 ms of slack for the clock reads). */
    double rise_s = (double)(reached - first_nonzero) * 1e-9;
    if (rise_s < (STEP_N - first_n) / rate - 0.002) {
        fprintf(stderr, "slew: 0 to %.0f N in %.1f ms, faster than %.0f N/s\n", STEP_N,
                rise_s * 1e3, rate);
        return 1;
    }
    tendon_counters c;
    tendon_device_counters(link, &c);
    bool event = false;
    tendon_event e;
    while (tendon_device_next_event(link, &e) == TENDON_OK)
        event = event || (e.kind == TENDON_EVENT_SLEW_LIMITED && e.force_n == STEP_N);
    if (c.slew_limit_events < 1 || c.slew_limited_samples < 10 || !event)
        return fail("the slew limit was not counted and reported");
    printf("slew: 0 to %.0f N in %.1f ms at %.0f N/s; %llu limited samples\n", STEP_N,
           rise_s * 1e3, rate, (unsigned long long)c.slew_limited_samples);
    tendon_device_close(link);
    return 0;
}
