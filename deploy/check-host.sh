#!/usr/bin/env bash
# Prints what this host offers a real-time run of tendond and plant-sim.
# Read-only: changes nothing. Exit 0 always; each line says ok / warn / info.
set -u

ok()   { printf '  ok    %-18s %s\n' "$1" "$2"; }
warn() { printf '  warn  %-18s %s\n' "$1" "$2"; }
info() { printf '  info  %-18s %s\n' "$1" "$2"; }
read1() { [ -r "$1" ] && cat "$1" 2>/dev/null || echo ""; }

echo "host: $(uname -n), kernel $(uname -r)"

cores=$(nproc --all 2>/dev/null || echo 0)
online=$(read1 /sys/devices/system/cpu/online)
if [ "$cores" -ge 2 ]; then ok cores "$cores (online $online)"; else warn cores "$cores: need 2 (plant on 0, controller on 1)"; fi
model=$(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ *//')
[ -n "$model" ] && info cpu "$model"
grep -qw hypervisor /proc/cpuinfo 2>/dev/null && info virtualised "yes: expect host stalls (see HOST-SETUP.md section 6)"

cmdline=$(read1 /proc/cmdline)
isolated=$(read1 /sys/devices/system/cpu/isolated)
if [ -n "$isolated" ]; then ok isolcpus "$isolated"; else warn isolcpus "none (add isolcpus=1 nohz_full=1 rcu_nocbs=1)"; fi
for p in nohz_full rcu_nocbs irqaffinity; do
  v=$(printf '%s\n' $cmdline | grep "^$p=" | cut -d= -f2-)
  [ -n "$v" ] && info "$p" "$v"
done

govs=""
for g in /sys/devices/system/cpu/cpu[0-9]*/cpufreq/scaling_governor; do
  [ -r "$g" ] && govs="$govs $(basename "$(dirname "$(dirname "$g")")")=$(cat "$g")"
done
if [ -z "$govs" ]; then info governor "no cpufreq (typical of a VM: the host decides)";
elif echo "$govs" | grep -qv performance; then warn governor "$govs (want performance)";
else ok governor "$govs"; fi

idle=$(read1 /sys/devices/system/cpu/cpuidle/current_driver)
info cpuidle "${idle:-none} (tendond holds [service] cpu_latency_limit_us while it runs)"
if [ -w /dev/cpu_dma_latency ]; then ok cpu-latency-qos "/dev/cpu_dma_latency writable";
else warn cpu-latency-qos "/dev/cpu_dma_latency not writable by $(id -un) (udev rule in HOST-SETUP.md)"; fi

rtprio=$(ulimit -r 2>/dev/null)
memlock=$(ulimit -l 2>/dev/null)
if [ "$rtprio" = unlimited ] || [ "${rtprio:-0}" -ge 80 ] 2>/dev/null; then
  ok rtprio-limit "${rtprio}"
elif [ "$(id -u)" = 0 ]; then
  ok rtprio-limit "${rtprio}, but root may use any priority (a non-root unit needs LimitRTPRIO)"
else warn rtprio-limit "${rtprio}: tendond asks for 80 (LimitRTPRIO / limits.d rtprio)"; fi
if [ "$memlock" = unlimited ]; then ok mlock-limit "$memlock"
elif [ "$(id -u)" = 0 ]; then ok mlock-limit "${memlock} KiB, but root may lock any amount (a non-root unit needs LimitMEMLOCK=infinity)"
else warn mlock-limit "${memlock} KiB: mlockall needs unlimited (LimitMEMLOCK=infinity)"; fi
rt_run=$(read1 /proc/sys/kernel/sched_rt_runtime_us); rt_per=$(read1 /proc/sys/kernel/sched_rt_period_us)
if [ "$rt_run" = "-1" ]; then warn rt-throttling "disabled: a spinning FIFO thread would own its core"
else info rt-throttling "${rt_run}/${rt_per} us (FIFO gets at most this share)"; fi

if command -v chrt >/dev/null 2>&1; then
  if chrt -f 1 true 2>/dev/null; then ok sched-fifo "permitted"; else warn sched-fifo "refused for this user (tendond warns and runs at normal priority)"; fi
else info sched-fifo "chrt not installed: cannot test"; fi

info timer-slack "$(read1 /proc/self/timerslack_ns) ns for this shell (tendond sets 1 ns on its control thread)"
thp=$(read1 /sys/kernel/mm/transparent_hugepage/enabled)
[ -n "$thp" ] && info transparent-hp "$thp"
swap=$(awk 'NR>1{n++} END{print n+0}' /proc/swaps 2>/dev/null)
[ "${swap:-0}" -gt 0 ] && info swap "$swap device(s): mlockall keeps tendond resident"

if df -P /dev/shm >/dev/null 2>&1; then
  size=$(df -Pm /dev/shm | awk 'NR==2{print $2}'); free=$(df -Pm /dev/shm | awk 'NR==2{print $4}')
  if [ "${free:-0}" -ge 16 ]; then ok dev-shm "size ${size} MiB, free ${free} MiB"
  else warn dev-shm "size ${size} MiB, free ${free} MiB (need a few MiB)"; fi
else warn dev-shm "not mounted"; fi

leftovers=$(ls /dev/shm 2>/dev/null | grep -c '^iox2_' || true)
markers=$(ls /dev/shm 2>/dev/null | grep -c '^iox2_.*global_mgmt$' || true)
running=$(pgrep -x tendond >/dev/null && echo "tendond running"; pgrep -x plant-sim >/dev/null && echo "plant-sim running")
running=$(echo $running)
if [ "$leftovers" -gt "$markers" ] && [ -z "$running" ]; then
  warn iox2-leftovers "$leftovers files in /dev/shm (iox2_*), nothing running: stale; tendond cleans dead nodes on start"
else info iox2-files "$leftovers in /dev/shm ($markers markers)${running:+, $running}"; fi
root=${TENDON_IOX2_ROOT:-/tmp/iceoryx2}
if [ -d "$root" ]; then info iox2-root "$root: $(find "$root" -type f 2>/dev/null | wc -l) files"; else info iox2-root "$root: absent"; fi

logind=$(grep -E '^\s*RemoveIPC' /etc/systemd/logind.conf /etc/systemd/logind.conf.d/*.conf 2>/dev/null | tail -1 | cut -d= -f2)
case "$logind" in
  no) ok logind-RemoveIPC "no" ;;
  *) info logind-RemoveIPC "${logind:-default (yes)}: matters only for a non-system user that logs out" ;;
esac
exit 0
