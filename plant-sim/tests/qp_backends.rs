//! The two QP backends give the same closed loop: the offline lockstep loop of
//! `plant-sim simulate` on a condition that needs assistance, once with the
//! structured Riccati solver and once with Clarabel, the same hop by hop.

use control::{ControllerConfig, ControllerKind, QpSolver};
use model::{Model, Params};
use plant_sim::closed_loop::{ClosedLoopRun, ControllerSetup, run_closed_loop};
use plant_sim::simulate::{Condition, Simulation, Timing};

/// The plant's RK4 step and the service's 10 ms zero-order hold.
fn timing(plant: &Model) -> Timing {
    Timing {
        dt_s: plant.dt_s(),
        zoh_s: ControllerConfig::default().limits.zoh_s,
    }
}

/// The product's controller (predicted excitation, estimated mass) on
/// `qp_solver`, its QPs solved to `qp_tolerance`.
fn run(condition: Condition, qp_solver: QpSolver, qp_tolerance: f64) -> ClosedLoopRun {
    let beliefs = Params::default();
    let mut config = ControllerConfig::default();
    config.nmpc.qp_solver = qp_solver;
    config.nmpc.qp_tolerance = qp_tolerance;
    let setup = ControllerSetup {
        kind: ControllerKind::Nmpc,
        config,
        beliefs,
    };
    let plant = Model::new(&Params::default());
    let run = run_closed_loop(&plant, condition, timing(&plant), &setup, |_| {}, |_| {})
        .expect("a valid condition and controller");
    assert!(run.summary.failure.is_none());
    run
}

/// Both backends' hop peaks, after checking that each answered every QP itself.
fn both(condition: Condition, qp_tolerance: f64) -> (Vec<f64>, Vec<f64>) {
    let riccati = run(condition, QpSolver::Riccati, qp_tolerance);
    let clarabel = run(condition, QpSolver::Clarabel, qp_tolerance);
    for (name, r) in [("riccati ", &riccati), ("clarabel", &clarabel)] {
        eprintln!(
            "tolerance {qp_tolerance:e}: {name} {:.2?}, {} triggered, {} QP fallbacks, {} solver failures",
            r.summary.hop_peaks_n, r.triggered_updates, r.qp_fallbacks, r.solver_failures
        );
        assert_eq!(r.summary.hop_peaks_n.len(), condition.hops);
        assert_eq!(r.solver_failures, 0);
    }
    assert!(riccati.triggered_updates >= 20, "the NMPC assisted");
    assert_eq!(riccati.triggered_updates, clarabel.triggered_updates);
    // The structured solver answered every QP itself.
    assert_eq!(riccati.qp_fallbacks, 0);
    (riccati.summary.hop_peaks_n, clarabel.summary.hop_peaks_n)
}

fn assert_within(riccati: &[f64], clarabel: &[f64], hops: std::ops::Range<usize>, bound_n: f64) {
    for hop in hops {
        let (r, c) = (riccati[hop], clarabel[hop]);
        assert!(
            (r - c).abs() <= bound_n,
            "hop {}: Riccati {r:.2} N, Clarabel {c:.2} N",
            hop + 1
        );
    }
}

/// A = 1, T = 0.4 s (the paper's Fig. 6 condition): unassisted, every hop
/// from the second on exceeds the bound.
///
/// At the product's tolerance (`ControllerConfig::default()`) the hops that
/// need assistance agree within 1 N. The first hop (1.9 kN unassisted, far under the bound) is
/// lowered only by the tracking term, where the cost is flat in F_ac: there
/// each backend lands 2–4 N from the exact minimiser, so the two agree
/// within 5 N. Solved to 1e-7, every hop agrees within 1 N.
#[test]
fn riccati_and_clarabel_give_the_same_hop_peaks_within_1_n() {
    let condition = Condition::new(1.0, 0.4, 6);
    let plant = Model::new(&Params::default());
    let unassisted = Simulation::new(&plant, condition, timing(&plant))
        .unwrap()
        .run_open_loop(|_| {});
    let threshold_n = ControllerConfig::default().limits.threshold_n;
    assert!(unassisted.hop_peaks_n[0] < threshold_n);
    assert!(unassisted.hop_peaks_n[1..].iter().all(|p| *p > threshold_n));

    let product = ControllerConfig::default().nmpc.qp_tolerance;
    let (riccati, clarabel) = both(condition, product);
    assert_within(&riccati, &clarabel, 1..condition.hops, 1.0);
    assert_within(&riccati, &clarabel, 0..1, 5.0);

    let (riccati, clarabel) = both(condition, 1e-7);
    assert_within(&riccati, &clarabel, 0..condition.hops, 1.0);
}
