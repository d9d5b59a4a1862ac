//! `tendon-study`: see `studies::cli`.

fn main() -> std::process::ExitCode {
    studies::cli::main()
}
