#!/usr/bin/env bash
# Checks the systemd units with `systemd-analyze verify`: syntax, known keys,
# and that every ExecStart binary exists. The units name the installed paths
# (/usr/local/bin/...); this verifies copies that point at BIN_DIR instead
# (default: target/release; CI passes target/debug, which the test build
# leaves). Any message
# from systemd-analyze fails the check, warnings included.
# tendon-bridge is built by its own workspace (bridge/ci.sh) and may sit in
# another folder, BRIDGE_BIN_DIR (default: BIN_DIR).
# Usage: deploy/systemd/verify.sh [BIN_DIR] [BRIDGE_BIN_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
bin_dir=$(realpath "${1:-target/release}")
bridge_bin_dir=$(realpath "${2:-$bin_dir}")

if ! command -v systemd-analyze >/dev/null; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "systemd-analyze is missing; install systemd (apt-get install systemd)" >&2
    exit 1
  fi
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq systemd >/dev/null
fi

for exe in tendond plant-sim tendon-record; do
  [ -x "$bin_dir/$exe" ] || { echo "no $bin_dir/$exe: build it first" >&2; exit 1; }
done
[ -x "$bridge_bin_dir/tendon-bridge" ] || { echo "no $bridge_bin_dir/tendon-bridge: run bridge/ci.sh first" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for unit in deploy/systemd/*.service; do
  sed -e "s|/usr/local/bin/tendon-bridge|$bridge_bin_dir/tendon-bridge|g" \
    -e "s|/usr/local/bin/|$bin_dir/|g" "$unit" >"$work/$(basename "$unit")"
done
if ! out=$(cd "$work" && systemd-analyze verify ./*.service 2>&1) || [ -n "$out" ]; then
  printf '%s\n' "$out" >&2
  echo "systemd-analyze verify found problems in deploy/systemd/" >&2
  exit 1
fi
echo "deploy/systemd: $(ls deploy/systemd/*.service | wc -l) units verified"
