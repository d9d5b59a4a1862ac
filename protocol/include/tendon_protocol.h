/*
 * tendon_protocol.h: the wire format of the tendon protocol (PROTOCOL_VERSION 2)
 * for C and C++ drivers that talk to tendond through iceoryx2's C or C++
 * bindings. Written once from protocol/src/messages.rs and checked against
 * it by protocol/tests/c_header.rs (every size, alignment and field offset).
 *
 * Each message travels on the publish-subscribe service
 * "{instance}/tendon/{sensor,command,profile,status,telemetry}" with the type name
 * below, a fixed size and the alignment below; each is paired with an event
 * service of the same name that wakes the receiver. Stamps are
 * CLOCK_MONOTONIC nanoseconds. See docs/drivers.md for the contract.
 */
#ifndef TENDON_PROTOCOL_H
#define TENDON_PROTOCOL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define TENDON_PROTOCOL_VERSION 2u

/* iceoryx2 type names (the payload's type details must carry them). */
#define TENDON_SENSOR_SAMPLE_TYPE_NAME "tendon.SensorSample.v2"
#define TENDON_ACTUATOR_COMMAND_TYPE_NAME "tendon.ActuatorCommand.v2"
#define TENDON_EXCITATION_PROFILE_TYPE_NAME "tendon.ExcitationProfile.v2"
#define TENDON_SERVICE_STATUS_TYPE_NAME "tendon.ServiceStatus.v2"
#define TENDON_TELEMETRY_RECORD_TYPE_NAME "tendon.TelemetryRecord.v2"

/* Service names are "{instance}/tendon/" followed by these. */
#define TENDON_SERVICE_SENSOR "tendon/sensor"
#define TENDON_SERVICE_COMMAND "tendon/command"
#define TENDON_SERVICE_PROFILE "tendon/profile"
#define TENDON_SERVICE_STATUS "tendon/status"
/* A stream without an event service: subscribers poll a buffer of 512. */
#define TENDON_SERVICE_TELEMETRY "tendon/telemetry"

/* Bits of tendon_actuator_command.flags. */
#define TENDON_COMMAND_TRIGGERED ((uint8_t)(1u << 0))
#define TENDON_COMMAND_SAMPLE_REJECTED ((uint8_t)(1u << 1))
#define TENDON_COMMAND_SHUTDOWN ((uint8_t)(1u << 2))
#define TENDON_COMMAND_CLAMPED ((uint8_t)(1u << 3))
#define TENDON_COMMAND_CATCH_UP ((uint8_t)(1u << 4))

/* tendon_actuator_command.status and tendon_service_status.last_mode. */
#define TENDON_MODE_IDLE 0u
#define TENDON_MODE_ASSISTING 1u
#define TENDON_MODE_DEGRADED 2u
#define TENDON_MODE_SHIFTED_PLAN 3u
#define TENDON_MODE_PD 4u
#define TENDON_MODE_ZERO 5u

/* tendon_sensor_sample.timeline: paced by CLOCK_MONOTONIC (judged by age),
   or the device's own timeline (lockstep: never judged by the wall clock). */
#define TENDON_TIMELINE_MONOTONIC 0u
#define TENDON_TIMELINE_DEVICE 1u

/* tendon_service_status.plant_state. */
#define TENDON_PLANT_WAITING 0u
#define TENDON_PLANT_CONNECTED 1u
#define TENDON_PLANT_LOST 2u

/* One device sample, every sample period (1 ms). Device -> tendond. */
typedef struct tendon_sensor_sample {
    uint32_t version;
    uint8_t is_decision_tick; /* 1 on the first sample of each 10 ms tick */
    uint8_t timeline;         /* TENDON_TIMELINE_MONOTONIC or TENDON_TIMELINE_DEVICE */
    uint8_t _reserved[2];
    uint64_t sequence;        /* 1, 2, 3, ... within one session */
    uint64_t plant_session;   /* new value for every device session, non-zero */
    uint64_t tick;            /* (sequence - 1) / samples_per_tick */
    uint64_t tick_mono_ns;    /* when tick k was due */
    uint64_t publish_mono_ns; /* just before publishing */
    double plant_time_s;
    double tendon_force_n;
    double mtu_length_m;
    double mtu_velocity_mps;
    double activation;  /* 0..1 */
    double excitation;  /* 0..1, the measured excitation (EMG envelope) */
    double applied_actuator_force_n;
} tendon_sensor_sample;

/* The answer to one decision-tick sample. tendond -> device. */
typedef struct tendon_actuator_command {
    uint32_t version;
    uint8_t status; /* TENDON_MODE_* */
    uint8_t flags;  /* TENDON_COMMAND_* bits */
    uint8_t _reserved[2];
    uint64_t answers_sequence;
    uint64_t plant_session;
    uint64_t tick;
    uint64_t sample_publish_mono_ns;
    uint64_t received_mono_ns;
    uint64_t publish_mono_ns;
    double actuator_force_n; /* hold over the next 10 ms */
    double predicted_peak_n;
    double predicted_peak_after_s;
    uint64_t solve_time_ns;
    uint32_t horizon_steps;
    uint32_t interior_point_iterations;
} tendon_actuator_command;

/* How many coming hops an excitation profile carries. */
#define TENDON_PROFILE_HOPS 4

/* One hop of the person's true excitation: u = amplitude * sin(2 pi (t - start) / period)
 * for the first half of the period, 0 for the second. */
typedef struct tendon_profile_hop {
    double start_plant_time_s;
    double amplitude;
    double period_s;
} tendon_profile_hop;

/* The paper's oracle excitation (simulation only; a device sends none):
 * the hop under way and the next ones, hops[0 .. hop_count). */
typedef struct tendon_excitation_profile {
    uint32_t version;
    uint32_t hop_count;
    uint64_t generation;
    uint64_t publish_mono_ns;
    double amplitude;
    double period_s;
    double start_plant_time_s;
    double excitation_belief_scale;
    tendon_profile_hop hops[TENDON_PROFILE_HOPS];
} tendon_excitation_profile;

/* tendond's health, once a second. tendond -> anyone. */
typedef struct tendon_service_status {
    uint32_t version;
    uint8_t plant_state; /* TENDON_PLANT_* */
    uint8_t controller_kind;
    uint8_t last_mode;
    uint8_t _reserved;
    uint64_t publish_mono_ns;
    uint64_t started_mono_ns;
    uint64_t cycles;
    uint64_t samples_received;
    uint64_t commands_published;
    uint64_t deadline_misses;
    uint64_t rejected_samples;
    uint64_t fallbacks;
    uint64_t solver_failures;
    uint64_t sensor_timeouts;
    uint64_t plant_lost_events;
    uint64_t plant_sessions;
    uint64_t p99_update_ns;
    uint64_t max_update_ns;
    uint64_t p99_wakeup_ns;
    uint32_t pid;
    uint32_t telemetry_dropped; /* telemetry records lost in tendond, saturating */
    double mass_estimate_kg;           /* the controller's body-mass estimate */
    double excitation_prediction_rmse; /* against the measured excitation */
} tendon_service_status;

#define TENDON_TELEMETRY_PREDICTION_POINTS 16

/* One answered decision tick, off tendond's control thread. tendond -> monitors. */
typedef struct tendon_telemetry_record {
    uint32_t version;
    uint8_t plant_state;     /* TENDON_PLANT_* */
    uint8_t rejected;        /* 0 accepted, else the sample's rejection code */
    uint8_t reset_before;    /* 1 if the controller was reset before this cycle */
    uint8_t deadline_missed; /* 1 if the command was later than one ZOH period */
    uint64_t wake_mono_ns;
    tendon_sensor_sample sample;     /* the sample answered */
    tendon_actuator_command command; /* the command published */
    double threshold_n;
    double controller_force_n; /* before the final clamp */
    double expected_amplitude;
    double expected_period_s;
    double expected_start_s;
    double mass_estimate_kg;
    double excitation_prediction_rmse;
    double excitation_prediction_t0_s;
    double excitation_prediction_dt_s;
    double excitation_prediction[TENDON_TELEMETRY_PREDICTION_POINTS];
    uint64_t cycles;
    uint64_t deadline_misses;
    uint64_t rejected_samples;
    uint64_t fallbacks;
    uint64_t solver_failures;
    uint64_t telemetry_dropped;
} tendon_telemetry_record;

#define TENDON_SENSOR_SAMPLE_SIZE 104u
#define TENDON_ACTUATOR_COMMAND_SIZE 96u
#define TENDON_PROFILE_HOP_SIZE 24u
#define TENDON_EXCITATION_PROFILE_SIZE 152u
#define TENDON_SERVICE_STATUS_SIZE 152u
#define TENDON_TELEMETRY_RECORD_SIZE 464u
/* Every message is 8-byte aligned. */
#define TENDON_MESSAGE_ALIGNMENT 8u

#ifdef __cplusplus
}
#define TENDON_STATIC_ASSERT(cond, msg) static_assert(cond, msg)
#else
#define TENDON_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#endif

TENDON_STATIC_ASSERT(sizeof(tendon_sensor_sample) == TENDON_SENSOR_SAMPLE_SIZE, "SensorSample size");
TENDON_STATIC_ASSERT(sizeof(tendon_actuator_command) == TENDON_ACTUATOR_COMMAND_SIZE, "ActuatorCommand size");
TENDON_STATIC_ASSERT(sizeof(tendon_profile_hop) == TENDON_PROFILE_HOP_SIZE, "ProfileHop size");
TENDON_STATIC_ASSERT(sizeof(tendon_excitation_profile) == TENDON_EXCITATION_PROFILE_SIZE, "ExcitationProfile size");
TENDON_STATIC_ASSERT(sizeof(tendon_service_status) == TENDON_SERVICE_STATUS_SIZE, "ServiceStatus size");
TENDON_STATIC_ASSERT(sizeof(tendon_telemetry_record) == TENDON_TELEMETRY_RECORD_SIZE, "TelemetryRecord size");

#endif /* TENDON_PROTOCOL_H */
