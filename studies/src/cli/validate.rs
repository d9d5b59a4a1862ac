//! `tendon-study validate-model`: the evidence of the paper's section III.A on this plant.

use super::{CliError, PlantArgs};
use crate::validate::{self, figure, report};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct ValidateArgs {
    /// Folder for validation.md and validation.png (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Hops per hopping condition of the force-velocity comparison.
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub hops: usize,
    #[command(flatten)]
    pub plant: PlantArgs,
}

pub fn run(args: &ValidateArgs) -> Result<(), CliError> {
    let plant = args.plant.load()?;
    std::fs::create_dir_all(&args.out).map_err(CliError::io(&args.out))?;
    let study = validate::run_study(&plant.model, plant.timing, args.hops)?;
    let md_path = args.out.join("validation.md");
    let png_path = args.out.join("validation.png");
    let text = report::markdown(&study, &plant.model, "validation.png");
    std::fs::write(&md_path, &text).map_err(CliError::io(&md_path))?;
    figure::draw(&png_path, &study, plant.limits.threshold_n)?;
    print!("{}", report::console(&study));
    println!("wrote {} and {}", md_path.display(), png_path.display());
    Ok(())
}
