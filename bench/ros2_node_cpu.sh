#!/usr/bin/env bash
# CPU and memory of lostplot_ros2 per 200 Hz estimator, beside its baseline
# in the same run: the node with the same estimators but no input (DDS
# discovery, timers and the stale watch alone).
# Usage: bench/ros2_node_cpu.sh [BUILD_DIR] [ESTIMATORS] [RATE_HZ] [SECONDS]
# Prints per run: CPU seconds, CPU % of one core (total and per estimator,
# load minus idle), VmRSS 5 s into the run and at its end, and VmHWM.
# Discovery stays on 127.0.0.1 (CYCLONEDDS_URI) in a domain of its own.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
k=${2:-3}
rate=${3:-200}
seconds=${4:-30}
node=$build/apps/ros2/lostplot_ros2
load=$build/bench/lostplot_ros2_load
lostplot=$build/apps/lostplot
for f in "$node" "$load" "$lostplot"; do
  [[ -x $f ]] || { echo "ros2_node_cpu: $f not built" >&2; exit 6; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export ROS_DOMAIN_ID=$((150 + $$ % 80))
export CYCLONEDDS_URI='<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'

# A detector config for 200 Hz (a healthy simulated flight).
"$lostplot" simulate --scenario "$root/configs/sim/figure8.yaml" --seed 1 --duration 40 \
  --rate "$rate" -o "$work/healthy.csv"
"$lostplot" calibrate -q "$work/healthy.csv" --name e -o "$work/e.yaml"
{
  echo "schema_version: 1"
  echo "estimators:"
  for ((e = 0; e < k; e++)); do echo "  - {name: e$e, config: e.yaml, stale_timeout_s: 5}"; done
} > "$work/service.yaml"

ticks=$(getconf CLK_TCK)
cpu_s() { awk -v t="$ticks" '{print ($14 + $15) / t}' "/proc/$1/stat"; }
rss_kb() { awk '/^VmRSS/ {print $2}' "/proc/$1/status"; }
hwm_kb() { awk '/^VmHWM/ {print $2}' "/proc/$1/status"; }

# run LABEL WITH_LOAD: starts the node, optionally the load, and measures
# CPU over the load's seconds and VmRSS 5 s into them and at their end.
run() {
  "$node" --config "$work/service.yaml" 2> "$work/node.log" &
  local pid=$!
  sleep 3
  local cpu0 rss0 lpid=""
  cpu0=$(cpu_s $pid)
  if [[ $2 == yes ]]; then
    "$load" "$k" "$rate" "$seconds" > /dev/null &
    lpid=$!
  fi
  sleep 5
  rss0=$(rss_kb $pid)
  if [[ -n $lpid ]]; then wait $lpid; else sleep $((seconds - 5)); fi
  local cpu1 rss1 hwm
  cpu1=$(cpu_s $pid)
  rss1=$(rss_kb $pid)
  hwm=$(hwm_kb $pid)
  kill -TERM $pid
  wait $pid || true
  echo "$1 $(awk -v a="$cpu0" -v b="$cpu1" 'BEGIN {print b - a}') $rss0 $rss1 $hwm"
}
idle=$(run idle no)
loaded=$(run load yes)
echo "lostplot_ros2, $k estimators at $rate Hz for $seconds s (machine may be shared):"
echo "$idle" "$loaded" | awk -v k="$k" -v s="$seconds" '{
  printf "  idle: %.3f CPU-s (%.2f %% of a core), VmRSS %d kB -> %d kB, VmHWM %d kB\n", $2, 100 * $2 / s, $3, $4, $5
  printf "  load: %.3f CPU-s (%.2f %% of a core), VmRSS %d kB -> %d kB, VmHWM %d kB\n", $7, 100 * $7 / s, $8, $9, $10
  printf "  per estimator (load - idle) / %d: %.3f %% of a core; load / idle CPU ratio %.2f\n", k, 100 * ($7 - $2) / s / k, ($2 > 0 ? $7 / $2 : 0)
}'
