//! protocol/include/tendon_protocol.h against the Rust messages: a small C
//! program, compiled as C11 and as C++17 with the machine's compilers,
//! prints every size, alignment, field offset, type name and flag, and each
//! must equal Rust's.

use iceoryx2::prelude::ZeroCopySend;
use protocol::{
    ActuatorCommand, CommandMode, ExcitationProfile, ProfileHop, SensorSample, ServiceStatus,
    TelemetryRecord, command_flags,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// (C struct name, Rust size, Rust alignment, [(field, Rust offset)]).
type Layout = (&'static str, usize, usize, Vec<(&'static str, usize)>);

macro_rules! layout {
    ($rust:ty, $c:literal, [$($f:ident),* $(,)?]) => {
        (
            $c,
            core::mem::size_of::<$rust>(),
            core::mem::align_of::<$rust>(),
            vec![$((stringify!($f), core::mem::offset_of!($rust, $f))),*],
        )
    };
}

fn layouts() -> Vec<Layout> {
    vec![
        layout!(
            SensorSample,
            "tendon_sensor_sample",
            [
                version,
                is_decision_tick,
                timeline,
                _reserved,
                sequence,
                plant_session,
                tick,
                tick_mono_ns,
                publish_mono_ns,
                plant_time_s,
                tendon_force_n,
                mtu_length_m,
                mtu_velocity_mps,
                activation,
                excitation,
                applied_actuator_force_n,
            ]
        ),
        layout!(
            ActuatorCommand,
            "tendon_actuator_command",
            [
                version,
                status,
                flags,
                _reserved,
                answers_sequence,
                plant_session,
                tick,
                sample_publish_mono_ns,
                received_mono_ns,
                publish_mono_ns,
                actuator_force_n,
                predicted_peak_n,
                predicted_peak_after_s,
                solve_time_ns,
                horizon_steps,
                interior_point_iterations,
            ]
        ),
        layout!(
            ExcitationProfile,
            "tendon_excitation_profile",
            [
                version,
                hop_count,
                generation,
                publish_mono_ns,
                amplitude,
                period_s,
                start_plant_time_s,
                excitation_belief_scale,
                hops,
            ]
        ),
        layout!(
            ProfileHop,
            "tendon_profile_hop",
            [start_plant_time_s, amplitude, period_s]
        ),
        layout!(
            ServiceStatus,
            "tendon_service_status",
            [
                version,
                plant_state,
                controller_kind,
                last_mode,
                _reserved,
                publish_mono_ns,
                started_mono_ns,
                cycles,
                samples_received,
                commands_published,
                deadline_misses,
                rejected_samples,
                fallbacks,
                solver_failures,
                sensor_timeouts,
                plant_lost_events,
                plant_sessions,
                p99_update_ns,
                max_update_ns,
                p99_wakeup_ns,
                pid,
                telemetry_dropped,
                mass_estimate_kg,
                excitation_prediction_rmse,
            ]
        ),
        layout!(
            TelemetryRecord,
            "tendon_telemetry_record",
            [
                version,
                plant_state,
                rejected,
                reset_before,
                deadline_missed,
                wake_mono_ns,
                sample,
                command,
                threshold_n,
                controller_force_n,
                expected_amplitude,
                expected_period_s,
                expected_start_s,
                mass_estimate_kg,
                excitation_prediction_rmse,
                excitation_prediction_t0_s,
                excitation_prediction_dt_s,
                excitation_prediction,
                cycles,
                deadline_misses,
                rejected_samples,
                fallbacks,
                solver_failures,
                telemetry_dropped,
            ]
        ),
    ]
}

#[allow(unsafe_code)]
fn type_names() -> [(&'static str, &'static str); 5] {
    // SAFETY: `type_name` is only unsafe to implement, not to call.
    unsafe {
        [
            (
                "TENDON_SENSOR_SAMPLE_TYPE_NAME",
                <SensorSample as ZeroCopySend>::type_name(),
            ),
            (
                "TENDON_ACTUATOR_COMMAND_TYPE_NAME",
                <ActuatorCommand as ZeroCopySend>::type_name(),
            ),
            (
                "TENDON_EXCITATION_PROFILE_TYPE_NAME",
                <ExcitationProfile as ZeroCopySend>::type_name(),
            ),
            (
                "TENDON_SERVICE_STATUS_TYPE_NAME",
                <ServiceStatus as ZeroCopySend>::type_name(),
            ),
            (
                "TENDON_TELEMETRY_RECORD_TYPE_NAME",
                <TelemetryRecord as ZeroCopySend>::type_name(),
            ),
        ]
    }
}

/// The header's numbers for what a byte means: the command flags and the
/// modes of `status` and `last_mode`.
const FLAGS: [(&str, u8); 13] = [
    ("TENDON_TIMELINE_MONOTONIC", protocol::timeline::MONOTONIC),
    ("TENDON_TIMELINE_DEVICE", protocol::timeline::DEVICE),
    ("TENDON_COMMAND_TRIGGERED", command_flags::TRIGGERED),
    (
        "TENDON_COMMAND_SAMPLE_REJECTED",
        command_flags::SAMPLE_REJECTED,
    ),
    ("TENDON_COMMAND_SHUTDOWN", command_flags::SHUTDOWN),
    ("TENDON_COMMAND_CLAMPED", command_flags::CLAMPED),
    ("TENDON_COMMAND_CATCH_UP", command_flags::CATCH_UP),
    ("TENDON_MODE_IDLE", CommandMode::Idle as u8),
    ("TENDON_MODE_ASSISTING", CommandMode::Assisting as u8),
    ("TENDON_MODE_DEGRADED", CommandMode::Degraded as u8),
    (
        "TENDON_MODE_SHIFTED_PLAN",
        CommandMode::FallbackShiftedPlan as u8,
    ),
    ("TENDON_MODE_PD", CommandMode::FallbackPd as u8),
    ("TENDON_MODE_ZERO", CommandMode::FallbackZero as u8),
];

/// What Rust says, as `key value` lines keyed like the C program's output.
fn expected() -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    for (c, size, align, fields) in layouts() {
        m.insert(format!("{c} size"), size.to_string());
        m.insert(format!("{c} align"), align.to_string());
        for (f, off) in fields {
            m.insert(format!("{c}.{f}"), off.to_string());
        }
    }
    for (k, v) in type_names() {
        m.insert(k.to_owned(), v.to_owned());
    }
    for (k, v) in FLAGS {
        m.insert(k.to_owned(), v.to_string());
    }
    m.insert(
        "TENDON_PROTOCOL_VERSION".into(),
        protocol::PROTOCOL_VERSION.to_string(),
    );
    m
}

/// The C program that prints the header's view of the same keys.
fn c_program() -> String {
    let mut body = String::new();
    for (c, _, _, fields) in layouts() {
        body += &format!("    S({c});\n");
        for (f, _) in fields {
            body += &format!("    F({c}, {f});\n");
        }
    }
    for (k, _) in type_names() {
        body += &format!("    printf(\"{k} %s\\n\", {k});\n");
    }
    for (k, _) in FLAGS {
        body += &format!("    printf(\"{k} %u\\n\", (unsigned){k});\n");
    }
    body += "    printf(\"TENDON_PROTOCOL_VERSION %u\\n\", (unsigned)TENDON_PROTOCOL_VERSION);\n";
    format!(
        r#"#include <stddef.h>
#include <stdio.h>
#include "tendon_protocol.h"
#ifdef __cplusplus
#define ALIGN_OF(t) alignof(t)
#else
#define ALIGN_OF(t) _Alignof(t)
#endif
#define S(s) printf(#s " size %zu\n" #s " align %zu\n", sizeof(s), (size_t)ALIGN_OF(s))
#define F(s, f) printf(#s "." #f " %zu\n", offsetof(s, f))
int main(void) {{
{body}    return 0;
}}
"#
    )
}

fn scratch_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tendon-c-header-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Compiles `src` with `compiler args`, runs it and parses its `key value` lines.
fn compile_and_run(
    compiler: &str,
    args: &[&str],
    src: &Path,
    exe: &Path,
) -> BTreeMap<String, String> {
    let include = Path::new(env!("CARGO_MANIFEST_DIR")).join("include");
    let out = Command::new(compiler)
        .args(args)
        .arg("-I")
        .arg(&include)
        .arg(src)
        .arg("-o")
        .arg(exe)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {compiler}: {e}"));
    assert!(
        out.status.success(),
        "{compiler} {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(exe).output().expect("run the C program");
    assert!(run.status.success());
    String::from_utf8(run.stdout)
        .expect("utf-8")
        .lines()
        .map(|l| {
            let (k, v) = l.rsplit_once(' ').expect("key value");
            (k.to_owned(), v.to_owned())
        })
        .collect()
}

#[test]
fn the_c_header_has_the_rust_layout_in_c11_and_cpp17() {
    let dir = scratch_dir();
    let src = dir.join("layout.c");
    std::fs::write(&src, c_program()).expect("write the C program");
    let want = expected();
    let c = compile_and_run(
        "gcc",
        &["-std=c11", "-Wall", "-Wextra", "-Werror"],
        &src,
        &dir.join("layout-c"),
    );
    assert_eq!(c, want, "C11 view of tendon_protocol.h");
    let cpp = compile_and_run(
        "g++",
        &["-std=c++17", "-Wall", "-Wextra", "-Werror", "-x", "c++"],
        &src,
        &dir.join("layout-cpp"),
    );
    assert_eq!(cpp, want, "C++17 view of tendon_protocol.h");
    let _ = std::fs::remove_dir_all(&dir);
}
