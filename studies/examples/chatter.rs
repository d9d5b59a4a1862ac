//! How smooth the NMPC's commands are on measurements alone (issue 26,
//! item 6): the actuator force's total variation per hop in predicted mode
//! against the oracle's, on the same person, with the peaks beside it.
//!
//! `cargo run --release -p studies --example chatter`
//!
//! Each flag changes the predicted-mode controller only, to compare remedies
//! on the same conditions: `-- --rate-weight W` sets w2,
//! `--release-rate R` the idle release rate [N/s], `--excitation-belief D`
//! eq. (11)'s d, `--slack-penalty P` the bound's penalty per newton. The
//! oracle keeps the defaults.

use control::{ControllerKind, ExcitationSource};
use model::{Model, Params};
use plant_sim::closed_loop::{ControllerSetup, run_closed_loop};
use plant_sim::person::Variation;
use plant_sim::simulate::{Condition, Timing};

const HOPS: usize = 14;
/// Hops from the third, as every peak statistic of the project.
const FIRST_HOP: usize = 2;

/// Median over hops of the total variation of the commanded force, the
/// largest hop peak, and the mean command.
struct Smoothness {
    tv_median_n: f64,
    peak_n: f64,
    mean_force_n: f64,
    triggered: u64,
}

fn run(condition: Condition, setup: &ControllerSetup) -> Smoothness {
    let params = Params::default();
    let plant = Model::new(&params);
    let timing = Timing {
        dt_s: params.integration.dt_s,
        zoh_s: setup.config.limits.zoh_s,
    };
    let mut applied = Vec::new();
    let run = run_closed_loop(
        &plant,
        condition,
        timing,
        setup,
        |s| applied.push((s.t_s, s.actuator_force_n)),
        |_| {},
    )
    .unwrap_or_else(|e| {
        eprintln!("chatter: {e}");
        std::process::exit(1)
    });
    let starts = &run.summary.hop_start_s;
    let mut tv = Vec::new();
    for k in FIRST_HOP..starts.len().saturating_sub(1) {
        let hop: Vec<f64> = applied
            .iter()
            .filter(|(t, _)| *t >= starts[k] && *t < starts[k + 1])
            .map(|(_, f)| *f)
            .collect();
        tv.push(hop.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>());
    }
    tv.sort_by(f64::total_cmp);
    Smoothness {
        tv_median_n: tv[tv.len() / 2],
        peak_n: run.summary.hop_peaks_n[FIRST_HOP..]
            .iter()
            .copied()
            .fold(0.0, f64::max),
        mean_force_n: run.summary.actuator_mean_n,
        triggered: run.triggered_updates,
    }
}

fn flag(name: &str) -> Option<f64> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| {
            v.parse().unwrap_or_else(|_| {
                eprintln!("chatter: {name} takes a number, not {v:?}");
                std::process::exit(2)
            })
        })
}

fn main() {
    let mut setup = ControllerSetup::reference(ControllerKind::Nmpc);
    if let Some(w) = flag("--rate-weight") {
        setup.config.weights.actuator_rate = w;
    }
    if let Some(r) = flag("--release-rate") {
        setup.config.release_rate_n_per_s = r;
    }
    if let Some(d) = flag("--excitation-belief") {
        setup.config.excitation_belief = d;
    }
    if let Some(d) = flag("--slack-penalty") {
        setup.config.nmpc.slack_penalty_per_n = d;
    }
    let mut conditions = vec![("steady A 1, T 0.4", Condition::new(1.0, 0.4, HOPS))];
    for (name, seed) in [
        ("varying, seed 1", 1),
        ("varying, seed 2", 2),
        ("varying, seed 3", 3),
    ] {
        conditions.push((
            name,
            Condition::new(1.0, 0.4, HOPS).with_variation(Variation::hard(seed)),
        ));
    }
    conditions.push((
        "varying A 0.9, T 0.6",
        Condition::new(0.9, 0.6, HOPS).with_variation(Variation::hard(11)),
    ));
    println!(
        "| condition | predicted TV/hop | oracle TV/hop | ratio | predicted peak | oracle peak | mean force predicted / oracle |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (name, condition) in conditions {
        let mut predicted = setup.clone();
        predicted.config.excitation_source = ExcitationSource::Predicted;
        let mut oracle = ControllerSetup::reference(ControllerKind::Nmpc);
        oracle.config.excitation_source = ExcitationSource::Oracle;
        let (p, o) = (run(condition, &predicted), run(condition, &oracle));
        println!(
            "| {name} | {:.0} N | {:.0} N | {:.2}× | {:.1} N | {:.1} N | {:.1} / {:.1} N ({} / {} triggered) |",
            p.tv_median_n,
            o.tv_median_n,
            p.tv_median_n / o.tv_median_n,
            p.peak_n,
            o.peak_n,
            p.mean_force_n,
            o.mean_force_n,
            p.triggered,
            o.triggered,
        );
    }
}
