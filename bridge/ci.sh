#!/usr/bin/env bash
# CI of tendon-bridge, its own workspace (zenoh stays out of the main one):
# format, lints and the tests, which start the release tendond and
# plant-sim. Builds into the main workspace's target folder, beside them;
# the test build leaves target/debug/tendon-bridge for verify.sh.
# Usage: bridge/ci.sh   (after `cargo build --release -p plant-sim -p service`)
set -euo pipefail
cd "$(dirname "$0")"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$(realpath ..)/target}"
export TENDON_BIN_DIR="${TENDON_BIN_DIR:-$CARGO_TARGET_DIR/release}"
step() { printf '\n== bridge: %s (%s)\n' "$1" "$(date +%H:%M:%S)"; }

step "cargo fmt --check"
cargo fmt --check
step "cargo clippy --all-targets -- -D warnings"
cargo clippy --all-targets -- -D warnings
step "cargo test"
cargo test
