//! `plant-sim`: see `plant_sim::cli`.

fn main() -> std::process::ExitCode {
    plant_sim::cli::main()
}
