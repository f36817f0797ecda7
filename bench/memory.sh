#!/usr/bin/env bash
# Peak resident memory (VmHWM, /usr/bin/time -v's "Maximum resident set
# size") of `detect`, `calibrate --stats-out` and `psd --sliding` on 200 Hz
# stream CSVs of 1, 10 (and, with HOURS, more) hours, for a baseline
# executable beside this build's, in the same run; outputs go to files.
# Also checks that both write the same bytes.
# Usage: bench/memory.sh [BUILD_DIR] [BASELINE_LOSTPLOT] [HOURS...]
#   (default hours: 1 10). Needs /usr/bin/time and python3-numpy.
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

# A 200 Hz flight of `hours` hours, written a block at a time.
make_csv() {
  /usr/bin/python3 - "$1" "$2" <<'PY'
import sys, numpy as np
path, hours = sys.argv[1], float(sys.argv[2])
fs, block = 200.0, 720000
n = int(round(hours * 3600 * fs))
rng = np.random.default_rng(1)
with open(path, "w") as f:
    f.write("t,vx,vy,vz\n")
    for start in range(0, n, block):
        i = np.arange(start, min(n, start + block))
        t = i / fs
        v = np.vstack([1.5 * np.sin(0.2 * t), np.cos(0.13 * t), 0.2 * np.sin(0.5 * t)])
        v += 0.02 * rng.standard_normal(v.shape)
        np.savetxt(f, np.column_stack([t, v.T]), fmt="%.17g", delimiter=",")
PY
}

# Maximum resident set size in MB of running "$@".
peak_mb() {
  local log=$work/time.log
  /usr/bin/time -v "$@" 2>"$log" >/dev/null || { cat "$log" >&2; return 1; }
  awk -F: '/Maximum resident set size/ { printf "%.0f", $2 / 1024 }' "$log"
}

make_csv "$work/cal.csv" 0.25
"$candidate" calibrate -q "$work/cal.csv" -o "$work/config.yaml"

printf '%-24s %6s %8s %10s %10s %s\n' command hours "CSV MB" "base MB" "this MB" same
for h in "${hours[@]}"; do
  csv=$work/flight_${h}h.csv
  make_csv "$csv" "$h"
  mb=$(( $(stat -c %s "$csv") / 1000000 ))
  for name in detect stats psd-sliding; do
    case $name in
      detect) args=(detect -q "$csv" --config "$work/config.yaml" -o) ;;
      stats) args=(calibrate -q "$csv" --stats-out) ;;
      psd-sliding) args=(psd --sliding -q "$csv" -o) ;;
    esac
    base=- same=-
    if [[ -n $baseline ]]; then
      base=$(peak_mb "$baseline" "${args[@]}" "$work/base.out")
    fi
    this=$(peak_mb "$candidate" "${args[@]}" "$work/this.out")
    if [[ -n $baseline ]]; then
      cmp -s "$work/base.out" "$work/this.out" && same=yes || same=NO
    fi
    printf '%-24s %6s %8s %10s %10s %s\n' "$name" "$h" "$mb" "$base" "$this" "$same"
    rm -f "$work/base.out" "$work/this.out"
  done
  rm -f "$csv"
done
