#!/usr/bin/env bash
# Peak resident memory (VmHWM, /usr/bin/time -v's "Maximum resident set
# size") of `detect`, `calibrate --stats-out`, `psd`, `psd --sliding` and
# `inspect` on 200 Hz stream CSVs of 1, 10 (and, with HOURS, more) hours,
# for a baseline
# executable beside this build's, in the same run; outputs go to files.
# Also checks that both write the same bytes.
# Usage: bench/memory.sh [BUILD_DIR] [BASELINE_LOSTPLOT] [HOURS...]
#   (default hours: 1 10). Needs /usr/bin/time. CSV_IMU=1: CSVs with the
#   IMU channel's columns (qw..wz), the config calibrated on one of them.
# With ULOG=SHORT.ulg (for example ../shared/data/px4_ulog_pyulog/
# sample_log_small.ulg) it measures `detect` and `calibrate --stats-out` on
# ULogs of the same hours made from that one by scripts/long-ulog (about
# 125 MB per hour) instead of the CSVs, and `psd` and `psd --sliding` there
# too; the detector config is calibrated
# on a quarter-hour ULog made the same way. READ_ARGS (for example
# "--imu-topic none": the IMU channel off, so that the selection streams,
# readers/STREAMING.md) is added to every command reading a ULog.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
baseline=${2:-}
shift $(( $# > 2 ? 2 : $# )) || true
hours=("$@")
((${#hours[@]})) || hours=(1 10)
candidate=$build/apps/lostplot
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# A 200 Hz flight of `hours` hours (awk: about 1 s of CPU per hour). With
# CSV_IMU=1 it also has the IMU channel's columns (as the simulator writes
# them: a level attitude and the specific force and rate that agree with
# the velocity, plus noise).
make_csv() {
  awk -v n="$(awk -v h="$2" 'BEGIN { printf "%d", h * 3600 * 200 }')" \
      -v imu="${CSV_IMU:-0}" 'BEGIN {
    srand(1)
    print imu ? "t,vx,vy,vz,qw,qx,qy,qz,ax,ay,az,wx,wy,wz" : "t,vx,vy,vz"
    for (i = 0; i < n; i++) {
      t = i / 200
      printf "%.17g,%.17g,%.17g,%.17g", t, 1.5 * sin(0.2 * t) + 0.03 * (rand() - 0.5),
        cos(0.13 * t) + 0.03 * (rand() - 0.5), 0.2 * sin(0.5 * t) + 0.03 * (rand() - 0.5)
      if (imu) {
        printf ",1,0,0,0,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", 0.3 * cos(0.2 * t) + 0.02 * (rand() - 0.5),
          -0.13 * sin(0.13 * t) + 0.02 * (rand() - 0.5),
          9.80665 + 0.1 * cos(0.5 * t) + 0.02 * (rand() - 0.5),
          0.001 * (rand() - 0.5), 0.001 * (rand() - 0.5), 0.001 * (rand() - 0.5)
      }
      printf "\n"
    }
  }' > "$1"
}

# Maximum resident set size in MB of running "$@".
peak_mb() {
  local log=$work/time.log
  /usr/bin/time -v "$@" 2>"$log" >/dev/null || { cat "$log" >&2; return 1; }
  awk -F: '/Maximum resident set size/ { printf "%.0f", $2 / 1024 }' "$log"
}

# One table row: NAME HOURS INPUT_MB COMMAND...; the command's output file
# is appended. Peak memory of the baseline (if any) and this build, and
# whether their outputs are the same bytes.
row() {
  local name=$1 h=$2 mb=$3 base=- same=- this
  shift 3
  if [[ -n $baseline ]]; then
    base=$(peak_mb "$baseline" "$@" "$work/base.out")
  fi
  this=$(peak_mb "$candidate" "$@" "$work/this.out")
  if [[ -n $baseline ]]; then
    cmp -s "$work/base.out" "$work/this.out" && same=yes || same=NO
  fi
  printf '%-24s %6s %8s %10s %10s %s\n' "$name" "$h" "$mb" "$base" "$this" "$same"
  rm -f "$work/base.out" "$work/this.out"
}

if [[ -n ${ULOG:-} ]]; then
  read -r -a read_args <<< "${READ_ARGS:-}"
  "$root/scripts/long-ulog" "$ULOG" "$work/cal.ulg" 0.25 2>/dev/null
  "$candidate" calibrate -q "$work/cal.ulg" "${read_args[@]}" -o "$work/config.yaml"
  printf '%-24s %6s %8s %10s %10s %s\n' command hours "ULog MB" "base MB" "this MB" same
  for h in "${hours[@]}"; do
    log=$work/flight_${h}h.ulg
    "$root/scripts/long-ulog" "$ULOG" "$log" "$h" 2>/dev/null
    mb=$(( $(stat -c %s "$log") / 1000000 ))
    for name in detect stats psd psd-sliding; do
      case $name in
        detect) args=(detect -q "$log" "${read_args[@]}" --config "$work/config.yaml" -o) ;;
        stats) args=(calibrate -q "$log" "${read_args[@]}" --stats-out) ;;
        psd) args=(psd -q "$log" "${read_args[@]}" -o) ;;
        psd-sliding) args=(psd --sliding -q "$log" "${read_args[@]}" -o) ;;
      esac
      row "$name" "$h" "$mb" "${args[@]}"
    done
    rm -f "$log"
  done
  exit 0
fi

make_csv "$work/cal.csv" 0.25
"$candidate" calibrate -q "$work/cal.csv" -o "$work/config.yaml"

printf '%-24s %6s %8s %10s %10s %s\n' command hours "CSV MB" "base MB" "this MB" same
for h in "${hours[@]}"; do
  csv=$work/flight_${h}h.csv
  make_csv "$csv" "$h"
  mb=$(( $(stat -c %s "$csv") / 1000000 ))
  for name in detect stats psd psd-sliding inspect; do
    case $name in
      detect) args=(detect -q "$csv" --config "$work/config.yaml" -o) ;;
      stats) args=(calibrate -q "$csv" --stats-out) ;;
      psd) args=(psd -q "$csv" -o) ;;
      psd-sliding) args=(psd --sliding -q "$csv" -o) ;;
      inspect) args=(inspect "$csv" -o) ;;
    esac
    row "$name" "$h" "$mb" "${args[@]}"
  done
  rm -f "$csv"
done
