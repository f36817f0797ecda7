#!/usr/bin/env python3
"""lostplot.windows on a 1 h, 200 Hz stream (720,000 samples, 35,991 windows)
beside `lostplot psd --sliding` on the same stream CSV and beside
scipy.signal.welch on the same windows, in one run (best of --repeat).

Usage (from the repository, after the build):
  PYTHONPATH=build/python python3 bench/python_windows_bench.py [--cli build/apps/lostplot]

Prints each time and the ratios the issue asks for: lostplot.windows against
the CLI's time (the CLI's includes parsing the CSV and formatting its output,
so read + windows is shown too) and scipy.signal.welch against
lostplot.windows. Needs Debian's python3-scipy for the scipy row.
"""

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

import lostplot


def best_of(repeat, work):
    times = []
    result = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = work()
        times.append(time.perf_counter() - start)
    return min(times), result


def main():
    root = pathlib.Path(__file__).resolve().parents[1]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cli", default=str(root / "build" / "apps" / "lostplot"))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    # The stream of bench/psd_cli_vs_scipy.sh: slow manoeuvres plus noise.
    fs, n = 200.0, 720000
    rng = np.random.default_rng(1)
    t = np.arange(n) / fs
    v = np.vstack([1.5 * np.sin(0.2 * t), np.cos(0.13 * t), 0.2 * np.sin(0.5 * t)])
    v += 0.02 * rng.standard_normal(v.shape)
    tails = (4, 10, 25)  # The CLI's default --tail-hz.
    with tempfile.TemporaryDirectory() as work:
        csv = os.path.join(work, "hour.csv")
        lostplot.Stream(t, v.T.copy()).to_csv(csv)

        cli_s, _ = best_of(args.repeat, lambda: subprocess.run(
            [args.cli, "psd", "--sliding", "-q", csv, "-o",
             os.path.join(work, "cli.csv")], check=True))
        read_s, s = best_of(args.repeat, lambda: lostplot.read(csv))
        py_s, w = best_of(args.repeat, lambda: lostplot.windows(s, tail_hz=tails))

        cli = np.loadtxt(os.path.join(work, "cli.csv"), delimiter=",", skiprows=1)
        assert cli.shape[0] == len(w["t_end"])
        assert np.array_equal(cli[:, 2], w["total_power"])

        scipy_s = None
        try:
            from numpy.lib.stride_tricks import sliding_window_view
            from scipy import signal

            def welch():
                N, H, L = 200, 20, 100
                windows = sliding_window_view(s.v.T, N, axis=1)[:, ::H, :]
                _, p = signal.welch(windows, fs, window="hann", nperseg=L,
                                    noverlap=L // 2, detrend="constant", axis=-1)
                return p.sum(axis=0).sum(axis=1) * fs / L

            scipy_s, total = best_of(args.repeat, welch)
            error = np.max(np.abs(total - w["total_power"]) / w["total_power"])
        except ImportError:
            print("scipy not installed (python3-scipy): no scipy row")

    print("stream: 1 h at 200 Hz, %d samples, %d windows (machine shared with "
          "other jobs: compare the ratios)" % (n, len(w["t_end"])))
    print("lostplot psd --sliding (CLI, CSV in and out): %.3f s" % cli_s)
    print("lostplot.read (stream CSV):                   %.3f s" % read_s)
    print("lostplot.windows (tails %s Hz):          %.3f s" % (
        ",".join(map(str, tails)), py_s))
    print("lostplot.windows / CLI:            %.2fx (issue: <= 1.2x)" % (py_s / cli_s))
    print("(lostplot.read + windows) / CLI:   %.2fx" % ((read_s + py_s) / cli_s))
    # The CLI reads with the same reader; what is left is its analysis and
    # formatting the CSV it writes.
    print("lostplot.windows / (CLI - read):   %.2fx" % (py_s / max(cli_s - read_s, 1e-9)))
    if scipy_s is not None:
        print("scipy.signal.welch, same windows:             %.3f s" % scipy_s)
        print("scipy.signal.welch / lostplot.windows: %.1fx (issue: >= 10x); "
              "max relative difference of total power %.1e" % (scipy_s / py_s, error))
    return 0


if __name__ == "__main__":
    sys.exit(main())
