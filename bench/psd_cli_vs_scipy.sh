#!/usr/bin/env bash
# End to end: `lostplot psd --sliding` on a 1 h, 200 Hz stream CSV (720,000
# rows) against numpy.loadtxt + scipy.signal.welch over the same windows, in
# the same run. Needs Debian's python3-scipy. Usage:
#   bench/psd_cli_vs_scipy.sh [BUILD_DIR]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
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
now() { date +%s.%N; }
t0=$(now)
"$build/apps/lostplot" psd --sliding -q "$work/hour.csv" -o "$work/lostplot.csv"
t1=$(now)
$py - "$work/hour.csv" "$work/scipy.csv" <<'PY'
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
t2=$(now)
$py - "$work/lostplot.csv" "$work/scipy.csv" <<'PY'
import sys, numpy as np
a = np.loadtxt(sys.argv[1], delimiter=",", skiprows=1, usecols=(0, 1, 2))
b = np.loadtxt(sys.argv[2], delimiter=",")
assert a.shape == b.shape, (a.shape, b.shape)
err = np.max(np.abs(a[:, 2] - b[:, 2]) / b[:, 2])
print("windows: %d, max relative difference of total power: %.2e" % (len(a), err))
PY
awk -v a="$t0" -v b="$t1" -v c="$t2" 'BEGIN {
  l = b - a; s = c - b;
  printf "lostplot psd --sliding: %.2f s\nnumpy.loadtxt + scipy.signal.welch: %.2f s\nratio: %.1fx\n", l, s, s / l }'
