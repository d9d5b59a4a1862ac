//! `tendond watch --json`: one JSON object per cycle, one line each.

use protocol::{PlantLink, TelemetryRecord};
use serde_json::{Value, json};

use crate::record::reject_name;

/// A float, or null when it is not finite (JSON has no NaN).
fn num(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// The record as one JSON line (no newline).
pub fn record_line(r: &TelemetryRecord) -> String {
    let s = &r.sample;
    let c = &r.command;
    let tick_ns = s.tick_due_mono_ns();
    let prediction: Vec<Value> = r.excitation_prediction.iter().map(|&u| num(u)).collect();
    json!({
        "cycles": r.cycles,
        "tick": s.tick,
        "sequence": s.sequence,
        "plant_session": s.plant_session,
        "plant_state": PlantLink::from_u8(r.plant_state).map(|p| p.as_str()),
        "plant_time_s": num(s.plant_time_s),
        "tendon_force_n": num(s.tendon_force_n),
        "threshold_n": num(r.threshold_n),
        "actuator_force_n": num(c.actuator_force_n),
        "controller_force_n": num(r.controller_force_n),
        "applied_actuator_force_n": num(s.applied_actuator_force_n),
        "mode": protocol::CommandMode::name_of(c.status),
        "flags": c.flags,
        "rejected": (r.rejected != 0).then(|| reject_name(r.rejected)),
        "reset_before": r.reset_before != 0,
        "deadline_missed": r.deadline_missed != 0,
        "mtu_length_m": num(s.mtu_length_m),
        "mtu_velocity_mps": num(s.mtu_velocity_mps),
        "activation": num(s.activation),
        "excitation": num(s.excitation),
        "predicted_peak_n": num(c.predicted_peak_n),
        "predicted_peak_after_s": num(c.predicted_peak_after_s),
        "horizon_steps": c.horizon_steps,
        "interior_point_iterations": c.interior_point_iterations,
        "update_ns": c.solve_time_ns,
        "wakeup_ns": r.wake_mono_ns.saturating_sub(s.publish_mono_ns),
        "tick_to_command_ns": c.publish_mono_ns.saturating_sub(tick_ns),
        "tick_mono_ns": s.tick_mono_ns,
        "command_publish_mono_ns": c.publish_mono_ns,
        "mass_estimate_kg": num(r.mass_estimate_kg),
        "excitation_prediction_rmse": num(r.excitation_prediction_rmse),
        "excitation_prediction_t0_s": num(r.excitation_prediction_t0_s),
        "excitation_prediction_dt_s": num(r.excitation_prediction_dt_s),
        "excitation_prediction": prediction,
        "expected_amplitude": num(r.expected_amplitude),
        "expected_period_s": num(r.expected_period_s),
        "deadline_misses": r.deadline_misses,
        "rejected_samples": r.rejected_samples,
        "fallbacks": r.fallbacks,
        "solver_failures": r.solver_failures,
        "telemetry_dropped": r.telemetry_dropped,
    })
    .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_one_json_object_with_nulls_for_nan() {
        let mut r = TelemetryRecord {
            cycles: 42,
            threshold_n: 3000.0,
            rejected: 7,
            excitation_prediction_rmse: f64::NAN,
            ..TelemetryRecord::default()
        };
        r.command.status = protocol::CommandMode::Assisting.into();
        r.sample.tick_mono_ns = 1_000;
        r.command.publish_mono_ns = 3_500;
        let line = record_line(&r);
        assert!(!line.contains('\n'));
        let v: Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["cycles"], 42);
        assert_eq!(v["threshold_n"], 3000.0);
        assert_eq!(v["mode"], "assisting");
        assert_eq!(v["rejected"], "stale");
        assert_eq!(v["tick_to_command_ns"], 2500);
        assert!(v["excitation_prediction_rmse"].is_null());
        assert_eq!(v["excitation_prediction"].as_array().unwrap().len(), 16);
    }
}
