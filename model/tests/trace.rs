//! The whole reference trajectory of MODEL.md (A = 1, T = 0.4 s, two hops,
//! every 1 ms) to 0.1 %, so that a drift shows where it starts rather than
//! only in the hop peaks.

use model::{HalfSine, Model, Params};

/// The reference trace, copied from spec/ so that the project never reads spec/.
const TRACE: &str = include_str!("data/reference-trace-A1.00-T0.40.csv");

/// One row: t_s, excitation, activation, fiber_length_m, tendon_force_n, mtu_length_m, mtu_velocity_mps.
fn rows() -> Vec<[f64; 7]> {
    let mut lines = TRACE.lines();
    assert_eq!(
        lines.next(),
        Some(
            "t_s,excitation,activation,fiber_length_m,tendon_force_n,mtu_length_m,mtu_velocity_mps"
        )
    );
    lines
        .map(|line| {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            v.try_into().unwrap()
        })
        .collect()
}

#[test]
fn plant_follows_the_reference_trace_to_a_tenth_of_a_percent() {
    let model = Model::new(&Params::default());
    let excitation = HalfSine::new(1.0, 0.4);
    let rows = rows();
    assert_eq!(rows.len(), 801);
    // Columns that cross zero (activation from rest, MTU velocity) are compared
    // against 0.1 % of their range over the trace, the others relatively.
    let range = |c: usize| {
        let (lo, hi) = rows.iter().fold((f64::MAX, f64::MIN), |(lo, hi), r| {
            (lo.min(r[c]), hi.max(r[c]))
        });
        hi - lo
    };
    let (activation_range, velocity_range) = (range(2), range(6));
    let steps_per_row = (0.001 / model.dt_s()).round() as usize;
    let mut state = model.static_equilibrium();
    let mut step = 0usize;
    for row in &rows {
        while step < (row[0] * 1000.0).round() as usize * steps_per_row {
            let t = step as f64 * model.dt_s();
            state = model.rk4_step(&state, excitation.at(t), 0.0, model.dt_s());
            step += 1;
        }
        let t = step as f64 * model.dt_s();
        let tendon_force_n = model.tendon_force_of(&state);
        let checks = [
            (
                "excitation",
                excitation.at(t),
                row[1],
                1e-3 * row[1].abs() + 1e-9,
            ),
            (
                "activation",
                state.activation,
                row[2],
                1e-3 * activation_range,
            ),
            (
                "fiber_length_m",
                state.fiber_length_m,
                row[3],
                1e-3 * row[3],
            ),
            ("tendon_force_n", tendon_force_n, row[4], 1e-3 * row[4]),
            ("mtu_length_m", state.mtu_length_m, row[5], 1e-3 * row[5]),
            (
                "mtu_velocity_mps",
                state.mtu_velocity_mps,
                row[6],
                1e-3 * velocity_range,
            ),
        ];
        for (name, actual, expected, tolerance) in checks {
            assert!(
                (actual - expected).abs() <= tolerance,
                "t = {:.3} s: {name} = {actual}, reference {expected} (tolerance {tolerance:e})",
                row[0]
            );
        }
    }
}
