"""`import lostplot` against the CLI on the same inputs (issue 19): every
function equals the CLI to the last printed digit, or writes the same bytes.
"""

import json
import os
import shutil
import subprocess
import sys
import pathlib
import re
import threading
import time

import numpy as np
import pytest

import lostplot
from conftest import (CLI, ROOT, assert_same_numbers, cli_error, data, numbers,
                      read_csv, run_cli)

# Real logs of every binary format and a text one, each with the reader's
# flags as the CLI takes them.
REAL_LOGS = [
    ("px4_ulog_pyulog/sample_log_small.ulg", {}),
    ("ardupilot_sitl_gps_spoof/00000001.BIN", {}),
    ("euroc_groundtruth/V1_02_medium_state_groundtruth.csv", {}),
    ("evo_testdata/nav2_turtlebot.mcap", {}),
    ("robot_localization_bags/test2.bag", {}),
    ("evo_testdata/V1_02_estimate_tum.txt", {"from_poses": True}),
]


def cli_flags(options):
    return ["--from-poses"] if options.get("from_poses") else []


@pytest.mark.parametrize("relative,options", REAL_LOGS,
                         ids=[p.split("/")[-1] for p, _ in REAL_LOGS])
def test_read_and_psd_equal_the_cli_on_real_logs(tmp_path, relative, options):
    # GIVEN a real log, WHEN read and analysed in Python and by `lostplot psd`
    path = data(relative)
    s = lostplot.read(path, **options)
    f, p = lostplot.psd(s)
    run_cli("psd", path, *cli_flags(options), "-o", tmp_path / "psd.csv")
    # THEN every frequency and density equals the CLI's
    header, cols = read_csv(tmp_path / "psd.csv")
    assert header == ["f_hz", "psd_x", "psd_y", "psd_z", "psd_sum"]
    assert p.shape == (len(f), 4)
    assert_same_numbers(f, cols["f_hz"], "f_hz")
    for k, name in enumerate(header[1:]):
        assert_same_numbers(p[:, k], cols[name], name)
    assert len(s) > 100 and s.v.shape == (len(s), 3)


def test_stream_csv_read_is_the_file_and_zero_copy(sim_dir):
    s = lostplot.read(sim_dir / "faulty.csv")
    header, cols = read_csv(sim_dir / "faulty.csv")
    assert_same_numbers(s.t, cols["t"])
    for k, axis in enumerate("xyz"):
        assert_same_numbers(s.v[:, k], cols["v" + axis])
        assert_same_numbers(getattr(s, "v" + axis), cols["v" + axis])
    assert_same_numbers(s.label, cols["label"])
    assert_same_numbers(s.columns["vx_true"], cols["vx_true"])
    assert_same_numbers(s.columns["nis"], cols["nis"])
    assert s.fault == cols["fault"]
    # Views: no copy on access, the same memory every time, read-only.
    for name in ("t", "vx", "vy", "vz", "label"):
        a, b = getattr(s, name), getattr(s, name)
        assert not a.flags.owndata and not a.flags.writeable, name
        assert a.__array_interface__["data"][0] == b.__array_interface__["data"][0]
        assert np.shares_memory(a, b)
    c1, c2 = s.columns["var_vx"], s.columns["var_vx"]
    assert np.shares_memory(c1, c2) and not c1.flags.writeable
    # v is documented as a new (N, 3) array.
    assert s.v.flags.owndata and not np.shares_memory(s.v, s.vx)
    with pytest.raises(ValueError):
        s.t[0] = 1.0


def test_stream_from_arrays_round_trips_through_the_csv(tmp_path, sim_dir):
    s = lostplot.read(sim_dir / "healthy1.csv")
    made = lostplot.Stream(np.array(s.t), s.v, label=np.array(s.label),
                           columns=dict(s.columns), source="made")
    np.testing.assert_array_equal(made.t, s.t)
    np.testing.assert_array_equal(made.v, s.v)
    f1, p1 = lostplot.psd(made)
    f2, p2 = lostplot.psd(s)
    np.testing.assert_array_equal(p1, p2)
    made.to_csv(tmp_path / "made.csv")
    again = lostplot.read(tmp_path / "made.csv")
    np.testing.assert_array_equal(again.v, s.v)
    np.testing.assert_array_equal(again.columns["nis"], s.columns["nis"])


def test_windows_equal_psd_sliding(tmp_path):
    path = data("euroc_groundtruth/V2_01_easy_state_groundtruth.csv")
    s = lostplot.read(path)
    w = lostplot.windows(s, band=(10, 40), tail_hz=(4, 25))
    run_cli("psd", "--sliding", "--band", "10:40", "--tail-hz", "4,25", path,
            "-o", tmp_path / "w.csv")
    header, cols = read_csv(tmp_path / "w.csv")
    assert list(w) == header
    for name in header:
        assert_same_numbers(w[name], cols[name], name)
    assert len(w["t_end"]) > 1000
    # The engine's own buffers, handed to NumPy without a copy.
    for name in header:
        assert type(w[name].base).__name__ == "PyCapsule", name


def test_windows_options_and_two_bands(tmp_path, sim_dir):
    path = sim_dir / "faulty.csv"
    w = lostplot.windows(path, band=[(0, 5), (20, 50)], tail_hz=[4, 10, 25, 80],
                         window_s=2.0, hop_s=0.5, nperseg=150)
    run_cli("psd", "--sliding", "--band", "0:5", "--band", "20:50",
            "--tail-hz", "4,10,25,80", "--window-s", 2, "--hop-s", 0.5,
            "--nperseg", 150, path, "-o", tmp_path / "w.csv")
    header, cols = read_csv(tmp_path / "w.csv")
    assert list(w) == header and "tail_80hz" not in header  # above fs/2
    for name in header:
        assert_same_numbers(w[name], cols[name], name)


def created_utc(path):
    return re.search(r"created_utc: \"?([^\"\s]+)", pathlib.Path(path).read_text()).group(1)


def test_calibrate_writes_the_cli_config_byte_for_byte(tmp_path, sim_dir):
    a, b = sim_dir / "healthy1.csv", sim_dir / "healthy2.csv"
    run_cli("calibrate", "-q", a, b, "--name", "ekf", "-o", tmp_path / "cli.yaml")
    cfg = lostplot.calibrate([lostplot.read(a), str(b)], name="ekf",
                             fp_rate=0.015,
                             created_utc=created_utc(tmp_path / "cli.yaml"))
    cfg.save(tmp_path / "py.yaml")
    assert (tmp_path / "py.yaml").read_bytes() == (tmp_path / "cli.yaml").read_bytes()
    # Load and save round trip, and the attributes match the file.
    loaded = lostplot.Config.load(tmp_path / "cli.yaml")
    loaded.save(tmp_path / "again.yaml")
    assert (tmp_path / "again.yaml").read_bytes() == (tmp_path / "cli.yaml").read_bytes()
    assert loaded.threshold == cfg.threshold > 0
    assert loaded.name == "ekf" and loaded.sample_rate_hz == 100
    np.testing.assert_array_equal(loaded.bins["cutoff_hz"], cfg.bins["cutoff_hz"])
    assert cfg.summary["healthy_windows"] > 0 and loaded.summary is None
    assert [i["path"] for i in cfg.inputs] == [str(a), str(b)]
    assert len(cfg.inputs[0]["sha256"]) == 64


def test_calibrate_options_on_real_logs_match_the_cli(tmp_path):
    paths = [data("euroc_groundtruth/V1_02_medium_state_groundtruth.csv"),
             data("euroc_groundtruth/V2_01_easy_state_groundtruth.csv")]
    run_cli("calibrate", "-q", *paths, "--cutoff", "fixed:25",
            "--per-bin-threshold", "--fp-rate", 0.02,
            "--threshold-pooling", "flights", "-o", tmp_path / "cli.yaml")
    cfg = lostplot.calibrate(paths, cutoff="fixed:25", per_bin_threshold=True,
                             fp_rate=0.02, threshold_pooling="flights",
                             created_utc=created_utc(tmp_path / "cli.yaml"))
    assert cfg.to_yaml() == (tmp_path / "cli.yaml").read_text()


@pytest.fixture(scope="module")
def sim_config(tmp_path_factory, sim_dir):
    d = tmp_path_factory.mktemp("cfg")
    run_cli("calibrate", "-q", sim_dir / "healthy1.csv", sim_dir / "healthy2.csv",
            "--name", "ekf", "-o", d / "ekf.yaml")
    return d / "ekf.yaml"


def detect_cli(tmp_path, stream_path, config_path):
    run_cli("detect", stream_path, "--config", config_path, "-o", tmp_path / "d.csv")
    return read_csv(tmp_path / "d.csv")


def assert_detect_equal(d, header, cols):
    assert list(d) == header
    numeric = ("t_end", "speed_mps", "cutoff_hz", "score", "threshold", "imu_score",
               "imu_ratio", "velocity_ratio", "combined", "joint_threshold")
    for name in numeric:
        if name in header:
            assert_same_numbers(d[name], cols[name], name)
    bins = numbers(cols["bin"])
    np.testing.assert_array_equal(d["bin"], np.where(np.isnan(bins), -1, bins))
    for name in ("flagged", "velocity_flagged"):
        if name in header:
            np.testing.assert_array_equal(d[name], numbers(cols[name]) == 1)
    assert list(d["status"]) == cols["status"]
    if "label" in header:
        assert_same_numbers(d["label"], cols["label"])


def test_detect_equals_the_cli(tmp_path, sim_dir, sim_config):
    header, cols = detect_cli(tmp_path, sim_dir / "faulty.csv", sim_config)
    d = lostplot.detect(lostplot.read(sim_dir / "faulty.csv"),
                        lostplot.Config.load(sim_config))
    assert_detect_equal(d, header, cols)
    assert d["flagged"].any() and (d["status"] == "warm-up").any()


def test_detect_on_a_real_failure_equals_the_cli(tmp_path):
    healthy = [data("ardupilot_sitl_gps_spoof/00000001.BIN"),
               data("ardupilot_sitl_gps_spoof/00000002.BIN")]
    spoofed = data("ardupilot_sitl_gps_spoof/00000235.BIN")
    # The config has the IMU channel (the logs' IMU and EKF attitude), so
    # both detects score the black box.
    run_cli("calibrate", "-q", *healthy, "-o", tmp_path / "ap.yaml")
    header, cols = detect_cli(tmp_path, spoofed, tmp_path / "ap.yaml")
    assert "imu_ratio" in header
    d = lostplot.detect(spoofed, tmp_path / "ap.yaml")
    assert_detect_equal(d, header, cols)
    assert d["flagged"].any() and np.isfinite(d["imu_ratio"]).any()
    # With a latency, as detect --imu-latency.
    run_cli("detect", spoofed, "--config", tmp_path / "ap.yaml", "--imu-latency", "0.03",
            "-o", tmp_path / "late.csv")
    header, cols = read_csv(tmp_path / "late.csv")
    assert_detect_equal(lostplot.detect(spoofed, tmp_path / "ap.yaml", imu_latency=0.03),
                        header, cols)


def test_detect_with_the_imu_columns_equals_the_cli(tmp_path):
    # A simulated flight with the IMU columns, a config with the imu block:
    # the black box's columns, as the CLI's; without the block, velocity only.
    for name, seed, fault in (("h", 1, None), ("f", 3, "noise_inflation")):
        args = ["simulate", "-q", "--scenario", "configs/sim/figure8.yaml", "--seed", str(seed),
                "--duration", "30", "--rate", "100", "--imu-columns", "-o", tmp_path / (name + ".csv")]
        if fault:
            args += ["--fault", "configs/faults/%s.yaml" % fault]
        run_cli(*args)
    run_cli("calibrate", "-q", tmp_path / "h.csv", "-o", tmp_path / "c.yaml")
    header, cols = detect_cli(tmp_path, tmp_path / "f.csv", tmp_path / "c.yaml")
    assert "combined" in header and "label" in header
    d = lostplot.detect(lostplot.read(tmp_path / "f.csv"), tmp_path / "c.yaml")
    assert_detect_equal(d, header, cols)
    # Some of the columns without the others: an input error, as the CLI's.
    s = lostplot.read(tmp_path / "f.csv")
    cut = lostplot.Stream(s.t, np.stack([s.vx, s.vy, s.vz], axis=1),
                          columns={"qw": s.columns["qw"]}, source="cut.csv")
    with pytest.raises(lostplot.InputError, match="needs the column"):
        lostplot.detect(cut, tmp_path / "c.yaml")


def test_online_detector_sample_by_sample_equals_detect(sim_dir, sim_config):
    s = lostplot.read(sim_dir / "faulty.csv")
    cfg = lostplot.Config.load(sim_config)
    d = lostplot.detect(s, cfg)
    det = lostplot.Detector(cfg)
    decisions = [x for x in (det.push(t, vx, vy, vz) for t, vx, vy, vz in
                             zip(s.t, s.vx, s.vy, s.vz)) if x is not None]
    assert len(decisions) == len(d["t_end"])
    np.testing.assert_array_equal([x.t_end for x in decisions], d["t_end"])
    np.testing.assert_array_equal([x.status for x in decisions], d["status"])
    np.testing.assert_array_equal([x.flagged for x in decisions], d["flagged"])
    scored = [x for x in decisions if x.scored]
    mask = np.isin(d["status"], ["ok", "extrapolated"])
    np.testing.assert_array_equal([x.score for x in scored], d["score"][mask])
    np.testing.assert_array_equal([x.threshold for x in scored], d["threshold"][mask])
    np.testing.assert_array_equal([x.bin for x in scored], d["bin"][mask])
    # A rejected sample raises and leaves the detector as it was.
    with pytest.raises(lostplot.InputError, match="rejected"):
        det.push(s.t[-1], 0.0, 0.0, 0.0)


def test_online_detector_with_imu_equals_serve_and_detect(tmp_path):
    # A simulated flight with the IMU columns and a config with the imu
    # block: each row as serve's lines (att, imu, velocity) into the online
    # Detector gives serve's decisions and detect's black-box flags.
    for name, seed, fault in (("h", 1, None), ("f", 3, "noise_inflation")):
        args = ["simulate", "-q", "--scenario", "configs/sim/figure8.yaml", "--seed", str(seed),
                "--duration", "30", "--rate", "100", "--imu-columns", "-o", tmp_path / (name + ".csv")]
        if fault:
            args += ["--fault", "configs/faults/%s.yaml" % fault]
        run_cli(*args)
    run_cli("calibrate", "-q", tmp_path / "h.csv", "-o", tmp_path / "c.yaml")
    header, cols = detect_cli(tmp_path, tmp_path / "f.csv", tmp_path / "c.yaml")
    assert "combined" in header
    s = lostplot.read(tmp_path / "f.csv")
    c = s.columns
    det = lostplot.Detector(tmp_path / "c.yaml")
    assert det.imu_on
    lines, decisions = [], []
    for i in range(len(s)):
        t = s.t[i]
        q = [c[k][i] for k in ("qw", "qx", "qy", "qz")]
        imu = [c[k][i] for k in ("ax", "ay", "az", "wx", "wy", "wz")]
        det.push_attitude(t, *q)
        det.push_imu(t, *imu)
        d = det.push(t, s.vx[i], s.vy[i], s.vz[i])
        if d is not None:
            decisions.append(d)
        lines.append("f,att," + ",".join(repr(float(x)) for x in [t] + q))
        lines.append("f,imu," + ",".join(repr(float(x)) for x in [t] + imu))
        lines.append("f," + ",".join(repr(float(x)) for x in (t, s.vx[i], s.vy[i], s.vz[i])))
    assert det.messages == []
    (tmp_path / "service.yaml").write_text(
        "schema_version: 1\ninput:\n  source: stdin\n  on_full: block\n"
        "status_interval_s: 0\nestimators:\n  - name: f\n    config: %s\n"
        "    stale_timeout_s: 30\n" % (tmp_path / "c.yaml"))
    served = subprocess.run([CLI, "serve", "--config", str(tmp_path / "service.yaml")],
                            input="\n".join(lines) + "\n", capture_output=True, text=True,
                            cwd=ROOT, check=True)
    events = [json.loads(l) for l in served.stdout.splitlines() if l.startswith("{")]
    served_decisions = [e for e in events if e.get("type") == "decision"]
    assert not [e for e in events if e.get("type") == "error"]
    assert len(decisions) == len(served_decisions) == len(cols["t_end"])
    assert [d.flagged for d in decisions] == [e["flagged"] for e in served_decisions]
    np.testing.assert_array_equal([d.flagged for d in decisions], numbers(cols["flagged"]) == 1)
    assert sum(d.flagged for d in decisions) > 5
    assert [d.status for d in decisions] == cols["status"]
    assert_same_numbers(np.array([d.t_end for d in decisions]), cols["t_end"], "t_end")
    assert_same_numbers(np.array([d.score for d in decisions]), cols["score"], "score")
    # Out of order and non-finite IMU samples raise; the detector goes on.
    with pytest.raises(lostplot.InputError, match="not after the previous IMU sample"):
        det.push_imu(s.t[-1], 0, 0, 9.8, 0, 0, 0)
    with pytest.raises(lostplot.InputError, match="not finite"):
        det.push_attitude(s.t[-1] + 1, float("nan"), 0, 0, 0)
    # A gap in the IMU: reported in messages, the IMU channel restarts.
    t0 = s.t[-1] + 1.0
    det.push_attitude(t0, 1, 0, 0, 0)
    det.push_imu(t0, 0, 0, 9.8, 0, 0, 0)
    det.push(t0, 0.0, 0.0, 0.0)
    assert any("imu gap" in m for m in det.messages), det.messages
    # Without the imu block: velocity only, and IMU samples are refused.
    h = lostplot.read(tmp_path / "h.csv")
    h = lostplot.Stream(h.t, np.stack([h.vx, h.vy, h.vz], axis=1), source="h.csv")
    velocity_only = lostplot.Detector(lostplot.calibrate([h]))
    assert not velocity_only.imu_on
    with pytest.raises(lostplot.ConfigError, match="no imu block"):
        velocity_only.push_imu(0.0, 0, 0, 9.8, 0, 0, 0)


@pytest.fixture(scope="module")
def imu_flights(tmp_path_factory):
    """A healthy and a faulty simulated flight with the IMU columns, and a
    config with the imu block calibrated on the healthy one."""
    d = tmp_path_factory.mktemp("imu")
    for name, seed, fault in (("h", 1, None), ("f", 3, "noise_inflation")):
        args = ["simulate", "-q", "--scenario", "configs/sim/figure8.yaml", "--seed", str(seed),
                "--duration", "30", "--rate", "100", "--imu-columns", "-o", d / (name + ".csv")]
        if fault:
            args += ["--fault", "configs/faults/%s.yaml" % fault]
        run_cli(*args)
    run_cli("calibrate", "-q", d / "h.csv", "-o", d / "c.yaml")
    return d / "h.csv", d / "f.csv", d / "c.yaml"


def push_rows(det, s, rows):
    """Gives `det` the rows of `s` as serve's lines (att, imu, velocity);
    returns the decisions."""
    c = s.columns
    decisions = []
    for i in rows:
        det.push_attitude(s.t[i], *[c[k][i] for k in ("qw", "qx", "qy", "qz")])
        det.push_imu(s.t[i], *[c[k][i] for k in ("ax", "ay", "az", "wx", "wy", "wz")])
        d = det.push(s.t[i], s.vx[i], s.vy[i], s.vz[i])
        if d is not None:
            decisions.append(d)
    return decisions


def test_online_decision_carries_each_channel_as_detect(tmp_path, imu_flights):
    # GIVEN a faulty flight with the IMU columns and a config with the imu
    # block, WHEN its rows go into the online Detector, THEN each Decision
    # holds what detect's CSV has for its window: both channels' ratios,
    # the IMU score, the combined score and its threshold, the velocity
    # channel's own flag and the joint one.
    _, faulty, config = imu_flights
    header, cols = detect_cli(tmp_path, faulty, config)
    s = lostplot.read(faulty)
    det = lostplot.Detector(config)
    decisions = push_rows(det, s, range(len(s)))
    assert len(decisions) == len(cols["t_end"])
    for name in ("imu_score", "imu_ratio", "velocity_ratio", "combined", "joint_threshold"):
        assert_same_numbers(np.array([getattr(d, name) for d in decisions]), cols[name], name)
    velocity_flagged = np.array([d.velocity_flagged for d in decisions])
    flagged = np.array([d.flagged for d in decisions])
    np.testing.assert_array_equal(velocity_flagged, numbers(cols["velocity_flagged"]) == 1)
    np.testing.assert_array_equal(flagged, numbers(cols["flagged"]) == 1)
    imu_ratio = numbers(cols["imu_ratio"])
    np.testing.assert_array_equal([d.imu_flagged for d in decisions], imu_ratio > 1)
    # The channels disagree somewhere, so the fields are not copies.
    assert (velocity_flagged != flagged).any()
    assert any(d.imu_flagged for d in decisions)
    assert "imu_ratio=" in repr(next(d for d in decisions if d.scored))
    # Velocity only: the IMU channel's fields are None, velocity_flagged
    # is the flag.
    h = lostplot.read(faulty)
    plain = lostplot.Stream(h.t, np.stack([h.vx, h.vy, h.vz], axis=1), source="f.csv")
    velocity_only = lostplot.Detector(lostplot.calibrate([plain]))
    d = next(x for x in (velocity_only.push(t, vx, vy, vz) for t, vx, vy, vz in
                         zip(h.t, h.vx, h.vy, h.vz)) if x is not None and x.scored)
    assert d.imu_score is None and d.imu_ratio is None and d.combined is None
    assert d.joint_threshold is None and d.imu_flagged is None
    assert d.velocity_flagged == d.flagged


def test_online_detector_keeps_the_last_messages(imu_flights):
    # GIVEN an online Detector keeping its last 5 messages, WHEN 12 IMU
    # samples out of order are refused, THEN each raises its own message,
    # the last 5 are kept and 7 counted as dropped; take_messages() drains.
    _, faulty, config = imu_flights
    s = lostplot.read(faulty)
    det = lostplot.Detector(config, max_messages=5)
    push_rows(det, s, range(300))
    assert det.messages == [] and det.messages_dropped == 0
    old = [float(s.t[10] + 0.001 * k) for k in range(12)]
    for t in old:
        with pytest.raises(lostplot.InputError, match=re.escape("imu sample at t = %r s" % t)):
            det.push_imu(t, 0, 0, 9.8, 0, 0, 0)
    assert len(det.messages) == 5 and det.messages_dropped == 7
    assert ["t = %r s" % t in m for m, t in zip(det.messages, old[7:])] == [True] * 5
    taken = det.take_messages()
    assert len(taken) == 5 and det.messages == [] and det.messages_dropped == 7
    # More than the service's 100 reports a second (Python has no wall
    # clock): every refusal still says its own sample.
    for k in range(150):
        t = float(s.t[20] + 1e-4 * k)
        with pytest.raises(lostplot.InputError, match=re.escape("imu sample at t = %r s" % t)):
            det.push_imu(t, 0, 0, 9.8, 0, 0, 0)
    assert len(det.messages) == 5 and det.messages_dropped == 152
    # The detector goes on deciding as before.
    assert push_rows(det, s, range(300, 400))
    with pytest.raises(lostplot.UsageError, match="max_messages"):
        lostplot.Detector(config, max_messages=0)


def test_read_takes_the_imu_topic_as_the_cli(tmp_path):
    path = data("px4_ulog_pyulog/sample_logging_tagged_and_default_params.ulg")
    default = lostplot.read(path)
    named = lostplot.read(path, imu_topic="sensor_combined")
    assert "ax" in default.columns and "ax" in named.columns
    np.testing.assert_array_equal(named.columns["ax"], default.columns["ax"])
    assert any("--imu-topic sensor_combined" in n for n in named.notes), named.notes
    off = lostplot.read(path, imu_topic="none")
    assert "ax" not in off.columns and "qw" not in off.columns
    np.testing.assert_array_equal(off.vx, default.vx)
    # A topic that is no IMU: the CLI's command-line error (exit code 2).
    code, message = cli_error("psd", "--imu-topic", "vehicle_attitude", path)
    with pytest.raises(lostplot.UsageError) as error:
        lostplot.read(path, imu_topic="vehicle_attitude")
    assert error.value.exit_code == code == 2
    assert "'vehicle_attitude'" in str(error.value) and "'vehicle_attitude'" in message


def test_simulate_writes_the_cli_stream_byte_for_byte(tmp_path, sim_dir):
    s = lostplot.simulate("configs/sim/figure8.yaml",
                          faults=["configs/faults/imu_vibration.yaml"], seed=3,
                          duration=30, rate=100)
    s.to_csv(tmp_path / "py.csv")
    assert (tmp_path / "py.csv").read_bytes() == (sim_dir / "faulty.csv").read_bytes()
    assert s.summary["outcome"] == "completed" and s.summary["samples"] == len(s)
    assert s.summary["faulty_windows"] > 0


def gil_released_during(call, attempts=5):
    """True when another Python thread ran while `call` was in C++.

    With a switch interval of minutes, a thread holding the GIL keeps it
    until it releases it itself; the spinning thread gives it back at every
    time.sleep(0). So the counter moves during `call` only if `call`
    released the GIL."""
    counter, done = [0], [False]

    def spin():
        while not done[0]:
            counter[0] += 1
            time.sleep(0)

    old = sys.getswitchinterval()
    sys.setswitchinterval(100.0)
    thread = threading.Thread(target=spin)
    thread.start()
    try:
        time.sleep(0.05)
        for _ in range(attempts):
            before = counter[0]
            call()
            if counter[0] > before:
                return True
        return False
    finally:
        done[0] = True
        sys.setswitchinterval(old)
        thread.join()


def test_gil_is_released_during_analysis_calibration_and_simulation(
        tmp_path, sim_config):
    # A long stream (30 min at 100 Hz), so that each call lasts long enough
    # for the other thread to be scheduled.
    rng = np.random.default_rng(7)
    t = np.arange(180000) / 100.0
    v = np.column_stack([np.sin(0.1 * t), np.cos(0.1 * t), 0 * t])
    s = lostplot.Stream(t, v + 0.01 * rng.standard_normal(v.shape))
    s.to_csv(tmp_path / "long.csv")
    cfg = lostplot.Config.load(sim_config)
    # The check itself: pure Python work, and C++ that keeps the GIL
    # (to_csv_text formats 180,000 rows holding it), never let the other
    # thread in.
    assert not gil_released_during(lambda: sum(range(200000)))
    assert not gil_released_during(s.to_csv_text)
    assert gil_released_during(lambda: lostplot.windows(s, tail_hz=(10,)))
    assert gil_released_during(lambda: lostplot.psd(s))
    assert gil_released_during(lambda: lostplot.read(tmp_path / "long.csv"))
    assert gil_released_during(lambda: lostplot.detect(s, cfg))
    assert gil_released_during(lambda: lostplot.calibrate([s], held_out_check=False))
    assert gil_released_during(lambda: lostplot.simulate(
        "configs/sim/figure8.yaml", seed=4, duration=10))
    # Two threads analysing at once give the answer of one after the other.
    expected = lostplot.windows(s, tail_hz=(10,))["tail_10hz"]
    results = [None, None]

    def work(i):
        results[i] = lostplot.windows(s, tail_hz=(10,))["tail_10hz"]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        np.testing.assert_array_equal(r, expected)


# Bad input of each kind: the CLI's message, and the class of its exit code.
def test_bad_csv_value_is_an_input_error_with_the_cli_message(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,vx,vy,vz\n0,0,0,0\n0.01,1,abc,0\n")
    code, message = cli_error("psd", bad)
    with pytest.raises(lostplot.InputError) as caught:
        lostplot.read(bad)
    assert str(caught.value) == message
    assert code == lostplot.InputError.exit_code == 3
    assert "bad.csv" in message and "3" in message and "abc" in message


def test_missing_file_is_an_input_error(tmp_path):
    code, message = cli_error("psd", tmp_path / "none.ulg")
    with pytest.raises(lostplot.InputError) as caught:
        lostplot.read(tmp_path / "none.ulg")
    assert str(caught.value) == message and code == 3


def test_bad_config_is_a_config_error_with_the_cli_message(tmp_path, sim_dir, sim_config):
    bad = tmp_path / "bad.yaml"
    bad.write_text(pathlib.Path(sim_config).read_text().replace(
        "fp_rate:", "fp_rat:", 1))
    code, message = cli_error("detect", sim_dir / "faulty.csv", "--config", bad)
    with pytest.raises(lostplot.ConfigError) as caught:
        lostplot.Config.load(bad)
    assert str(caught.value) == message
    assert code == lostplot.ConfigError.exit_code == 4


def test_rate_mismatch_is_a_config_error(tmp_path, sim_dir, sim_config):
    other = tmp_path / "fast.csv"
    lostplot.simulate("configs/sim/figure8.yaml", seed=5, duration=15,
                      rate=200).to_csv(other)
    code, message = cli_error("detect", other, "--config", sim_config)
    with pytest.raises(lostplot.ConfigError) as caught:
        lostplot.detect(lostplot.read(other), sim_config)
    assert str(caught.value) == message and code == 4


def test_unwritable_output_is_an_output_error(tmp_path, sim_config):
    target = tmp_path / "no" / "such" / "dir" / "c.yaml"
    cfg = lostplot.Config.load(sim_config)
    with pytest.raises(lostplot.OutputError) as caught:
        cfg.save(target)
    assert isinstance(caught.value, OSError)
    assert str(target) in str(caught.value)
    assert lostplot.OutputError.exit_code == 5


def test_parameter_out_of_range_is_a_usage_error(sim_dir):
    code, message = cli_error("calibrate", sim_dir / "healthy1.csv",
                              "--fp-rate", 0.9)
    with pytest.raises(lostplot.UsageError) as caught:
        lostplot.calibrate([sim_dir / "healthy1.csv"], fp_rate=0.9)
    assert str(caught.value) == message and code == 2
    assert isinstance(caught.value, ValueError)
    with pytest.raises(lostplot.UsageError):
        lostplot.calibrate([sim_dir / "healthy1.csv"], cutoff="median:3")
    with pytest.raises(ValueError):
        lostplot.Stream(np.zeros(3), np.zeros((3, 2)))
    with pytest.raises(lostplot.InputError, match="increase"):
        lostplot.Stream(np.array([0.0, 0.0, 1.0]), np.zeros((3, 3)))


def test_bad_scenario_is_a_config_error(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text((ROOT / "configs/sim/figure8.yaml").read_text().replace(
        "duration_s:", "duration_sec:", 1))
    code, message = cli_error("simulate", "--scenario", bad, "-o", tmp_path / "o.csv")
    with pytest.raises(lostplot.Error) as caught:
        lostplot.simulate(bad)
    assert str(caught.value) == message
    assert caught.value.exit_code == code


def test_help_is_useful():
    doc = lostplot.__doc__
    for name in ("read", "psd", "windows", "calibrate", "detect", "evaluate",
                 "Detector", "simulate", "InputError", "(m/s)^2/Hz"):
        assert name in doc
    for f in (lostplot.read, lostplot.psd, lostplot.windows, lostplot.calibrate,
              lostplot.detect, lostplot.simulate, lostplot.evaluate,
              lostplot.Detector, lostplot.Config, lostplot.Stream):
        assert f.__doc__ and re.search(r"\b(s|Hz|m/s)\b", f.__doc__), f


def test_evaluate_equals_evaluate_json(tmp_path, sim_dir, sim_config):
    faulty = sim_dir / "faulty.csv"
    run_cli("evaluate", "-q", faulty, "--config", sim_config, "--json",
            tmp_path / "m.json")
    m = lostplot.evaluate([lostplot.read(faulty)], str(sim_config))
    assert m == json.loads((tmp_path / "m.json").read_text())
    assert m["windows"] > 0 and 0 < m["recall"] <= 1


def test_evaluate_with_baselines_equals_the_cli(tmp_path, sim_dir, sim_config):
    inputs = [sim_dir / "faulty.csv", sim_dir / "healthy1.csv"]
    run_cli("evaluate", "-q", *inputs, "--config", sim_config, "--baselines",
            "--sweep-cutoff", "5,20", "--json", tmp_path / "m.json")
    m = lostplot.evaluate([lostplot.read(p) for p in inputs], str(sim_config),
                          baselines=True, sweep_cutoff=(5, 20))
    assert m == json.loads((tmp_path / "m.json").read_text())
    assert {b["name"] for b in m["baselines"]} >= {"spectral", "nis", "covariance"}
    # Healthy runs given as Streams: the same as the config's inputs by path.
    healthy = [lostplot.read(sim_dir / n) for n in ("healthy1.csv", "healthy2.csv")]
    m2 = lostplot.evaluate([lostplot.read(p) for p in inputs], str(sim_config),
                           baselines=True, sweep_cutoff=(5, 20), healthy=healthy)
    assert m2 == m


def test_evaluate_without_labels_is_an_input_error(tmp_path, sim_config):
    path = data("euroc_groundtruth/V1_02_medium_state_groundtruth.csv")
    with pytest.raises(lostplot.InputError, match="no labels"):
        lostplot.evaluate([path], sim_config)


def test_cmake_install_puts_an_importable_package(tmp_path):
    build = os.environ.get("LOSTPLOT_BUILD")
    if not build or shutil.which("cmake") is None:
        pytest.skip("LOSTPLOT_BUILD or cmake not set (run by ctest)")
    subprocess.run(["cmake", "--install", build, "--prefix", tmp_path],
                   check=True, capture_output=True)
    site = list(tmp_path.glob("lib/python3*/*-packages"))
    assert len(site) == 1 and (site[0] / "lostplot" / "__init__.py").exists()
    env = dict(os.environ, PYTHONPATH=str(site[0]))
    out = subprocess.run([sys.executable, "-c",
                          "import lostplot; print(lostplot.__file__)"],
                         env=env, capture_output=True, text=True, check=True)
    assert out.stdout.startswith(str(site[0]))
