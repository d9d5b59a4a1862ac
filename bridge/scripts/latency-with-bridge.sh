#!/usr/bin/env bash
# tendon-latency without and with a live view and the bridge, alternating
# runs, so that their cost to the control loop shows side by side under the
# same load. "With": tendon-latency runs `tendond watch` beside its measured
# run (the dashboard in a detached tmux session, or --json without tmux;
# VIEW=json|dashboard chooses), the device side of the bridge reads the
# benchmark's own instance on its own iceoryx2 root (status and every
# telemetry record), and a remote side mirrors it on a second root over
# Zenoh on loopback, as a watching host would.
# Usage: bridge/scripts/latency-with-bridge.sh [PAIRS] [DURATION_S] [BIN_DIR] [BRIDGE_BIN_DIR]
# BIN_DIR (default target/release) holds tendon-latency, tendond and
# plant-sim; BRIDGE_BIN_DIR holds tendon-bridge (default
# bridge/target/release, else BIN_DIR: bridge/ci.sh and a build with
# CARGO_TARGET_DIR=target put it beside the others).
# Prints one line per run (update p50/p99 [us], the p99 without the ticks a
# host stall overlapped, service misses, host stalls, statuses and telemetry
# records the remote side published), then a Markdown table of the runs
# with the medians and the ratios with/without. Host stalls pause the whole
# machine and do not come from the view or the bridge; when they are many,
# the p99 without them is the one that shows what the two cost the loop.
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
view=${VIEW:-$(command -v tmux >/dev/null && echo dashboard || echo json)}
case "$view" in json|dashboard) ;; *) echo "VIEW must be json or dashboard" >&2; exit 2 ;; esac
work=$(mktemp -d /tmp/tendon-latbridge-XXXX)
trap 'rm -rf "$work"' EXIT
echo "# $(date -u +%FT%TZ) $(nproc) CPUs, load $(cut -d' ' -f1-3 /proc/loadavg); view $view; $pairs pairs x $duration_s s"

one_run() { # $1 = with|without, $2 = run number
  local out="$work/$1-$2" port pid bridges=() watch=()
  mkdir -p "$out"
  [ "$1" = with ] && watch=(--watch "$view")
  "$bin/tendon-latency" --duration-s "$duration_s" --floor-s 4 --out "$out" --json \
    --bin-dir "$bin" "${watch[@]}" >"$out/report.json" 2>"$out/latency.log" &
  pid=$!
  if [ "$1" = with ]; then
    # As deploy/systemd/tendon-bridge.service places it: off tendond's core
    # (the plant's core 0 here), at nice 10.
    local pin=()
    command -v taskset >/dev/null && pin=(taskset -c 0 nice -n 10)
    port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
    # The benchmark's root, prefix and instance follow from its pid.
    "${pin[@]}" "$bridge_bin/tendon-bridge" --side device --instance "latency$pid" \
      --iox2-root "/tmp/tendon-latency-$pid/" --iox2-prefix "iox2_lat${pid}_" \
      --listen "tcp/127.0.0.1:$port" --log-every-s 0 --json-summary "$out/device.json" \
      2>"$out/device.log" &
    bridges+=($!)
    "${pin[@]}" "$bridge_bin/tendon-bridge" --side remote --instance "latency$pid" \
      --iox2-root "$work/remote-root-$2/" --iox2-prefix "iox2_latb${pid}_" \
      --connect "tcp/127.0.0.1:$port" --log-every-s 0 --json-summary "$out/remote.json" \
      2>"$out/remote.log" &
    bridges+=($!)
  fi
  wait "$pid" || { echo "tendon-latency failed: $(tail -3 "$out/latency.log")" >&2; }
  for b in "${bridges[@]}"; do kill -INT "$b" 2>/dev/null || true; done
  for b in "${bridges[@]}"; do wait "$b" || true; done
  # iceoryx2 leaves a prefix's node counter in /dev/shm after the prefix's
  # last node ends; the remote root's prefix is this script's own.
  rm -f "/dev/shm/iox2_latb${pid}_"*
  python3 - "$1" "$2" "$out" "$work/runs.jsonl" <<'PY'
import json, sys, os
mode, i, out, runs = sys.argv[1:5]
r = json.load(open(os.path.join(out, "report.json")))
u = r["stages"]["update"]
across = {"status": "-", "telemetry": "-"}
p = os.path.join(out, "remote.json")
if os.path.exists(p):
    for s in json.load(open(p))["services"]:
        across[s["service"].rsplit("/", 1)[-1]] = s["forwarded"]
quiet = r["stages"]["update_no_host_stall"]
row = dict(mode=mode, run=int(i), p50=u["p50"], p99=u["p99"], p99_quiet=quiet["p99"],
           misses=r["deadline_misses_service"], stalls=r["host_stalls"]["count"],
           load=r.get("load_average_end", "?"), **across)
open(runs, "a").write(json.dumps(row) + "\n")
print(f"{mode:8s} service_misses {row['misses']:3d} update p50 {row['p50']:7.1f} "
      f"p99 {row['p99']:7.1f} (without host-stalled ticks {row['p99_quiet']:7.1f}) us  host_stalls {row['stalls']:3d}  "
      f"statuses_across {across['status']}  records_across {across['telemetry']}", flush=True)
PY
}

for i in $(seq 1 "$pairs"); do
  one_run without "$i"
  one_run with "$i"
done

python3 - "$work/runs.jsonl" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
print("\n| run | view + bridge | update p50 (µs) | update p99 (µs) | update p99 without host-stalled ticks (µs) | service misses | host stalls | records across |")
print("|---|---|---|---|---|---|---|---|")
for k, r in enumerate(rows, 1):
    print(f"| {k} | {'with' if r['mode'] == 'with' else 'without'} | {r['p50']:.1f} | {r['p99']:.1f} "
          f"| {r['p99_quiet']:.1f} | {r['misses']} | {r['stalls']} | {r['telemetry']} |")
miss = {m: sum(r["misses"] for r in rows if r["mode"] == m) for m in ("without", "with")}
for key, what in (("p99", "update p99"), ("p99_quiet", "update p99 without host-stalled ticks")):
    med = {m: statistics.median(r[key] for r in rows if r["mode"] == m) for m in ("without", "with")}
    print(f"median {what}: without {med['without']:.1f} µs, with {med['with']:.1f} µs, "
          f"ratio with/without {med['with'] / med['without']:.3f}")
print(f"service misses: without {miss['without']}, with {miss['with']}")
PY
