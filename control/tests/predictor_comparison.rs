//! The comparison of the excitation sources and predictors on the same runs
//! (docs/excitation-prediction.md): `cargo test -p control --release --test
//! predictor_comparison -- --ignored --nocapture` prints the table.

mod common;

use control::{ControllerConfig, ControllerKind, ExcitationPredictorKind, ExcitationSource};
use model::PersonConfig;

struct Case {
    name: &'static str,
    person: fn(u64) -> PersonConfig,
    plant_kg: f64,
    /// Hops skipped by the statistics.
    skip: usize,
}

fn cases() -> [Case; 4] {
    [
        Case {
            name: "A 1.0, T 0.4",
            person: |seed| common::varying(1.0, 0.4, seed),
            plant_kg: 35.0,
            skip: 2,
        },
        Case {
            name: "A 0.7, T 0.5",
            person: |seed| common::varying(0.7, 0.5, seed),
            plant_kg: 35.0,
            skip: 2,
        },
        Case {
            name: "T 0.7 → 0.4 over [2, 4] s",
            person: |seed| common::speeding_up(common::varying(1.0, 0.7, seed)),
            plant_kg: 35.0,
            skip: 2,
        },
        Case {
            name: "A 1.0, T 0.4, plant +40 %",
            person: |seed| common::varying(1.0, 0.4, seed),
            plant_kg: 49.0,
            skip: 3,
        },
    ]
}

#[test]
#[ignore]
fn comparison_table() {
    let seeds: Vec<u64> = (101..=105).collect();
    let sources = [
        (
            "oracle",
            ExcitationSource::Oracle,
            ExcitationPredictorKind::Template,
        ),
        (
            "predicted: template",
            ExcitationSource::Predicted,
            ExcitationPredictorKind::Template,
        ),
        (
            "predicted: oscillator",
            ExcitationSource::Predicted,
            ExcitationPredictorKind::Oscillator,
        ),
        (
            "configured",
            ExcitationSource::Configured,
            ExcitationPredictorKind::Template,
        ),
    ];
    println!(
        "| condition | source | max peak [N] | median peak [N] | mean F_ac [N] | prediction RMSE |"
    );
    println!("|---|---|---|---|---|---|");
    for case in cases() {
        for (name, source, kind) in sources {
            let config = ControllerConfig {
                excitation_source: source,
                excitation_predictor: kind,
                ..ControllerConfig::default()
            };
            let (mut peaks, mut mean_n, mut rmse) = (Vec::new(), 0.0, 0.0);
            for &seed in &seeds {
                let run = common::person_loop(
                    ControllerKind::Nmpc,
                    &config,
                    &(case.person)(seed),
                    case.plant_kg,
                    35.0,
                    8.0,
                );
                peaks.extend(run.hop_peaks_n.iter().skip(case.skip).copied());
                mean_n += run.mean_actuator_between(0.0, 1e9) / seeds.len() as f64;
                rmse += run.excitation_prediction_rmse / seeds.len() as f64;
            }
            peaks.sort_by(f64::total_cmp);
            println!(
                "| {} | {name} | {:.1} | {:.1} | {mean_n:.1} | {rmse:.3} |",
                case.name,
                peaks[peaks.len() - 1],
                peaks[peaks.len() / 2],
            );
        }
    }
}
