//! The stages tendond measures itself, one latency histogram each
//! (`rt::histograms`: allocated once, recorded without allocation on the
//! control thread, exported off it). The plant measures command receipt.

pub use rt::histograms::{export_hgrm_files, summary_table};

/// The stages the service measures itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Stage {
    /// Sample publish stamp → control thread awake.
    Wakeup = 0,
    /// Around `Controller::update`, on the service's clock.
    Update = 1,
    /// Sample publish stamp → command about to be published.
    SampleToCommand = 2,
    /// Intended tick time → command about to be published (no coordinated omission).
    TickToCommand = 3,
}

impl Stage {
    pub const ALL: [Stage; 4] = [
        Stage::Wakeup,
        Stage::Update,
        Stage::SampleToCommand,
        Stage::TickToCommand,
    ];

    /// The key of the stage in the summary and the name of its `.hgrm` file.
    pub fn name(&self) -> &'static str {
        match self {
            Stage::Wakeup => "wakeup",
            Stage::Update => "update",
            Stage::SampleToCommand => "sample_to_command",
            Stage::TickToCommand => "tick_to_command",
        }
    }
}

impl rt::histograms::Stage for Stage {
    const ALL: &'static [Self] = &Stage::ALL;

    fn index(self) -> usize {
        self as usize
    }

    fn key(self) -> &'static str {
        self.name()
    }
}

/// One histogram per [`Stage`], in nanoseconds, 3 significant figures.
pub type StageHistograms = rt::histograms::StageHistograms<Stage>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_and_the_files_name_the_stages_as_the_summary_does() {
        let mut set = StageHistograms::new(1_000_000_000).unwrap();
        set.record(Stage::Update, 250_000);
        let table = summary_table(&set);
        let rows: Vec<&str> = table
            .lines()
            .skip(1)
            .filter_map(|l| l.split_whitespace().next())
            .collect();
        assert_eq!(
            rows,
            ["wakeup", "update", "sample_to_command", "tick_to_command"]
        );
        let dir = std::env::temp_dir().join(format!("tendond-hgrm-{}", std::process::id()));
        let paths = export_hgrm_files(&set, &dir, "tendond_").unwrap();
        assert!(paths[1].ends_with("tendond_update.hgrm"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
