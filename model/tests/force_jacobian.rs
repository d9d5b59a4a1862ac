//! The hand-derived Jacobian of the force form against forward-mode dual
//! numbers, over the states a hop and its extremes visit: the toe and the
//! linear part of the tendon, slack and stretched fibres, the pennation floor.

use model::{ForceState, Model, Params};

fn relative_gap(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / b.abs().max(scale)
}

/// Compares rate and Jacobian; entries are scaled by their column's state
/// scale so that a near-zero entry is judged against the row's size.
fn worst_gap(model: &Model, x: &ForceState<f64>, activation: f64) -> f64 {
    let (rate, jacobian) = model.force_linearisation(x, activation);
    let (dual_rate, dual_jacobian) = model.dual_force_linearisation(x, activation);
    let scale = [
        model.max_isometric_force_n(),
        model.optimal_fiber_length_m(),
        model.max_velocity_mps(),
    ];
    let mut worst = 0.0f64;
    for r in 0..3 {
        worst = worst.max(relative_gap(rate[r], dual_rate[r], 1e-9));
        let row_size = (0..3)
            .map(|c| (dual_jacobian[r][c] * scale[c]).abs())
            .fold(1e-12, f64::max);
        for c in 0..3 {
            let gap = (jacobian[r][c] - dual_jacobian[r][c]).abs() * scale[c] / row_size;
            worst = worst.max(gap);
        }
    }
    worst
}

#[test]
fn the_hand_jacobian_matches_dual_numbers() {
    let model = Model::new(&Params::default());
    let rest = model.force_state_of(&model.static_equilibrium());
    let mut worst = (0.0f64, rest, 0.0);
    for force_n in [
        -50.0, 0.0, 1.0, 150.0, 400.0, 900.0, 1500.0, 2500.0, 3200.0, 4500.0,
    ] {
        for dl_m in [-0.03, -0.01, 0.0, 0.005, 0.015, 0.03] {
            for velocity_mps in [-0.4, -0.05, 0.0, 0.2] {
                for activation in [0.0, 0.01, 0.3, 1.0] {
                    let x = ForceState {
                        tendon_force_n: force_n,
                        mtu_length_m: rest.mtu_length_m + dl_m,
                        mtu_velocity_mps: velocity_mps,
                    };
                    let gap = worst_gap(&model, &x, activation);
                    assert!(gap.is_finite(), "{x:?} a={activation}");
                    if gap > worst.0 {
                        worst = (gap, x, activation);
                    }
                }
            }
        }
    }
    assert!(
        worst.0 < 1e-9,
        "worst relative gap {:e} at {:?}",
        worst.0,
        worst
    );
}

#[test]
fn the_hand_jacobian_matches_finite_differences() {
    let model = Model::new(&Params::default());
    let rest = model.force_state_of(&model.static_equilibrium());
    let x = ForceState {
        tendon_force_n: 1800.0,
        mtu_length_m: rest.mtu_length_m + 0.01,
        mtu_velocity_mps: -0.1,
    };
    let (_, jacobian) = model.force_linearisation(&x, 0.6);
    let steps = [1e-3, 1e-8, 1e-7];
    for c in 0..3 {
        let shifted = |h: f64| {
            let mut a = x.to_array();
            a[c] += h;
            model
                .force_derivative(&ForceState::from_array(a), 0.6, 0.0)
                .to_array()
        };
        let (up, down) = (shifted(steps[c]), shifted(-steps[c]));
        for r in 0..3 {
            let numeric = (up[r] - down[r]) / (2.0 * steps[c]);
            assert!(
                relative_gap(jacobian[r][c], numeric, 1e-6) < 1e-5,
                "∂f{r}/∂x{c}: {} vs {numeric}",
                jacobian[r][c]
            );
        }
    }
}

#[test]
fn the_toe_stiffness_from_the_force_matches_the_one_from_the_strain() {
    let tendon = Model::new(&Params::default()).tendon();
    for i in -10..=200 {
        let strain = i as f64 * tendon.toe_strain / 100.0;
        let force = tendon.force(strain);
        let (k, dk) = tendon.stiffness_and_slope_at_force(force);
        let (k_strain, dk_strain) = tendon.stiffness_and_slope(strain);
        assert!((k - k_strain).abs() <= 1e-12 * k_strain, "ε = {strain}");
        assert!(
            (dk - dk_strain).abs() <= 1e-10 * dk_strain.abs().max(k_strain),
            "ε = {strain}"
        );
    }
}
