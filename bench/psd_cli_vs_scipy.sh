#!/usr/bin/env bash
# End to end: `lostplot psd --sliding` on a 1 h, 200 Hz stream CSV (720,000
# rows) against numpy.loadtxt + scipy.signal.welch over the same windows, in
# the same run; with BASELINE_LOSTPLOT, that executable too (its output must
# be the same bytes). Needs Debian's python3-scipy. Usage:
#   bench/psd_cli_vs_scipy.sh [BUILD_DIR] [BASELINE_LOSTPLOT]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
baseline=${2:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
py=/usr/bin/python3
$py - "$work/hour.csv" <<'PY'
import sys, numpy as np
fs, n = 200.0, 720000
rng = np.random.default_rng(1)
t = np.arange(n) / fs
v = np.vstack([1.5 * np.sin(0.2 * t), np.cos(0.13 * t), 0.2 * np.sin(0.5 * t)])
v += 0.02 * rng.standard_normal(v.shape)
with open(sys.argv[1], "w") as f:
    f.write("t,vx,vy,vz\n")
    for i in range(n):
        f.write("%r,%r,%r,%r\n" % (t[i], v[0, i], v[1, i], v[2, i]))
PY
# Wall and CPU (user + system) seconds of each step, from /usr/bin/time; on
# a shared machine the CPU seconds are the fair comparison.
timed() {
  local name=$1; shift
  /usr/bin/time -o "$work/$name.time" -f "%e %U %S" "$@"
}
timed lostplot "$build/apps/lostplot" psd --sliding -q "$work/hour.csv" -o "$work/lostplot.csv"
cat > "$work/welch_windows.py" <<'PY'
import sys, numpy as np
from scipy import signal
from numpy.lib.stride_tricks import sliding_window_view
d = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1)
fs, N, H, L = 200.0, 200, 20, 100
v = d[:, 1:4].T
w = sliding_window_view(v, N, axis=1)[:, ::H, :]           # 3 x windows x N
f, p = signal.welch(w, fs, window="hann", nperseg=L, noverlap=L // 2,
                    detrend="constant", axis=-1)
psd = p.sum(axis=0)
total = psd.sum(axis=1) * fs / L
speed = np.sqrt((w ** 2).sum(axis=0)).mean(axis=1)
t_end = sliding_window_view(d[:, 0], N)[::H, -1]
np.savetxt(sys.argv[2], np.column_stack([t_end, speed, total]), delimiter=",")
PY
timed scipy $py "$work/welch_windows.py" "$work/hour.csv" "$work/scipy.csv"
if [[ -n $baseline ]]; then
  timed baseline "$baseline" psd --sliding -q "$work/hour.csv" -o "$work/baseline.csv"
  cmp "$work/baseline.csv" "$work/lostplot.csv" && echo "baseline: the same bytes"
fi
$py - "$work/lostplot.csv" "$work/scipy.csv" <<'PY'
import sys, numpy as np
a = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1, usecols=(0, 1, 2))
b = np.loadtxt(sys.argv[2], delimiter=",")
assert a.shape == b.shape, (a.shape, b.shape)
err = np.max(np.abs(a[:, 2] - b[:, 2]) / b[:, 2])
print("windows: %d, max relative difference of total power: %.2e" % (len(a), err))
PY
# Seconds from the time files: wall, or cpu (user + system).
secs() { awk -v k="$2" '{ print k == "wall" ? $1 : $2 + $3 }' "$work/$1.time"; }
for name in lostplot scipy baseline; do
  [[ -f $work/$name.time ]] || continue
  printf '%-9s wall %6.2f s  cpu %6.2f s\n' "$name" "$(secs "$name" wall)" "$(secs "$name" cpu)"
done
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", a / b }'; }
echo "ratio numpy + scipy / lostplot: $(ratio "$(secs scipy cpu)" "$(secs lostplot cpu)")x cpu," \
  "$(ratio "$(secs scipy wall)" "$(secs lostplot wall)")x wall"
if [[ -f $work/baseline.time ]]; then
  echo "ratio numpy + scipy / baseline: $(ratio "$(secs scipy cpu)" "$(secs baseline cpu)")x cpu;" \
    "baseline / lostplot: $(ratio "$(secs baseline cpu)" "$(secs lostplot cpu)")x cpu"
fi
