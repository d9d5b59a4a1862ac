#!/usr/bin/env bash
# CI of the C and C++ bindings against the real library and a real tendond:
# installs libtendon_device (from $TENDON_LIB_DIR, default target/debug, built
# if missing) into a scratch prefix, compiles the examples and tests with
# gcc/g++ through pkg-config (-Wall -Wextra -Werror), runs the hostile-use
# tests (shared and static library), then replays the recording through a
# fresh tendond with each example and checks that their commands equal
# tendon-replay's bit for bit.
# Usage: bindings/ci.sh   (after `cargo test --workspace`; TENDON_BIN_DIR
# holds tendond and tendon-replay, default target/debug)
set -euo pipefail
cd "$(dirname "$0")/.."
repo="$PWD"
target="${CARGO_TARGET_DIR:-$repo/target}"
bin_dir="${TENDON_BIN_DIR:-$target/debug}"
lib_dir="${TENDON_LIB_DIR:-$target/debug}"
recording="${TENDON_RECORDING:-$repo/bindings/data/session-1khz.csv}"
step() { printf '\n== bindings: %s (%s)\n' "$1" "$(date +%H:%M:%S)"; }

scratch="$(mktemp -d /tmp/tendon-bindings.XXXXXX)"
# A private iceoryx2 root and prefix: nothing here meets another run.
export TENDON_IOX2_ROOT="$scratch/iox2"
export TENDON_IOX2_PREFIX="iox2_b$$_"
pids=()
cleanup() {
  local status=$?
  for pid in "${pids[@]}"; do
    kill -TERM "$pid" 2>/dev/null || true
  done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  rm -rf "$scratch"
  rm -f /dev/shm/"$TENDON_IOX2_PREFIX"* 2>/dev/null || true
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# `cargo test --workspace` links the library's staticlib and cdylib into
# target/debug/deps without copying them up to target/debug; taking them
# from there (when they are the newer build) spares CI a second build of
# the dependencies under `cargo build -p`'s other feature set.
has_libs() { [[ -f "$1/libtendon_device.so" && -f "$1/libtendon_device.a" ]]; }
if [[ -z "${TENDON_LIB_DIR:-}" ]] && has_libs "$lib_dir/deps"; then
  if ! has_libs "$lib_dir" || [[ "$lib_dir/deps/libtendon_device.so" -nt "$lib_dir/libtendon_device.so" ]]; then
    lib_dir="$lib_dir/deps"
  fi
fi
if ! has_libs "$lib_dir"; then
  step "cargo build -p tendon-device-c"
  cargo build -p tendon-device-c
fi

step "install into a scratch prefix; pkg-config"
bindings/c/install.sh --from "$lib_dir" "$scratch/prefix"
export PKG_CONFIG_PATH="$scratch/prefix/lib/pkgconfig"
pkg-config --cflags --libs tendon_device

step "compile the examples and tests"
mkdir -p "$scratch/bin"
cflags=(-std=c11 -O2 -Wall -Wextra -Werror)
read -r -a pc <<<"$(pkg-config --cflags --libs tendon_device)"
gcc "${cflags[@]}" bindings/c/examples/replay.c "${pc[@]}" -o "$scratch/bin/replay_c"
gcc "${cflags[@]}" bindings/c/examples/fake_bus.c "${pc[@]}" -lm -o "$scratch/bin/fake_bus"
gcc "${cflags[@]}" bindings/c/tests/hostile.c "${pc[@]}" -pthread -lm -o "$scratch/bin/hostile"
gcc "${cflags[@]}" bindings/c/tests/same_commands.c -o "$scratch/bin/same_commands"
gcc "${cflags[@]}" bindings/c/tests/slew.c "${pc[@]}" -lm -o "$scratch/bin/slew"
g++ -std=c++17 -O2 -Wall -Wextra -Werror bindings/cpp/examples/replay.cpp "${pc[@]}" -o "$scratch/bin/replay_cpp"
# The same test against the static library: nothing of Rust needed at run time.
read -r -a pc_static <<<"$(pkg-config --cflags tendon_device)"
read -r -a libs_static <<<"$(pkg-config --static --libs tendon_device | sed "s|-ltendon_device|-l:libtendon_device.a|")"
gcc "${cflags[@]}" "${pc_static[@]}" bindings/c/tests/hostile.c "${libs_static[@]}" -pthread -lm \
  -o "$scratch/bin/hostile_static"

step "hostile use (shared library, then static)"
"$scratch/bin/hostile" "hostile-$$"
"$scratch/bin/hostile_static" "hostile-static-$$"

# One tendond for one example, as tendon-replay starts one for itself.
run_example() {
  local name="$1" instance="bind-$1-$$"
  "$bin_dir/tendond" --instance "$instance" --no-realtime --cpu -1 >"$scratch/tendond-$name.log" 2>&1 &
  local pid=$!
  pids+=("$pid")
  if ! "$scratch/bin/$name" "$instance" "$recording" "$scratch/$name.csv" 2>"$scratch/$name.err"; then
    echo "$name failed:" >&2
    tail -n 20 "$scratch/$name.err" "$scratch/tendond-$name.log" >&2
    return 1
  fi
  kill -TERM "$pid"
  wait "$pid" || { echo "tendond of $name did not stop cleanly" >&2; tail -n 20 "$scratch/tendond-$name.log" >&2; return 1; }
}

step "tendon-replay (its own tendond)"
TENDON_BIN_DIR="$bin_dir" "$bin_dir/tendon-replay" --trace "$recording" --out "$scratch/tendon-replay.csv" \
  --tendond-log "$scratch/tendond-replay.log"

for example in replay_c replay_cpp; do
  step "$example against a fresh tendond, compared with tendon-replay"
  run_example "$example"
  "$scratch/bin/same_commands" "$scratch/tendon-replay.csv" "$scratch/$example.csv"
done

step "fake_bus (paced at 1 kHz, raw EMG through the envelope) for 2 s against tendond"
"$bin_dir/tendond" --instance "bind-bus-$$" --no-realtime --cpu -1 >"$scratch/tendond-bus.log" 2>&1 &
pids+=("$!")
"$scratch/bin/fake_bus" "bind-bus-$$" 2

# A controller that steps to 1500 N at once: tendon-probe, named tendond so
# that the link's publisher policy admits it.
step "slew limit: a step to 1500 N at 20000 and at 5000 N/s"
cp "$bin_dir/tendon-probe" "$scratch/bin/tendond"
for rate in 20000 5000; do
  instance="bind-slew-$rate-$$"
  "$scratch/bin/tendond" publish-command --node-name tendond --instance "$instance" \
    --answer --force-n 1500 --hold-s 30 &
  probe=$!
  pids+=("$probe")
  "$scratch/bin/slew" "$instance" "$rate"
  kill -TERM "$probe"
  wait "$probe" || true
done

step "passed"
