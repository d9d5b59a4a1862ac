#!/usr/bin/env bash
# CI of tendon-bridge, its own workspace (zenoh stays out of the main one):
# format, lints and the tests, which start the tendond and plant-sim of
# $TENDON_BIN_DIR (default: the main workspace's target/debug). Builds into
# the main workspace's target folder, beside them; the test build leaves
# target/debug/tendon-bridge for verify.sh.
# Usage: bridge/ci.sh   (after `cargo test --workspace` or `cargo build -p plant-sim -p service`)
set -euo pipefail
cd "$(dirname "$0")"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$(realpath ..)/target}"
export TENDON_BIN_DIR="${TENDON_BIN_DIR:-$CARGO_TARGET_DIR/debug}"
step() { printf '\n== bridge: %s (%s)\n' "$1" "$(date +%H:%M:%S)"; }

step "cargo fmt --check"
cargo fmt --check
# Under .ci/run the test build is linted (clippy-driver as the workspace
# wrapper, TENDON_LINTS_IN_BUILD), and covers every target the crate has;
# a separate check would compile zenoh once more.
if [[ "${TENDON_LINTS_IN_BUILD:-}" != 1 ]]; then
  step "cargo clippy --all-targets -- -D warnings"
  cargo clippy --all-targets -- -D warnings
fi
step "cargo test --all-targets"
cargo test --all-targets
