#!/usr/bin/env bash
# CI of the Python package tendon-device, a workspace of its own: format and
# lints of its Rust layer, then a fresh venv with the pinned test tools, the
# package installed from this folder as a lab installs it, and pytest (the
# envelope against SciPy, hostile use, both examples driving a real tendond
# against tendon-replay, a tendon-record session read with Python's mcap, a
# C3D file written by ezc3d and read back). Nothing of the main workspace's build can be
# reused (PyO3's macros need other features of syn, which every derive
# macro and so iceoryx2 depend on), so the package is built once, as a lab
# builds it: the release profile of bindings/python/Cargo.toml, into
# bindings/python/target.
# Usage: bindings/python/ci.sh   (after `cargo test --workspace`, or
#        `cargo build -p service -p tendon-replay -p recorder -p plant-sim`;
#        TENDON_BIN_DIR, default target/debug, holds those binaries)
set -euo pipefail
cd "$(dirname "$0")"
repo=$(realpath ../..)
export TENDON_BIN_DIR="${TENDON_BIN_DIR:-$repo/target/debug}"
step() { printf '\n== python: %s (%s)\n' "$1" "$(date +%H:%M:%S)"; }
started=$(date +%s)

work=$(mktemp -d /tmp/tendon-py-ci.XXXXXX)
pytest_pid=""
pytest_id=""

# Every process under pid $1, deepest first.
descendants() {
  local child
  for child in $(ps -o pid= --ppid "$1" 2>/dev/null); do
    descendants "$child"
    echo "$child"
  done
}

cleanup() {
  local status=$?
  # An interrupted pytest and what it started (a finished one has
  # stopped its own children), then its iceoryx2 sandboxes, which
  # tests/conftest.py names after its pid.
  if [[ -n "$pytest_pid" ]]; then
    for pid in $(descendants "$pytest_pid") "$pytest_pid"; do
      kill -KILL "$pid" 2>/dev/null || true
    done
    wait "$pytest_pid" 2>/dev/null || true
  fi
  if [[ -n "$pytest_id" ]]; then
    rm -f /dev/shm/iox2_py"${pytest_id}"x* 2>/dev/null || true
    rm -rf /tmp/tdpy-*-"${pytest_id}"x* 2>/dev/null || true
  fi
  rm -rf "$work"
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

for program in tendond tendon-replay tendon-record plant-sim tendon-probe; do
  if [[ ! -x "$TENDON_BIN_DIR/$program" ]]; then
    echo "python: $TENDON_BIN_DIR/$program not found (cargo build -p service -p tendon-replay -p recorder -p plant-sim -p integration-tests)" >&2
    exit 1
  fi
done

step "venv and pinned tools (requirements-ci.txt)"
t=$(date +%s)
python3 -m venv "$work/venv"
py="$work/venv/bin/python"
export PATH="$work/venv/bin:$PATH"  # maturin, for pip without build isolation
"$py" -m pip install --quiet --disable-pip-version-check -r requirements-ci.txt
tools_s=$(( $(date +%s) - t ))
export PYO3_PYTHON="$py"

step "cargo fmt --check"
cargo fmt --check
# Under .ci/run the build below is linted (clippy-driver as the workspace
# wrapper, TENDON_LINTS_IN_BUILD); a separate check would compile every
# dependency once more.
if [[ "${TENDON_LINTS_IN_BUILD:-}" != 1 ]]; then
  step "cargo clippy --all-targets -- -D warnings"
  cargo clippy --all-targets -- -D warnings
fi

# The lab's command, with the venv's pinned maturin (no build isolation).
step "pip install ./bindings/python"
t=$(date +%s)
"$py" -m pip install --quiet --disable-pip-version-check --no-build-isolation .
build_s=$(( $(date +%s) - t ))

step "pytest"
t=$(date +%s)
cd "$work"  # the installed package, not the source folder, is imported
set +e
# -rA: a line per test and its result, which the traceability matrix of
# .ci/run reads.
"$py" -m pytest -p no:cacheprovider -rA "$repo/bindings/python/tests" &
pytest_pid=$!
pytest_id=$(printf '%x' "$pytest_pid")
wait "$pytest_pid"
status=$?
pytest_pid=""
set -e
pytest_s=$(( $(date +%s) - t ))
if [[ $status -eq 5 ]]; then
  echo "python: pytest collected no tests" >&2
  exit 1
fi
if [[ $status -ne 0 ]]; then
  exit "$status"
fi

printf '\n== python: passed in %d s (tools %d s, build %d s, pytest %d s)\n' \
  "$(( $(date +%s) - started ))" "$tools_s" "$build_s" "$pytest_s"
