/*
 * hostile.c: every misuse of the C ABI gets its error code and a message
 * that says what is wrong, and none crashes the process. Needs no tendond:
 * the link opens its services on a scratch iceoryx2 root and prefix
 * (TENDON_IOX2_ROOT, TENDON_IOX2_PREFIX, set by bindings/ci.sh).
 *
 *   hostile INSTANCE
 */
#define _POSIX_C_SOURCE 200809L
#include <tendon_device.h>

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures;
static int checks;

static const char *name(tendon_result r) { return tendon_result_name((int32_t)r); }

/* `got` is `want`, and (for a failure) this thread's message contains `needle`. */
static void expect(int line, const char *call, tendon_result got, tendon_result want,
                   const char *needle) {
    ++checks;
    const char *message = tendon_last_error();
    if (message == NULL) {
        fprintf(stderr, "hostile.c:%d: %s: tendon_last_error() is NULL\n", line, call);
        ++failures;
    } else if (got != want) {
        fprintf(stderr, "hostile.c:%d: %s returned %s, expected %s (last error: %s)\n", line, call,
                name(got), name(want), message);
        ++failures;
    } else if (needle != NULL && strstr(message, needle) == NULL) {
        fprintf(stderr, "hostile.c:%d: %s: message \"%s\" lacks \"%s\"\n", line, call, message,
                needle);
        ++failures;
    }
}

#define EXPECT(call, want, needle) expect(__LINE__, #call, (call), (want), (needle))

static tendon_measurement plausible(void) {
    return (tendon_measurement){
        .time_s = 0.0,
        .tendon_force_n = 1200.0,
        .mtu_length_m = 0.37,
        .mtu_velocity_mps = -0.05,
        .activation = 0.4,
        .excitation = 0.5,
        .applied_actuator_force_n = 0.0,
    };
}

static uint64_t published(const tendon_device *device) {
    tendon_counters c;
    EXPECT(tendon_device_counters(device, &c), TENDON_OK, NULL);
    return c.samples_published;
}

static void null_arguments(tendon_device *device) {
    tendon_measurement m = plausible();
    double force = 0.0;
    tendon_event event;
    tendon_counters counters;
    tendon_link_status status;
    bool present;
    tendon_device *out = (tendon_device *)&force;
    EXPECT(tendon_device_open(NULL, "x", NULL, &out), TENDON_E_ARGUMENT, "node_name is NULL");
    if (out != NULL) {
        fprintf(stderr, "hostile.c: a failed open must leave *out NULL\n");
        ++failures;
    }
    EXPECT(tendon_device_open("n", NULL, NULL, &out), TENDON_E_ARGUMENT, "instance is NULL");
    EXPECT(tendon_device_open("n", "x", NULL, NULL), TENDON_E_ARGUMENT, "out is NULL");
    EXPECT(tendon_device_config_default(NULL), TENDON_E_ARGUMENT, "out is NULL");
    EXPECT(tendon_device_publish(NULL, &m), TENDON_E_ARGUMENT, "device is NULL");
    EXPECT(tendon_device_publish(device, NULL), TENDON_E_ARGUMENT, "measurement is NULL");
    EXPECT(tendon_device_publish_at(NULL, &m, 0), TENDON_E_ARGUMENT, "device is NULL");
    EXPECT(tendon_device_publish_at(device, NULL, 0), TENDON_E_ARGUMENT, "measurement is NULL");
    EXPECT(tendon_device_wait_command(NULL, 1), TENDON_E_ARGUMENT, "device is NULL");
    EXPECT(tendon_device_force_now(NULL, &force), TENDON_E_ARGUMENT, "device is NULL");
    EXPECT(tendon_device_force_now(device, NULL), TENDON_E_ARGUMENT, "force_n is NULL");
    EXPECT(tendon_device_force_at(NULL, 0, &force), TENDON_E_ARGUMENT, "device is NULL");
    EXPECT(tendon_device_force_at(device, 0, NULL), TENDON_E_ARGUMENT, "force_n is NULL");
    EXPECT(tendon_device_next_event(NULL, &event), TENDON_E_ARGUMENT, "device is NULL");
    EXPECT(tendon_device_next_event(device, NULL), TENDON_E_ARGUMENT, "out is NULL");
    EXPECT(tendon_device_counters(NULL, &counters), TENDON_E_ARGUMENT, "device is NULL");
    EXPECT(tendon_device_counters(device, NULL), TENDON_E_ARGUMENT, "out is NULL");
    EXPECT(tendon_device_status(NULL, &status), TENDON_E_ARGUMENT, "device is NULL");
    EXPECT(tendon_device_status(device, NULL), TENDON_E_ARGUMENT, "out is NULL");
    EXPECT(tendon_device_controller_present(NULL, &present), TENDON_E_ARGUMENT, "device is NULL");
    EXPECT(tendon_device_controller_present(device, NULL), TENDON_E_ARGUMENT, "present is NULL");
    EXPECT(tendon_device_close(NULL), TENDON_OK, NULL);
    /* A pointer to something else than a handle of the library. */
    uint64_t not_a_handle[8] = {0};
    EXPECT(tendon_device_publish((tendon_device *)not_a_handle, &m), TENDON_E_ARGUMENT,
           "not a tendon_device handle");
    tendon_emg_envelope *envelope = (tendon_emg_envelope *)&force;
    double e;
    EXPECT(tendon_emg_envelope_new(1000.0, NULL, NULL), TENDON_E_ARGUMENT, "out is NULL");
    EXPECT(tendon_emg_settings_default(NULL), TENDON_E_ARGUMENT, "out is NULL");
    EXPECT(tendon_emg_envelope_push(NULL, 0.1, &e), TENDON_E_ARGUMENT, "envelope is NULL");
    EXPECT(tendon_emg_envelope_new(1000.0, NULL, &envelope), TENDON_OK, NULL);
    EXPECT(tendon_emg_envelope_push(envelope, 0.1, NULL), TENDON_E_ARGUMENT, "envelope_out is NULL");
    EXPECT(tendon_emg_envelope_free(envelope), TENDON_OK, NULL);
    EXPECT(tendon_emg_envelope_free(NULL), TENDON_OK, NULL);
    EXPECT(tendon_emg_envelope_reset(NULL), TENDON_E_ARGUMENT, "envelope is NULL");
}

/* Sets field `i` of `m` (in declaration order) to `v`; returns its name. */
static const char *set_field(tendon_measurement *m, int i, double v) {
    switch (i) {
        case 0: m->time_s = v; return "time_s";
        case 1: m->tendon_force_n = v; return "tendon_force_n";
        case 2: m->mtu_length_m = v; return "mtu_length_m";
        case 3: m->mtu_velocity_mps = v; return "mtu_velocity_mps";
        case 4: m->activation = v; return "activation";
        case 5: m->excitation = v; return "excitation";
        default: m->applied_actuator_force_n = v; return "applied_actuator_force_n";
    }
}

static void bad_measurements(tendon_device *device) {
    const double bad[] = {NAN, INFINITY, -INFINITY, -1.0e9, 1.0e9};
    uint64_t before = published(device);
    for (int field = 0; field < 7; ++field) {
        for (size_t b = 0; b < sizeof bad / sizeof bad[0]; ++b) {
            tendon_measurement m = plausible();
            const char *field_name = set_field(&m, field, bad[b]);
            char needle[64];
            snprintf(needle, sizeof needle, "`%s`", field_name);
            EXPECT(tendon_device_publish(device, &m), TENDON_E_ARGUMENT, needle);
            EXPECT(tendon_device_publish_at(device, &m, 1000000), TENDON_E_ARGUMENT, needle);
        }
    }
    tendon_measurement m = plausible();
    EXPECT(tendon_device_publish_at(device, &m, UINT64_MAX), TENDON_E_ARGUMENT, "device_ns");
    double force;
    EXPECT(tendon_device_force_at(device, UINT64_MAX, &force), TENDON_E_ARGUMENT, "device_ns");
    if (published(device) != before) {
        fprintf(stderr, "hostile.c: a refused measurement was published\n");
        ++failures;
    }
    /* The link still works after all that. */
    EXPECT(tendon_device_publish(device, &m), TENDON_OK, NULL);
    if (published(device) != before + 1) {
        fprintf(stderr, "hostile.c: a good measurement after bad ones was not published\n");
        ++failures;
    }
}

static void bad_configs(const char *instance) {
    tendon_device_config config;
    tendon_device *device = NULL;
    EXPECT(tendon_device_config_default(&config), TENDON_OK, NULL);
    if (config.struct_size != sizeof config || config.version != TENDON_DEVICE_CONFIG_VERSION) {
        fprintf(stderr, "hostile.c: tendon_device_config_default sets no size or version\n");
        ++failures;
    }
    tendon_device_config c = config;
    c.struct_size = (uint32_t)sizeof c - 8;
    EXPECT(tendon_device_open("hostile-config", instance, &c, &device), TENDON_E_VERSION, "struct_size");
    c.struct_size = (uint32_t)sizeof c + 8;
    EXPECT(tendon_device_open("hostile-config", instance, &c, &device), TENDON_E_VERSION, "struct_size");
    c = config;
    c.version = TENDON_DEVICE_CONFIG_VERSION + 1;
    EXPECT(tendon_device_open("hostile-config", instance, &c, &device), TENDON_E_VERSION, "version");
    c = config;
    c.samples_per_tick = 0;
    EXPECT(tendon_device_open("hostile-config", instance, &c, &device), TENDON_E_ARGUMENT, "samples_per_tick");
    c = config;
    c.sample_period_ns = UINT64_MAX;
    EXPECT(tendon_device_open("hostile-config", instance, &c, &device), TENDON_E_ARGUMENT, "samples_per_tick");
    c = config;
    c.command_limits.actuator_max_n = NAN;
    EXPECT(tendon_device_open("hostile-config", instance, &c, &device), TENDON_E_ARGUMENT, "actuator_max_n");
    EXPECT(tendon_device_open("hostile-config", "not a valid/instance", NULL, &device), TENDON_E_ARGUMENT,
           "not a valid/instance");
    EXPECT(tendon_device_open("hostile-config", "\xff\xfe", NULL, &device), TENDON_E_ARGUMENT, "UTF-8");
    if (device != NULL) {
        fprintf(stderr, "hostile.c: a refused open returned a handle\n");
        ++failures;
    }
}

struct intruder {
    tendon_device *device;
    int failures;
};

/* Every call on the link, each expected to return `want` with `why` in its message. */
static void every_call(tendon_device *device, tendon_result want, const char *why) {
    tendon_measurement m = plausible();
    double force;
    tendon_event event;
    tendon_counters counters;
    tendon_link_status status;
    bool present;
    EXPECT(tendon_device_publish(device, &m), want, why);
    EXPECT(tendon_device_publish_at(device, &m, 0), want, why);
    EXPECT(tendon_device_wait_command(device, 1), want, why);
    EXPECT(tendon_device_force_now(device, &force), want, why);
    EXPECT(tendon_device_force_at(device, 0, &force), want, why);
    EXPECT(tendon_device_next_event(device, &event), want, why);
    EXPECT(tendon_device_counters(device, &counters), want, why);
    EXPECT(tendon_device_status(device, &status), want, why);
    EXPECT(tendon_device_controller_present(device, &present), want, why);
    EXPECT(tendon_device_close(device), want, why);
}

/* Every call on the link from a thread that did not open it. */
static void *intrude(void *arg) {
    struct intruder *t = arg;
    every_call(t->device, TENDON_E_WRONG_THREAD, "other than the one that opened");
    return NULL;
}

static void wrong_thread(tendon_device *device) {
    struct intruder t = {.device = device};
    pthread_t thread;
    if (pthread_create(&thread, NULL, intrude, &t) != 0 || pthread_join(thread, NULL) != 0) {
        fprintf(stderr, "hostile.c: cannot run the other thread\n");
        ++failures;
    }
    /* Refused there, still the opener's here. */
    tendon_measurement m = plausible();
    EXPECT(tendon_device_publish(device, &m), TENDON_OK, NULL);
}

static void after_close(tendon_device *device) {
    EXPECT(tendon_device_close(device), TENDON_OK, NULL);
    every_call(device, TENDON_E_CLOSED, "closed");
}

static void envelope_misuse(void) {
    tendon_emg_settings s;
    tendon_emg_envelope *envelope = NULL;
    EXPECT(tendon_emg_settings_default(&s), TENDON_OK, NULL);
    if (s.high_pass_hz != 20.0 || s.low_pass_hz != 6.0 || s.mvc_mv != 0.798) {
        fprintf(stderr, "hostile.c: the default chain is not DEVICE.md's\n");
        ++failures;
    }
    EXPECT(tendon_emg_envelope_new(NAN, NULL, &envelope), TENDON_E_ARGUMENT, "sample_rate_hz");
    EXPECT(tendon_emg_envelope_new(-1.0, NULL, &envelope), TENDON_E_ARGUMENT, "sample_rate_hz");
    tendon_emg_settings bad = s;
    bad.high_pass_hz = 600.0;
    EXPECT(tendon_emg_envelope_new(1000.0, &bad, &envelope), TENDON_E_ARGUMENT, "high_pass_hz");
    bad = s;
    bad.low_pass_hz = NAN;
    EXPECT(tendon_emg_envelope_new(1000.0, &bad, &envelope), TENDON_E_ARGUMENT, "low_pass_hz");
    bad = s;
    bad.mvc_mv = 0.0;
    EXPECT(tendon_emg_envelope_new(1000.0, &bad, &envelope), TENDON_E_ARGUMENT, "mvc_mv");
    bad = s;
    bad.struct_size = 4;
    EXPECT(tendon_emg_envelope_new(1000.0, &bad, &envelope), TENDON_E_VERSION, "struct_size");
    bad = s;
    bad.version = 99;
    EXPECT(tendon_emg_envelope_new(1000.0, &bad, &envelope), TENDON_E_VERSION, "version");
    if (envelope != NULL) {
        fprintf(stderr, "hostile.c: a refused envelope was made\n");
        ++failures;
    }
    /* A refused raw sample leaves the state as it was: a twin fed only the
     * good samples gives the same envelope, bit for bit. */
    tendon_emg_envelope *twin = NULL;
    EXPECT(tendon_emg_envelope_new(2000.0, &s, &envelope), TENDON_OK, NULL);
    EXPECT(tendon_emg_envelope_new(2000.0, NULL, &twin), TENDON_OK, NULL);
    double a = -1.0, b = -2.0;
    for (int j = 0; j < 4000; ++j) {
        double raw = sin(j * 0.37) * (j % 400 < 150 ? 1.0 : 0.01);
        if (j % 97 == 0) {
            double untouched = 42.0;
            EXPECT(tendon_emg_envelope_push(envelope, j % 2 ? NAN : 1.0e300, &untouched),
                   TENDON_E_ARGUMENT, "raw_mv");
            if (untouched != 42.0) {
                fprintf(stderr, "hostile.c: a refused raw sample wrote an envelope\n");
                ++failures;
            }
        }
        EXPECT(tendon_emg_envelope_push(envelope, raw, &a), TENDON_OK, NULL);
        EXPECT(tendon_emg_envelope_push(twin, raw, &b), TENDON_OK, NULL);
        if (a != b || !(a >= 0.0 && a <= 1.0)) {
            fprintf(stderr, "hostile.c: envelope %.17g, twin %.17g at %d\n", a, b, j);
            ++failures;
            break;
        }
    }
    EXPECT(tendon_emg_envelope_free(envelope), TENDON_OK, NULL);
    EXPECT(tendon_emg_envelope_push(envelope, 0.1, &a), TENDON_E_CLOSED, "freed");
    EXPECT(tendon_emg_envelope_reset(envelope), TENDON_E_CLOSED, "freed");
    EXPECT(tendon_emg_envelope_free(envelope), TENDON_E_CLOSED, "freed");
    EXPECT(tendon_emg_envelope_free(twin), TENDON_OK, NULL);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: hostile INSTANCE\n");
        return 2;
    }
    if (tendon_last_error() == NULL || strcmp(tendon_last_error(), "") != 0) {
        fprintf(stderr, "hostile.c: before any failure the message must be \"\"\n");
        ++failures;
    }
    tendon_device *device = NULL;
    EXPECT(tendon_device_open("hostile", argv[1], NULL, &device), TENDON_OK, NULL);
    if (device == NULL) return 1;
    tendon_event event;
    EXPECT(tendon_device_next_event(device, &event), TENDON_E_EMPTY, NULL);
    EXPECT(tendon_device_wait_command(device, 1), TENDON_E_TIMEOUT, "no decision tick is open");
    null_arguments(device);
    bad_measurements(device);
    EXPECT(tendon_device_wait_command(device, 20), TENDON_E_TIMEOUT, "within 20 ms");
    bad_configs(argv[1]);
    wrong_thread(device);
    after_close(device);
    envelope_misuse();
    printf("hostile: %d checks, %d failed\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
