#!/usr/bin/env bash
# Runs every fuzz target for MINUTES (default 10), two at a time, on its
# committed corpus (fuzz/corpus/<target>/), then minimises each corpus with
# `cargo fuzz cmin`. Needs nightly and cargo-fuzz 0.13.2:
#   cargo install cargo-fuzz --version 0.13.2 --locked
# A crash stops its target and leaves the input in fuzz/artifacts/<target>/;
# the script then exits 1. Logs: fuzz/logs/<target>.log.
set -euo pipefail

minutes="${1:-10}"
if ! [[ "$minutes" =~ ^[0-9]+$ ]] || [ "$minutes" -lt 1 ]; then
    echo "usage: fuzz/run.sh [MINUTES]   (a whole number, default 10)" >&2
    exit 2
fi
cd "$(dirname "$0")"
targets=(tendond_config model_params protocol_messages replay_recording replay_session calibrate_trace read_c3d read_storage)
# Safe Rust only: no sanitizer, so that the executions go to the checks.
fuzz=(cargo +nightly fuzz)
flags=(-s none)
mkdir -p logs

"${fuzz[@]}" build "${flags[@]}"

run_one() {
    local target="$1"
    mkdir -p "corpus/$target" "artifacts/$target"
    # -timeout: one input taking 20 s is a hang worth a report.
    "${fuzz[@]}" run "${flags[@]}" "$target" "corpus/$target" -- \
        -max_total_time=$((minutes * 60)) -timeout=20 -print_final_stats=1 \
        >"logs/$target.log" 2>&1
}

failed=0
for ((i = 0; i < ${#targets[@]}; i += 2)); do
    pids=()
    for target in "${targets[@]:i:2}"; do
        run_one "$target" &
        pids+=("$!")
    done
    for pid in "${pids[@]}"; do
        wait "$pid" || failed=1
    done
done

for target in "${targets[@]}"; do
    "${fuzz[@]}" cmin "${flags[@]}" "$target" "corpus/$target" >"logs/$target.cmin.log" 2>&1 || failed=1
    files=$(find "corpus/$target" -type f | wc -l)
    bytes=$(du -sb "corpus/$target" | cut -f1)
    # `|| true`: a log without these lines (a target that failed to start)
    # must not end the script under `set -e -o pipefail` before the others.
    stats=$(grep -E '^stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb)' \
        "logs/$target.log" | sed 's/^stat:://' | tr -s ' ' | tr '\n' ' ' || true)
    cov=$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "logs/$target.log" | tail -1 || true)
    echo "$target: $stats$cov; corpus after cmin: $files files, $bytes bytes"
done
if [ "$failed" -ne 0 ]; then
    echo "a target crashed or failed: see fuzz/logs/ and fuzz/artifacts/" >&2
    exit 1
fi
