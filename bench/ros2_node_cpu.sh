#!/usr/bin/env bash
# CPU and memory of lostplot_ros2 per 200 Hz estimator, beside two baselines
# in the same run: the node with the same estimators but no input (DDS
# discovery, its passes and the stale watch alone), and the floor under it,
# lostplot_ros2_sink: a bare CycloneDDS participant with the node's readers
# fed the same samples (CycloneDDS's receive thread, one datagram a sample).
# With LOSTPLOT_ROS2_BASELINE=PATH another lostplot_ros2 (e.g. one built from
# main) is measured too, under the same load, in every repeat.
# Usage: bench/ros2_node_cpu.sh [BUILD_DIR] [ESTIMATORS] [RATE_HZ] [SECONDS]
#                               [REPEATS] [together|staggered]
# (staggered: the estimators write 1/K of a period apart, as independent
# estimators would; together: in one burst a period.)
# CPU is process CPU time (utime + stime of /proc/PID/stat) over wall time,
# which load on the machine does not inflate; the split between the node's
# own thread and CycloneDDS's threads is from /proc/PID/task/*/schedstat.
# Memory: VmRSS 5 s into the load and at its end, and VmHWM.
# Discovery stays on 127.0.0.1 (CYCLONEDDS_URI) in a domain of its own.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
k=${2:-3}
rate=${3:-200}
seconds=${4:-30}
repeats=${5:-3}
mode=${6:-together}
node=$build/apps/ros2/lostplot_ros2
load=$build/bench/lostplot_ros2_load
sink=$build/bench/lostplot_ros2_sink
lostplot=$build/apps/lostplot
baseline=${LOSTPLOT_ROS2_BASELINE:-}
for f in "$node" "$load" "$sink" "$lostplot" ${baseline:+"$baseline"}; do
  [[ -x $f ]] || { echo "ros2_node_cpu: $f not built" >&2; exit 6; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export ROS_DOMAIN_ID=$((150 + $$ % 80))
export CYCLONEDDS_URI='<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>'

# A detector config for RATE_HZ (a healthy simulated flight).
"$lostplot" simulate --scenario "$root/configs/sim/figure8.yaml" --seed 1 --duration 40 \
  --rate "$rate" -o "$work/healthy.csv" > /dev/null 2> "$work/simulate.log"
"$lostplot" calibrate -q "$work/healthy.csv" --name e -o "$work/e.yaml" 2> /dev/null
{
  echo "schema_version: 1"
  echo "estimators:"
  for ((e = 0; e < k; e++)); do echo "  - {name: e$e, config: e.yaml, stale_timeout_s: 5}"; done
} > "$work/service.yaml"

ticks=$(getconf CLK_TCK)
cpu_s() { awk -v t="$ticks" '{print ($14 + $15) / t}' "/proc/$1/stat"; }
# The on-CPU seconds of the process's first thread and of all the others.
split_s() {
  local main=0 rest=0 t ns
  for t in /proc/$1/task/*; do
    ns=$(awk '{print $1}' "$t/schedstat")
    if [[ ${t##*/} == "$1" ]]; then main=$ns; else rest=$((rest + ns)); fi
  done
  echo "$main $rest"
}
rss_kb() { awk '/^VmRSS/ {print $2}' "/proc/$1/status"; }
hwm_kb() { awk '/^VmHWM/ {print $2}' "/proc/$1/status"; }

# run LABEL WITH_LOAD COMMAND...: starts COMMAND, optionally the load, and
# prints LABEL, CPU-s, own-thread s, other-threads s, VmRSS 5 s into the
# seconds and at their end, VmHWM.
run() {
  local label=$1 with_load=$2
  shift 2
  "$@" 2> "$work/$label.log" > "$work/$label.out" &
  local pid=$!
  sleep 3
  local cpu0 split0 rss0 lpid=""
  cpu0=$(cpu_s $pid)
  split0=$(split_s $pid)
  if [[ $with_load == yes ]]; then
    "$load" "$k" "$rate" "$seconds" "$mode" > /dev/null &
    lpid=$!
  fi
  sleep 5
  rss0=$(rss_kb $pid)
  if [[ -n $lpid ]]; then wait $lpid; else sleep $((seconds - 5)); fi
  local cpu1 split1 rss1 hwm
  cpu1=$(cpu_s $pid)
  split1=$(split_s $pid)
  rss1=$(rss_kb $pid)
  hwm=$(hwm_kb $pid)
  kill -TERM $pid
  wait $pid || true
  echo "$label $cpu0 $cpu1 $split0 $split1 $rss0 $rss1 $hwm" |
    awk '{printf "%s %.3f %.4f %.4f %d %d %d\n", $1, $3 - $2, ($6 - $4) / 1e9, ($7 - $5) / 1e9, $8, $9, $10}'
}

echo "lostplot_ros2, $k estimators at $rate Hz ($mode) for $seconds s, $repeats repeats" \
  "(machine may be shared):"
results=$work/results
for ((r = 1; r <= repeats; r++)); do
  run idle no "$node" --config "$work/service.yaml" >> "$results"
  run floor yes "$sink" "$k" 50 0.1 >> "$results"
  run node yes "$node" --config "$work/service.yaml" >> "$results"
  if [[ -n $baseline ]]; then
    run baseline yes "$baseline" --config "$work/service.yaml" >> "$results"
  fi
done
awk -v k="$k" -v s="$seconds" '
  {
    n[$1]++; i = n[$1]
    cpu[$1, i] = 100 * $2 / s; own[$1, i] = 100 * $3 / s; dds[$1, i] = 100 * $4 / s
    printf "  %-8s run %d: %.2f %% of a core (own thread %.2f %%, CycloneDDS threads %.2f %%), " \
      "VmRSS %d kB -> %d kB, VmHWM %d kB\n", $1, i, cpu[$1, i], own[$1, i], dds[$1, i], $5, $6, $7
  }
  function median(a, label,   m, j, l, v, t) {
    m = n[label]
    for (j = 1; j <= m; j++) v[j] = a[label, j]
    for (j = 2; j <= m; j++) for (l = j; l > 1 && v[l - 1] > v[l]; l--) { t = v[l]; v[l] = v[l - 1]; v[l - 1] = t }
    return m % 2 ? v[(m + 1) / 2] : (v[m / 2] + v[m / 2 + 1]) / 2
  }
  END {
    printf "  medians, %% of a core: idle %.2f, floor %.2f, node %.2f", median(cpu, "idle"),
      median(cpu, "floor"), median(cpu, "node")
    if (n["baseline"]) printf ", baseline %.2f", median(cpu, "baseline")
    printf "\n  per estimator: node / %d %.2f %%, (node - idle) / %d %.2f %%, (node - floor) / %d %.2f %%\n",
      k, median(cpu, "node") / k, k, (median(cpu, "node") - median(cpu, "idle")) / k,
      k, (median(cpu, "node") - median(cpu, "floor")) / k
    printf "  node own thread %.2f %%, CycloneDDS threads %.2f %% (floor: %.2f %%, %.2f %%)\n",
      median(own, "node"), median(dds, "node"), median(own, "floor"), median(dds, "floor")
    if (n["baseline"]) {
      printf "  baseline per estimator: / %d %.2f %%; own thread %.2f %%; node / baseline CPU ratio %.2f\n",
        k, median(cpu, "baseline") / k, median(own, "baseline"), median(cpu, "node") / median(cpu, "baseline")
    }
  }' "$results"
