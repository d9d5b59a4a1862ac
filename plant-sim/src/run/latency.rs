//! The stages of the plant's latency histograms (one histogram per stage,
//! in nanoseconds, from `rt::histograms`: allocated once, recorded without
//! allocation on the per-sample path).

/// The stages of one decision tick, in the order a tick goes through them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Stage {
    /// Intended sample time → the plant published it (the plant's own wake-up).
    SamplePublish,
    /// Sample published → the controller took it (from the command's stamps).
    SensorToController,
    /// The controller took the sample → it published the command.
    ControlUpdate,
    /// Command published → the plant has it.
    CommandToPlant,
    /// Intended tick time → the plant has the command answering it.
    EndToEnd,
}

impl Stage {
    pub const ALL: [Stage; 5] = [
        Stage::SamplePublish,
        Stage::SensorToController,
        Stage::ControlUpdate,
        Stage::CommandToPlant,
        Stage::EndToEnd,
    ];

    /// The key of the stage in summaries and the name of its .hgrm file.
    pub fn key(&self) -> &'static str {
        match self {
            Stage::SamplePublish => "sample_publish",
            Stage::SensorToController => "sensor_to_controller",
            Stage::ControlUpdate => "control_update",
            Stage::CommandToPlant => "command_to_plant",
            Stage::EndToEnd => "end_to_end",
        }
    }

    /// What the stage measures, for tables.
    pub fn label(&self) -> &'static str {
        match self {
            Stage::SamplePublish => "tick due → sample published",
            Stage::SensorToController => "sample published → controller has it",
            Stage::ControlUpdate => "controller has it → command published",
            Stage::CommandToPlant => "command published → plant has it",
            Stage::EndToEnd => "tick due → plant has the command",
        }
    }
}

impl rt::histograms::Stage for Stage {
    const ALL: &'static [Self] = &Stage::ALL;

    fn index(self) -> usize {
        self as usize
    }

    fn key(self) -> &'static str {
        Stage::key(&self)
    }
}

/// One histogram per stage of the plant, 1 ns ..= 100 s.
pub type StageHistograms = rt::histograms::StageHistograms<Stage>;

#[cfg(test)]
mod tests {
    use super::*;
    use rt::histograms::{Percentiles, Stage as _};

    #[test]
    fn every_stage_has_its_own_histogram_in_all_order() {
        for (i, stage) in Stage::ALL.iter().enumerate() {
            assert_eq!(stage.index(), i);
        }
    }

    #[test]
    fn percentiles_are_in_microseconds() {
        let mut h = StageHistograms::default();
        for v in 1..=1000u64 {
            h.record(Stage::CommandToPlant, v * 1_000);
        }
        let p = Percentiles::of(h.get(Stage::CommandToPlant));
        assert_eq!(p.count, 1000);
        assert!((p.p50 - 500.0).abs() < 1.0, "{}", p.p50);
        assert!((p.max - 1000.0).abs() < 1.0, "{}", p.max);
        assert_eq!(Percentiles::of(h.get(Stage::EndToEnd)).count, 0);
    }
}
