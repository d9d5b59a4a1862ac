#!/usr/bin/env bash
# tendon-latency without and with the bridge, alternating runs, so that the
# bridge's cost to the control loop shows side by side under the same load.
# With the bridge, the device side reads the benchmark's own instance on its
# own iceoryx2 root and a remote side mirrors it on a second root over Zenoh
# on loopback, as a watching host would.
# Usage: bridge/scripts/latency-with-bridge.sh [PAIRS] [DURATION_S] [BIN_DIR] [BRIDGE_BIN_DIR]
# (tendon-bridge is built by its own workspace: BRIDGE_BIN_DIR defaults to
# bridge/target/release, else BIN_DIR.)
# Prints one line per run: bridge, service misses, update p50/p99 [us], and
# how many statuses the remote side published.
set -euo pipefail
pairs=${1:-3}
duration_s=${2:-20}
bin=$(realpath "${3:-target/release}")
bridge_bin=${4:-bridge/target/release}
[ -x "$bridge_bin/tendon-bridge" ] || bridge_bin=$bin
bridge_bin=$(realpath "$bridge_bin")
for exe in tendon-latency tendond plant-sim; do
  [ -x "$bin/$exe" ] || { echo "no $bin/$exe: build it first" >&2; exit 2; }
done
[ -x "$bridge_bin/tendon-bridge" ] || { echo "no tendon-bridge: cargo build --release --manifest-path bridge/Cargo.toml" >&2; exit 2; }
work=$(mktemp -d /tmp/tendon-latbridge-XXXX)
trap 'rm -rf "$work"' EXIT

one_run() { # $1 = with|without, $2 = run number
  local out="$work/$1-$2" port pid bridges=()
  mkdir -p "$out"
  "$bin/tendon-latency" --duration-s "$duration_s" --floor-s 4 --out "$out" --json \
    >"$out/report.json" 2>"$out/latency.log" &
  pid=$!
  if [ "$1" = with ]; then
    port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
    # The benchmark's root, prefix and instance follow from its pid.
    "$bridge_bin/tendon-bridge" --side device --instance "latency$pid" \
      --iox2-root "/tmp/tendon-latency-$pid/" --iox2-prefix "iox2_lat${pid}_" \
      --listen "tcp/127.0.0.1:$port" --log-every-s 0 --json-summary "$out/device.json" \
      2>"$out/device.log" &
    bridges+=($!)
    "$bridge_bin/tendon-bridge" --side remote --instance "latency$pid" \
      --iox2-root "$work/remote-root-$2/" --iox2-prefix "iox2_latb${pid}_" \
      --connect "tcp/127.0.0.1:$port" --log-every-s 0 --json-summary "$out/remote.json" \
      2>"$out/remote.log" &
    bridges+=($!)
  fi
  wait "$pid" || { echo "tendon-latency failed: $(tail -3 "$out/latency.log")" >&2; }
  for b in "${bridges[@]}"; do kill -INT "$b" 2>/dev/null || true; done
  for b in "${bridges[@]}"; do wait "$b" || true; done
  python3 - "$1" "$out" <<'PY'
import json, sys, os
mode, out = sys.argv[1], sys.argv[2]
r = json.load(open(os.path.join(out, "report.json")))
u = r["stages"]["update"]
remote = "-"
p = os.path.join(out, "remote.json")
if os.path.exists(p):
    remote = json.load(open(p))["services"][0]["forwarded"]
print(f"{mode:8s} service_misses {r['deadline_misses_service']:3d} "
      f"update p50 {u['p50']:7.1f} p99 {u['p99']:7.1f} us  "
      f"host_stalls {r['host_stalls']['count']:3d}  statuses_across {remote}")
PY
}

for i in $(seq 1 "$pairs"); do
  one_run without "$i"
  one_run with "$i"
done
