#!/usr/bin/env bash
# The C ABI's cost beside the Rust link's, in one run: abi_timing (C, through
# libtendon_device.so) and link_timing (Rust, DeviceLink and Envelope
# directly), alternated ROUNDS times, each timing CALLS calls one by one.
# Prints, per call, the median over the rounds of each round's median and
# p99 [ns], and the C ABI's extra cost. Prints figures; asserts nothing.
#
# Usage: bindings/c/bench/run.sh [PROFILE]   (ffi, the default: the release
#        build with panic = "unwind" that install.sh installs; or dev)
# Env: ROUNDS (5), CALLS (100000).
set -euo pipefail
cd "$(dirname "$0")/../../.."
profile="${1:-ffi}"
rounds="${ROUNDS:-5}"
calls="${CALLS:-100000}"
target="${CARGO_TARGET_DIR:-$PWD/target}"
dir="$target/$([[ $profile == dev ]] && echo debug || echo "$profile")"
cargo build --profile "$profile" -p tendon-device-c --lib --example link_timing

scratch="$(mktemp -d /tmp/tendon-abi-bench.XXXXXX)"
export TENDON_IOX2_ROOT="$scratch/iox2"
export TENDON_IOX2_PREFIX="iox2_ab$$_"
cleanup() {
  rm -rf "$scratch"
  rm -f /dev/shm/"$TENDON_IOX2_PREFIX"* 2>/dev/null || true
}
trap cleanup EXIT

bindings/c/install.sh --from "$dir" "$scratch/prefix" >/dev/null
export PKG_CONFIG_PATH="$scratch/prefix/lib/pkgconfig"
read -r -a pc <<<"$(pkg-config --cflags --libs tendon_device)"
gcc -std=c11 -O2 -Wall -Wextra -Werror bindings/c/bench/abi_timing.c "${pc[@]}" -lm -o "$scratch/abi_timing"

for round in $(seq "$rounds"); do
  "$scratch/abi_timing" "abi-c-$$-$round" "$calls" | sed "s/^/c /"
  "$dir/examples/link_timing" "abi-r-$$-$round" "$calls" | sed "s/^/rust /"
done >"$scratch/figures"

echo "profile $profile, $rounds rounds of $calls calls each, timed one by one (clock_gettime pair included)"
awk '
  { key = $1 " " $2; n[key]++; med[key, n[key]] = $4; p99[key, n[key]] = $5; ops[$2] = 1 }
  function middle(a, key, k, i, j, t, v) {
    k = n[key]
    for (i = 1; i <= k; i++) v[i] = a[key, i]
    for (i = 1; i <= k; i++) for (j = i + 1; j <= k; j++) if (v[j] < v[i]) { t = v[i]; v[i] = v[j]; v[j] = t }
    return v[int((k + 1) / 2)]
  }
  END {
    printf "%-14s %10s %10s %10s %10s %12s %12s\n", "call", "C med", "Rust med", "C p99", "Rust p99", "extra med", "extra p99"
    split("publish force_now envelope_push clock_pair", order, " ")
    for (o = 1; o <= 4; o++) {
      op = order[o]
      cm = middle(med, "c " op); rm = middle(med, "rust " op)
      cp = middle(p99, "c " op); rp = middle(p99, "rust " op)
      printf "%-14s %10d %10d %10d %10d %12d %12d\n", op, cm, rm, cp, rp, cm - rm, cp - rp
    }
  }' "$scratch/figures"
