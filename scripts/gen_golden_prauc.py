#!/usr/bin/python3
"""Writes the golden PR-AUC cases for tests/calib/evaluator_test.cc.

Run with Debian's python3-sklearn (/usr/bin/python3), from the repository
root:  /usr/bin/python3 scripts/gen_golden_prauc.py
Writes tests/data/golden/prauc_case<N>.csv (columns score,label) and
tests/data/golden/prauc_expected.csv (case, average precision from
sklearn.metrics.average_precision_score, positives, windows), plus the
precision-recall curve of case 2 (many ties) in prauc_case2_curve.csv.
The C++ tests read these files; no Python runs at test time.
"""
import os
import warnings

import numpy as np
import sklearn
from sklearn.metrics import average_precision_score, precision_recall_curve

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests",
                   "data", "golden")


def cases():
    rng = np.random.default_rng(20260131)
    # 1: random scores, 30 % positives.
    y = (rng.random(200) < 0.3).astype(int)
    s = rng.random(200) + 0.3 * y
    yield y, s
    # 2: many ties (scores on a 0.1 grid).
    y = (rng.random(300) < 0.4).astype(int)
    s = np.round(rng.random(300) + 0.4 * y, 1)
    yield y, s
    # 3: all positive.
    yield np.ones(50, dtype=int), rng.random(50)
    # 4: all negative (sklearn warns and returns -0.0; we define 0).
    yield np.zeros(50, dtype=int), rng.random(50)
    # 5: a perfect classifier.
    y = np.array([0] * 40 + [1] * 10)
    yield y, np.concatenate([rng.random(40), 2.0 + rng.random(10)])
    # 6: every score equal.
    y = (rng.random(80) < 0.25).astype(int)
    yield y, np.full(80, 1e-4)
    # 7: a large case with ties and PSD-like magnitudes (log-normal).
    y = (rng.random(5000) < 0.08).astype(int)
    s = np.exp(rng.normal(-9.0, 1.5, 5000) + 2.0 * y)
    s = np.round(s, 6)
    yield y, s
    # 8: a single window.
    yield np.array([1]), np.array([0.5])


def main():
    os.makedirs(OUT, exist_ok=True)
    rows = []
    for n, (y, s) in enumerate(cases(), start=1):
        with open(os.path.join(OUT, "prauc_case%d.csv" % n), "w") as f:
            f.write("score,label\n")
            for score, label in zip(s, y):
                f.write("%r,%d\n" % (float(score), int(label)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ap = float(average_precision_score(y, s))
        if ap == 0.0:
            ap = 0.0  # -0.0 -> 0
        rows.append((n, ap, int(y.sum()), len(y)))
        if n == 2:
            p, r, t = precision_recall_curve(y, s)
            with open(os.path.join(OUT, "prauc_case2_curve.csv"), "w") as f:
                f.write("threshold,precision,recall\n")
                for i in range(len(p)):
                    th = repr(float(t[i])) if i < len(t) else "nan"
                    f.write("%s,%r,%r\n" % (th, float(p[i]), float(r[i])))
    with open(os.path.join(OUT, "prauc_expected.csv"), "w") as f:
        f.write("# sklearn %s average_precision_score\n" % sklearn.__version__)
        f.write("case,average_precision,positives,windows\n")
        for n, ap, pos, count in rows:
            f.write("%d,%r,%d,%d\n" % (n, ap, pos, count))


if __name__ == "__main__":
    main()
