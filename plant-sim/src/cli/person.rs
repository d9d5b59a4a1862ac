//! The options of the varying person (PERSON.md) and of where the
//! controller's excitation and mass come from, shared by `simulate`, `run`
//! and `tendon-demo`.

use crate::person::Variation;
use clap::Args;
use control::{ExcitationSource, MassSource};

#[derive(Debug, Clone, Default, Args)]
pub struct PersonArgs {
    /// Hop-to-hop variability of the amplitude: A_k = A·(1 + cv·z_k), clamped to [0, 1].
    #[arg(
        long,
        value_name = "X",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub amplitude_cv: f64,
    /// Hop-to-hop variability of the period: T_k = T·clamp(1 + cv·w_k, 0.5, 1.5).
    #[arg(
        long,
        value_name = "X",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub period_cv: f64,
    /// Amplitude A2 after a change of pace (with --change-start-s and --change-end-s).
    #[arg(
        long,
        value_name = "A2",
        allow_negative_numbers = true,
        requires_all = ["change_start_s", "change_end_s"]
    )]
    pub amplitude_to: Option<f64>,
    /// Period T2 [s] after a change of pace (with --change-start-s and --change-end-s).
    #[arg(
        long,
        value_name = "T2",
        allow_negative_numbers = true,
        requires_all = ["change_start_s", "change_end_s"]
    )]
    pub period_to: Option<f64>,
    /// Start of the change of pace [s]: hops starting before it keep (A, T).
    #[arg(
        long,
        value_name = "S",
        allow_negative_numbers = true,
        requires = "change_end_s"
    )]
    pub change_start_s: Option<f64>,
    /// End of the change of pace [s]: hops starting after it have (A2, T2); linear in between.
    #[arg(
        long,
        value_name = "S",
        allow_negative_numbers = true,
        requires = "change_start_s"
    )]
    pub change_end_s: Option<f64>,
    /// The person stands still at the static equilibrium (u = 0) until this time [s].
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub start_s: f64,
    /// Standard deviation of the noise of the measured EMG envelope (per 1 kHz sample).
    #[arg(
        long,
        value_name = "X",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub emg_noise: f64,
    /// Delay of the measured EMG envelope behind the true excitation [ms].
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub emg_delay_ms: f64,
    /// Seed of every random draw of the run (hops and EMG noise).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
}

impl PersonArgs {
    /// The variation these options describe; `Condition::validate` checks it.
    pub fn variation(&self) -> Variation {
        Variation {
            amplitude_cv: self.amplitude_cv,
            period_cv: self.period_cv,
            amplitude_to: self.amplitude_to,
            period_to_s: self.period_to,
            change_start_s: self.change_start_s.unwrap_or(0.0),
            change_end_s: self.change_end_s.unwrap_or(0.0),
            start_s: self.start_s,
            emg_noise: self.emg_noise,
            emg_delay_ms: self.emg_delay_ms,
            seed: self.seed,
        }
    }

    /// The same options as command-line arguments, for a child process.
    pub fn to_args(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut push = |flag: &str, value: String| {
            out.push(format!("--{flag}"));
            out.push(value);
        };
        push("amplitude-cv", self.amplitude_cv.to_string());
        push("period-cv", self.period_cv.to_string());
        if let Some(a) = self.amplitude_to {
            push("amplitude-to", a.to_string());
        }
        if let Some(t) = self.period_to {
            push("period-to", t.to_string());
        }
        if let Some(s) = self.change_start_s {
            push("change-start-s", s.to_string());
        }
        if let Some(s) = self.change_end_s {
            push("change-end-s", s.to_string());
        }
        push("start-s", self.start_s.to_string());
        push("emg-noise", self.emg_noise.to_string());
        push("emg-delay-ms", self.emg_delay_ms.to_string());
        push("seed", self.seed.to_string());
        out
    }
}

/// `--excitation-source` and `--mass-source`.
#[derive(Debug, Clone, Args)]
pub struct SourceArgs {
    /// Where the controller's expected excitation comes from: predicted (from the measured samples alone), oracle (the person's true coming hops, the paper's protocol) or configured (a fixed half sine).
    #[arg(long, value_name = "SOURCE", default_value = "predicted")]
    pub excitation_source: ExcitationSource,
    /// Where the controller's body mass comes from: estimated from the samples, starting from --controller-mass, or configured (--controller-mass, never changed).
    #[arg(long, value_name = "SOURCE", default_value = "estimated")]
    pub mass_source: MassSource,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        person: PersonArgs,
        #[command(flatten)]
        sources: SourceArgs,
    }

    #[test]
    fn the_options_round_trip_through_a_child_command_line() {
        let cli = Cli::try_parse_from([
            "x",
            "--amplitude-cv",
            "0.1",
            "--period-to",
            "0.3",
            "--change-start-s",
            "2",
            "--change-end-s",
            "4",
            "--seed",
            "9",
            "--excitation-source",
            "oracle",
        ])
        .unwrap();
        assert_eq!(cli.sources.excitation_source, ExcitationSource::Oracle);
        assert_eq!(cli.sources.mass_source, MassSource::Estimated);
        let again =
            Cli::try_parse_from(std::iter::once("x".to_owned()).chain(cli.person.to_args()))
                .unwrap();
        assert_eq!(again.person.variation(), cli.person.variation());
        assert_eq!(again.person.variation().period_to_s, Some(0.3));
    }

    #[test]
    fn a_change_of_pace_needs_its_window() {
        assert!(Cli::try_parse_from(["x", "--period-to", "0.3"]).is_err());
        assert!(Cli::try_parse_from(["x", "--change-start-s", "1"]).is_err());
        assert!(Cli::try_parse_from(["x", "--excitation-source", "psychic"]).is_err());
    }
}
