//! Logs go to stderr, in colour only when stderr is a terminal: a file, a
//! pipe or the journal gets plain text without ANSI escape codes.

use std::io::IsTerminal;

/// Installs the subscriber; the level comes from RUST_LOG (default info).
pub fn init() {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .init();
}
