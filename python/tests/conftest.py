"""Shared fixtures of the Python module's tests: the CLI to compare against,
the real logs in ../shared/data and short simulated flights.

ctest sets PYTHONPATH (build/python), LOSTPLOT_CLI (the lostplot executable),
LOSTPLOT_DATA (../shared/data) and LOSTPLOT_BUILD; run by hand:
PYTHONPATH=build/python LOSTPLOT_CLI=build/apps/lostplot python3 -m pytest python/tests
"""

import os
import pathlib
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = os.environ.get("LOSTPLOT_CLI", str(ROOT / "build" / "apps" / "lostplot"))
DATA = pathlib.Path(os.environ.get("LOSTPLOT_DATA", str(ROOT.parent / "shared" / "data")))


def run_cli(*args, check=True):
    """Runs the lostplot executable; returns the CompletedProcess."""
    result = subprocess.run([CLI, *map(str, args)], cwd=ROOT,
                            capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError("lostplot %s failed (%d): %s" %
                             (" ".join(map(str, args)), result.returncode,
                              result.stderr))
    return result


def cli_error(*args):
    """(exit code, message) of a CLI run expected to fail."""
    result = run_cli(*args, check=False)
    assert result.returncode != 0, "expected lostplot %s to fail" % (args,)
    prefix = "lostplot: error: "
    lines = [l for l in result.stderr.splitlines() if l.startswith(prefix)]
    assert lines, result.stderr
    return result.returncode, lines[-1][len(prefix):]


def read_csv(path):
    """A CSV as (header, dict of column name -> list of field texts)."""
    lines = [l for l in pathlib.Path(path).read_text().splitlines()
             if not l.startswith("#")]
    header = lines[0].split(",")
    rows = [l.split(",") for l in lines[1:]]
    return header, {name: [r[i] for r in rows] for i, name in enumerate(header)}


def numbers(fields):
    """Field texts as float64, NaN where a field is empty."""
    return np.array([float(f) if f != "" else np.nan for f in fields])


def assert_same_numbers(array, fields, name=""):
    """`array` equals the CLI's printed numbers exactly (the CLI prints the
    shortest text that reads back to the same double)."""
    expected = numbers(fields)
    assert array.shape == expected.shape, name
    np.testing.assert_array_equal(np.asarray(array, dtype=float), expected,
                                  err_msg=name)


def data(relative):
    """A real log under ../shared/data, or a visible skip when absent."""
    path = DATA / relative
    if not path.exists():
        pytest.skip("real log %s absent (../shared/data not here)" % path)
    return path


@pytest.fixture(scope="session")
def sim_dir(tmp_path_factory):
    """Short simulated flights written by the CLI: two healthy, one faulty."""
    d = tmp_path_factory.mktemp("sim")
    for seed in (1, 2):
        run_cli("simulate", "--scenario", "configs/sim/figure8.yaml",
                "--seed", seed, "--duration", 30, "--rate", 100,
                "-o", d / ("healthy%d.csv" % seed))
    run_cli("simulate", "--scenario", "configs/sim/figure8.yaml", "--fault",
            "configs/faults/imu_vibration.yaml", "--seed", 3, "--duration", 30,
            "--rate", 100, "-o", d / "faulty.csv")
    return d
