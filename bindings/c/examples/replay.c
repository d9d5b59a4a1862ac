/*
 * replay.c: a C driver that replays a 1 kHz recording through a running
 * tendond in lockstep, on the device's own timeline, and writes what tendond
 * commanded at every decision tick (as `tendon-replay --out` does).
 *
 *   replay INSTANCE RECORDING.csv [OUT.csv]
 *
 * The recording's columns are docs/drivers.md's: t_s, measured_excitation
 * (else excitation), activation (optional, else the excitation),
 * tendon_force_n, mtu_length_m, mtu_velocity_mps, applied_actuator_force_n
 * (else actuator_force_n). Build:
 *
 *   cc -std=c11 -Wall -Wextra -Werror replay.c \
 *      $(pkg-config --cflags --libs tendon_device) -o replay
 */
#define _POSIX_C_SOURCE 200809L
#include <tendon_device.h>

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { MAX_COLUMNS = 128 };

/* Where each quantity sits in a line of the recording. */
struct columns {
    int count, t_s, excitation, activation, tendon_force_n, mtu_length_m, mtu_velocity_mps,
        applied_n;
};

/* Splits `line` at commas in place, each field trimmed; returns the count. */
static int split(char *line, char *fields[MAX_COLUMNS]) {
    int n = 0;
    for (char *p = line;; ++n) {
        char *comma = strchr(p, ',');
        if (comma) *comma = '\0';
        while (isspace((unsigned char)*p)) ++p;
        char *end = p + strlen(p);
        while (end > p && isspace((unsigned char)end[-1])) *--end = '\0';
        if (n == MAX_COLUMNS) return -1;
        fields[n] = p;
        if (!comma) return n + 1;
        p = comma + 1;
    }
}

static int find(char *names[], int count, const char *name) {
    for (int i = 0; i < count; ++i)
        if (strcmp(names[i], name) == 0) return i;
    return -1;
}

static int header(char *line, struct columns *c) {
    char *names[MAX_COLUMNS];
    c->count = split(line, names);
    if (c->count < 0) return -1;
    c->t_s = find(names, c->count, "t_s");
    c->excitation = find(names, c->count, "measured_excitation");
    if (c->excitation < 0) c->excitation = find(names, c->count, "excitation");
    c->activation = find(names, c->count, "activation");
    c->tendon_force_n = find(names, c->count, "tendon_force_n");
    c->mtu_length_m = find(names, c->count, "mtu_length_m");
    c->mtu_velocity_mps = find(names, c->count, "mtu_velocity_mps");
    c->applied_n = find(names, c->count, "applied_actuator_force_n");
    if (c->applied_n < 0) c->applied_n = find(names, c->count, "actuator_force_n");
    return (c->t_s < 0 || c->excitation < 0 || c->tendon_force_n < 0 || c->mtu_length_m < 0 ||
            c->mtu_velocity_mps < 0 || c->applied_n < 0)
               ? -1
               : 0;
}

static int number(const char *field, double *out) {
    char *end;
    *out = strtod(field, &end);
    return (end != field && *end == '\0' && isfinite(*out)) ? 0 : -1;
}

/* Row n of the recording as the sample at n milliseconds. */
static int measurement(char *line, const struct columns *c, unsigned long long n,
                       tendon_measurement *m) {
    char *f[MAX_COLUMNS];
    if (split(line, f) != c->count) return -1;
    m->time_s = (double)n * 0.001; /* the device's sample clock */
    if (number(f[c->tendon_force_n], &m->tendon_force_n) || number(f[c->mtu_length_m], &m->mtu_length_m) ||
        number(f[c->mtu_velocity_mps], &m->mtu_velocity_mps) ||
        number(f[c->excitation], &m->excitation) ||
        number(f[c->applied_n], &m->applied_actuator_force_n))
        return -1;
    if (c->activation >= 0) return number(f[c->activation], &m->activation);
    m->activation = m->excitation;
    return 0;
}

static int fail(const char *what) {
    fprintf(stderr, "replay: %s: %s\n", what, tendon_last_error());
    return 1;
}

/* Waits up to 20 s for tendond to be there, so that no sample goes unseen. */
static int wait_for_controller(tendon_device *device) {
    for (int i = 0; i < 1000; ++i) {
        bool present = false;
        if (tendon_device_controller_present(device, &present) != TENDON_OK) return -1;
        if (present) return 0;
        nanosleep(&(struct timespec){.tv_nsec = 20 * 1000 * 1000}, NULL);
    }
    fprintf(stderr, "replay: no tendond on the instance after 20 s\n");
    return -1;
}

static int replay(tendon_device *device, FILE *in, FILE *out) {
    tendon_device_config config;
    tendon_device_config_default(&config);
    char *line = NULL;
    size_t room = 0;
    struct columns c;
    if (getline(&line, &room, in) < 0 || header(line, &c) != 0) {
        fprintf(stderr, "replay: the recording's header lacks a required column\n");
        free(line);
        return 1;
    }
    fprintf(out, "tick,actuator_force_n\n");
    int status = 0;
    for (unsigned long long n = 0; getline(&line, &room, in) >= 0; ++n) {
        tendon_measurement m;
        if (measurement(line, &c, n, &m) != 0) {
            fprintf(stderr, "replay: line %llu is not a row of numbers\n", n + 2);
            status = 1;
            break;
        }
        uint64_t device_ns = n * config.sample_period_ns;
        if (tendon_device_publish_at(device, &m, device_ns) != TENDON_OK) {
            status = fail("publish_at");
            break;
        }
        tendon_event event;
        while (tendon_device_next_event(device, &event) == TENDON_OK)
            fprintf(stderr, "replay: event %d at sample %llu\n", (int)event.kind, n);
        if (n % config.samples_per_tick != 0) continue;
        unsigned long long tick = n / config.samples_per_tick;
        double force_n;
        if (tendon_device_wait_command(device, 500) == TENDON_OK &&
            tendon_device_force_at(device, device_ns, &force_n) == TENDON_OK)
            fprintf(out, "%llu,%.17g\n", tick, force_n);
        else
            fprintf(out, "%llu,\n", tick);
    }
    free(line);
    return status;
}

int main(int argc, char **argv) {
    if (argc < 3 || argc > 4) {
        fprintf(stderr, "usage: replay INSTANCE RECORDING.csv [OUT.csv]\n");
        return 2;
    }
    FILE *in = fopen(argv[2], "r");
    if (!in) {
        perror(argv[2]);
        return 2;
    }
    FILE *out = argc == 4 ? fopen(argv[3], "w") : stdout;
    if (!out) {
        perror(argv[3]);
        fclose(in);
        return 2;
    }
    tendon_device *device = NULL;
    int status;
    /* A replay drives no actuator: without the slew limit, force_at gives
     * tendond's command as it came, which tendon-replay writes too. */
    tendon_device_config config;
    tendon_device_config_default(&config);
    config.slew_limit_n_per_s = INFINITY;
    if (tendon_device_open("replay-c", argv[1], &config, &device) != TENDON_OK)
        status = fail("open");
    else if (wait_for_controller(device) != 0)
        status = 1;
    else
        status = replay(device, in, out);
    if (tendon_device_close(device) != TENDON_OK) status = fail("close");
    fclose(in);
    if (out != stdout && fclose(out) != 0) status = 1;
    return status;
}
