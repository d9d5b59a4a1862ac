#!/usr/bin/env bash
# Our NMPC and CasADi + IPOPT on the same recorded problems, in one run:
# makes the virtual environment with the pinned CasADi, builds, records the
# problems and times ours (tendon-peer export), solves them with IPOPT
# (ipopt_nmpc.py), scores both with one cost and writes the tables
# (tendon-peer report). Extra arguments go to `tendon-peer export`.
#
#   bench/peer/run.sh                       # the default comparison
#   bench/peer/run.sh --hops 2 --replays 5  # a quicker one
#
# Environment: PEER_OUT (default out/peer), PEER_CPU (core both solvers are
# pinned to, default 1), PEER_REPETITIONS (IPOPT solves per instance, default 3).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="${PEER_OUT:-$root/out/peer}"
casadi_version="3.8.2"
venv="$here/.venv"

if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import sys, casadi; sys.exit(casadi.__version__ != '$casadi_version')" 2>/dev/null; then
    "$venv/bin/pip" install --quiet "casadi==$casadi_version"
fi

cd "$root"
cargo build --release -p bench --bin tendon-peer
peer="$root/target/release/tendon-peer"
if [ -n "${CARGO_TARGET_DIR:-}" ]; then
    peer="$CARGO_TARGET_DIR/release/tendon-peer"
fi

# Both solvers on the same core, one thread each (MUMPS and BLAS too).
pin=()
if command -v taskset >/dev/null 2>&1; then
    pin=(taskset -c "${PEER_CPU:-1}")
fi
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1

"${pin[@]}" "$peer" export --out "$out" "$@"
"${pin[@]}" "$venv/bin/python" "$here/ipopt_nmpc.py" "$out/instances.json" "$out/ipopt.json" \
    --repetitions "${PEER_REPETITIONS:-3}"
"$peer" report --dir "$out" --md "$here/results.md" --csv "$here/results.csv"
