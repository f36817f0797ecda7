"""lostplot: tell when a robot's state estimator has lost the plot.

The C++ engine of the ``lostplot`` command line, from Python and NumPy: the
same readers, the same numbers (equal to the last digit the CLI prints), no
second implementation.

Functions (each mirrors a CLI command)::

    s = lostplot.read("flight.ulg")              # lostplot psd/detect/... FILE
    f, p = lostplot.psd(s)                       # lostplot psd
    w = lostplot.windows(s, band=(10, 40))       # lostplot psd --sliding
    cfg = lostplot.calibrate([s1, s2, "log3.csv"], name="dlio")
    cfg.save("dlio.yaml"); cfg = lostplot.Config.load("dlio.yaml")
    d = lostplot.detect(s, cfg)                  # lostplot detect
    m = lostplot.evaluate([s1, s2], cfg)         # lostplot evaluate --json
    det = lostplot.Detector(cfg)                 # online: det.push(t, vx, vy, vz)
                                                 # (and push_imu, push_attitude)
    s = lostplot.simulate("configs/sim/figure8.yaml", seed=3)  # lostplot simulate

Units: time in s, velocity in m/s (body frame), PSD in (m/s)^2/Hz, powers
and scores in (m/s)^2, frequencies in Hz.

Memory: a Stream's arrays (``t``, ``vx``, ``vy``, ``vz``, ``label`` and the
``columns``) are read-only NumPy views of the C++ stream, not copies; ``v``
(N, 3) is a new array (the stream keeps its axes apart). Results are C++
buffers handed to NumPy without a copy.

Errors raise a subclass of :class:`lostplot.Error` whose message is the CLI's
(file, line, column and value) and whose ``exit_code`` is the CLI's:
:class:`UsageError` (2, also a ValueError), :class:`InputError` (3),
:class:`ConfigError` (4), :class:`OutputError` (5, also an OSError),
:class:`UnavailableError` (6).

Threads: the GIL is released while C++ reads, analyses, calibrates, detects
and simulates, so a thread pool runs several flights at once.
"""

import json as _json

from . import _lostplot as _core
from ._lostplot import (ConfigError, Decision, Error, InputError, OutputError,
                        UnavailableError, UsageError)

__version__ = _core.__version__

__all__ = [
    "Stream", "Config", "Decision", "Detector", "read", "psd", "windows",
    "calibrate", "detect", "evaluate", "simulate", "Error", "UsageError",
    "InputError", "ConfigError", "OutputError", "UnavailableError",
]

Stream = _core.Stream
Stream.__doc__ = """A velocity stream: samples in time with body-frame velocity.

Stream(t, v, label=None, columns=None, source="<arrays>") makes one from
arrays (copied): t (N,) in s, strictly increasing; v (N, 3) in m/s, body
frame; label (N,) 0 healthy, 1 faulty, -1 or NaN unknown; columns a dict of
(N,) arrays (``vx_true``, ``vy_true``, ``vz_true`` in m/s are the truth,
others are kept, e.g. ``var_vx`` or ``nis``).

Attributes (read-only views unless said):
  t (N,) s; vx, vy, vz (N,) m/s; v (N, 3) m/s (a new array);
  label (N,) int8 or None; columns: dict of (N,) float64 views (truth, then
  the other numeric columns); fault: list of str or None; source (the name
  used in messages); path (the file read, or ""); notes (what the reader did:
  rotations, skipped records); comments (the CSV's '#' lines); summary (a
  simulated run's summary, else {}); rate_hz (median sample rate, Hz).
Methods: len(s); s.to_csv(path) writes the stream CSV (atomically, the
bytes `lostplot simulate -o` writes); s.to_csv_text().
"""


class Config:
    """A detector config (the YAML that ``lostplot calibrate`` writes).

    Config.load(path) reads one (ConfigError naming the key and line on a bad
    file); Config.from_yaml(text); cfg.save(path) writes it atomically, byte
    for byte what the CLI writes; cfg.to_yaml().

    Attributes: name (estimator), sample_rate_hz (Hz), window_s and hop_s
    (s), fp_rate, bin_width_mps (m/s), cutoff_rule, threshold_rule,
    threshold (the global threshold, (m/s)^2), bins (dict of arrays per speed
    bin: speed_min_mps, speed_max_mps, healthy_windows, cutoff_hz,
    threshold_m2_s2 (the bin's threshold in use), extrapolated, source),
    inputs (provenance per calibration input, with the held-out fraction),
    summary (what calibrate() did; None for a loaded config).
    """

    def __init__(self, _core_config):
        self._c = _core_config

    @staticmethod
    def load(path):
        """Reads a config YAML file."""
        return Config(_core.Config.load(str(path)))

    @staticmethod
    def from_yaml(text, source="<string>"):
        """Parses config YAML text; `source` prefixes error messages."""
        return Config(_core.Config.from_yaml(text, source))

    def save(self, path):
        """Validates and writes the config YAML to `path` atomically."""
        self._c.save(str(path))

    def to_yaml(self):
        """The config as the YAML text save() writes."""
        return self._c.to_yaml()

    def __getattr__(self, name):
        if name == "_c":
            raise AttributeError(name)
        return getattr(self._c, name)

    def __repr__(self):
        return ("Config(name=%r, sample_rate_hz=%g, bins=%d, threshold=%.6g)"
                % (self.name, self.sample_rate_hz, len(self.bins["cutoff_hz"]),
                   self.threshold))


def _stream(item, topic=None, frame=None, instance=None, from_poses=False):
    if isinstance(item, Stream):
        return item
    return read(item, topic=topic, frame=frame, instance=instance,
                from_poses=from_poses)


def read(path, topic=None, frame=None, instance=None, from_poses=False,
         imu_topic=None):
    """Reads a velocity log of any format the CLI reads, chosen by content.

    PX4 ULog, ArduPilot DataFlash, ROS 1 bags, ROS 2 MCAP / .db3 / bag
    folder, EuRoC / OpenVINS / VINS-Mono CSV, TUM and the stream CSV.
    topic, instance: which series (as --topic / --instance; see
    `lostplot inspect`); frame: None (body frame: world-frame velocity is
    rotated with the logged attitude, refused without it) or "world" (accept
    world-frame velocity, a note says so); from_poses: differentiate poses;
    imu_topic: the IMU for the IMU channel, as --imu-topic (None: the
    format's default choice; "none": no IMU columns).
    Returns a Stream (times in s on the log's clock, velocity in m/s; with
    the log's IMU and attitude, the columns qw,qx,qy,qz,ax,ay,az,wx,wy,wz).
    Raises InputError naming the file and offset or line.
    """
    return _core.read(str(path), topic or "", -1 if instance is None else
                      int(instance), bool(from_poses), frame or "",
                      imu_topic or "")


def psd(stream, rate=None, nperseg=None, window_s=1.0):
    """The Welch PSD of a whole log, as ``lostplot psd``.

    stream: a Stream or a path; rate: Hz (default the median rate); nperseg:
    segment length L in samples (default N/2 of the window_s window).
    Returns (f, p): f (K,) in Hz and p (K, 4) in (m/s)^2/Hz, columns x, y,
    z and their sum; equal to scipy.signal.welch(hann, L, L//2).
    """
    return _core.psd(_stream(stream), rate, int(nperseg or 0), float(window_s))


def _bands(band):
    if band is None:
        return []
    if len(band) == 2 and all(isinstance(x, (int, float)) for x in band):
        return [(float(band[0]), float(band[1]))]
    return [(float(lo), float(hi)) for lo, hi in band]


def windows(stream, band=None, tail_hz=(), rate=None, nperseg=None,
            window_s=1.0, hop_s=0.1):
    """Sliding-window metrics, as ``lostplot psd --sliding``.

    One entry per 1 s window every 0.1 s (window_s, hop_s in s). band: None,
    (F1, F2) or a list of them, Hz; tail_hz: frequencies F, Hz, for the tail
    power over [F, fs/2] (those above fs/2 are left out, as the CLI does;
    none by default, where the CLI's --tail-hz defaults to 4,10,25).
    Returns a dict of (W,) float64 arrays named as the CLI's CSV columns:
    t_end (s), speed_mps, total_power ((m/s)^2), centroid_hz, bandwidth_hz,
    entropy_bits, tail_<F>hz ((m/s)^2), then band_<F1>_<F2>hz_power,
    _centroid_hz, _bandwidth_hz, _entropy_bits per band.
    """
    if isinstance(tail_hz, (int, float)):
        tail_hz = [tail_hz]
    return _core.windows(_stream(stream), _bands(band),
                         [float(f) for f in tail_hz], rate, int(nperseg or 0),
                         float(window_s), float(hop_s))


def calibrate(inputs, name="", cutoff="detectable", fp_rate=0.015,
              per_bin_threshold=False, speed_model=False,
              threshold_pooling="next-flight", extrapolated_threshold="scaled",
              held_out_check=True,
              bin_width=0.1, rate=None, window_s=1.0, hop_s=0.1, nperseg=None,
              topic=None, frame=None, created_utc=None):
    """Learns a detector config from healthy logs, as ``lostplot calibrate``.

    inputs: Streams and/or paths (read with topic / frame). cutoff:
    "detectable" (the default: one cut-off where an added disturbance is
    most detectable), or the paper's "relative[:FRACTION]" (0.005),
    "absolute[:POWER]" ((m/s)^2) or "fixed:HZ"; fp_rate: healthy fraction
    the threshold lets through, (0, 0.5]; threshold_pooling: "next-flight"
    (default), "windows" (the paper's) or "flights"; extrapolated_threshold:
    "scaled" (default: beyond the calibrated speeds the threshold grows with
    speed squared) or "global"; bin_width: speed bin
    width, m/s; rate: Hz (default the first input's median rate); window_s,
    hop_s: s; nperseg: samples; created_utc: the provenance time stamp
    (default now, ISO 8601). Windows labelled faulty are left out.
    Returns a Config whose ``summary`` says what calibration did; it saves
    byte for byte what the CLI writes with the same inputs and time stamp.
    """
    streams = [_stream(i, topic=topic, frame=frame) for i in inputs]
    return Config(_core.calibrate(
        streams, name, str(cutoff), float(fp_rate), bool(per_bin_threshold),
        bool(speed_model), str(threshold_pooling), str(extrapolated_threshold),
        bool(held_out_check),
        float(bin_width), rate, float(window_s), float(hop_s),
        int(nperseg or 0), created_utc))


def _config(config):
    if isinstance(config, Config):
        return config._c
    return _core.Config.load(str(config))


def detect(stream, config, imu_latency=None):
    """Runs the detector over a log, as ``lostplot detect FILE``.

    stream: a Stream or a path; config: a Config or a path. Returns a dict
    of (D,) arrays, one entry per decision (every hop), named as detect's
    CSV columns: t_end (s), speed_mps, bin (-1 when unscored), cutoff_hz,
    score ((m/s)^2 over [cutoff, fs/2]), threshold ((m/s)^2), flagged
    (bool), status ("ok", "warm-up", "dropout", "extrapolated"), and label
    (int8) when the stream has labels or truth. Unscored decisions have NaN
    where the CSV leaves a field empty. Raises ConfigError when the
    stream's rate differs from the config's by over 1 %.

    The IMU channel (detector/IMU_CONSISTENCY.md) is on, as in the CLI,
    when the config has an imu block and the stream the columns
    qw,qx,qy,qz,ax,ay,az,wx,wy,wz (read() attaches them from a log's IMU
    and attitude): flagged is then the black box's decision and after
    status come imu_score ((m/s^2)^2), imu_ratio, velocity_ratio, combined,
    joint_threshold and velocity_flagged (bool), NaN where the CSV is
    empty. Those keys are there exactly when the channel is on.
    imu_latency (s, [-1, 1]; None: the config's imu.latency_s) is detect's
    --imu-latency. Some IMU columns without the others raise InputError.
    """
    return _core.detect(_stream(stream), _config(config),
                        None if imu_latency is None else float(imu_latency))


class Detector:
    """The online detector: one sample at a time, a Decision every hop.

    det = Detector(config); det.push(t, vx, vy, vz) takes one sample (t in s
    strictly increasing, velocity in m/s, body frame) and returns None or a
    Decision (t_end, speed_mps, bin, cutoff_hz, score, threshold,
    window_flagged, flagged, status, scored, velocity_flagged), the same as
    detect() gives at that sample. A non-finite time or a time not after
    the previous one raises InputError and leaves the detector unchanged.
    det.reset() forgets every sample and message. Not thread-safe: one per
    stream.

    With the config's imu block (det.imu_on) the IMU channel is on and the
    detector takes the samples as ``lostplot serve`` takes its lines:
    det.push_imu(t, ax, ay, az, wx, wy, wz) (t in s on the estimator's
    clock, before the config's imu.latency_s is subtracted; specific force
    m/s^2 and angular rate rad/s, body frame; the line name,imu,...) and
    det.push_attitude(t, qw, qx, qy, qz) (world from body; name,att,...),
    each before the velocity sample they cover, in time order. A Decision's
    flagged is then the black box's joint decision, as serve's; score and
    threshold stay the velocity channel's, and it has what detect()'s IMU
    columns have for the window: imu_score ((m/s^2)^2), imu_ratio and
    velocity_ratio (each channel's score over its own threshold), combined
    and joint_threshold (decades; flagged is combined > joint_threshold),
    velocity_flagged (the velocity channel alone) and imu_flagged
    (imu_ratio > 1); NaN where detect's CSV is empty. With the channel off
    those are None, but velocity_flagged, which is flagged.

    What serve reports on the way (an IMU gap, a missing attitude: the IMU
    channel restarts, velocity goes on; a refused sample) is in
    det.messages: the last `max_messages` (>= 1; default 1000) reports,
    oldest first, so that a long run's memory stays bounded; older ones are
    counted in det.messages_dropped. det.take_messages() returns the kept
    reports and forgets them (the dropped count stays). An IMU or attitude
    sample that serve drops (not after the previous one, not finite, a
    quaternion far from unit norm) raises InputError with its report;
    push_imu / push_attitude without the imu block raise ConfigError.
    """

    def __init__(self, config, max_messages=1000):
        self._d = _core.Detector(_config(config), int(max_messages))

    def push(self, t, vx, vy, vz):
        """Takes one sample; returns a Decision when a hop completes."""
        return self._d.push(t, vx, vy, vz)

    def push_imu(self, t, ax, ay, az, wx, wy, wz):
        """Takes one IMU sample (s, m/s^2, rad/s; body frame)."""
        self._d.push_imu(t, ax, ay, az, wx, wy, wz)

    def push_attitude(self, t, qw, qx, qy, qz):
        """Takes one attitude sample (s; quaternion world from body)."""
        self._d.push_attitude(t, qw, qx, qy, qz)

    def reset(self):
        """Forgets all samples and the debounce history."""
        self._d.reset()

    @property
    def imu_on(self):
        """Whether the IMU channel is on (the config has the imu block)."""
        return self._d.imu_on

    @property
    def messages(self):
        """The last max_messages reports of the IMU path, oldest first
        (list of str)."""
        return self._d.messages

    @property
    def messages_dropped(self):
        """How many reports were forgotten to keep max_messages (int)."""
        return self._d.messages_dropped

    def take_messages(self):
        """Returns the kept reports (list of str) and forgets them."""
        return self._d.take_messages()

    @property
    def config(self):
        """The detector's Config."""
        return Config(self._d.config)


def simulate(scenario, faults=(), seed=1, duration=None, rate=None):
    """Simulates one quadrotor flight, as ``lostplot simulate``.

    scenario: scenario YAML (configs/sim/NAME.yaml); faults: fault YAML
    files (configs/faults/F.yaml); seed: random seed; duration: s and rate:
    EKF output rate, Hz (default the scenario's). Returns a Stream with
    truth, labels, fault names and the EKF's var_vx.. and nis columns, and
    the run's ``summary``; s.to_csv(path) writes the bytes the CLI writes.
    """
    if not hasattr(_core, "simulate"):
        raise UnavailableError("lostplot was built without the simulation")
    if isinstance(faults, str):
        faults = [faults]
    return _core.simulate(str(scenario), [str(f) for f in faults], int(seed),
                          duration, rate)


def evaluate(inputs, config, baselines=False, sweep_cutoff=(4, 10, 12, 25, 30, 45),
             healthy=None, topic=None, frame=None):
    """Scores a config on labelled logs, as ``lostplot evaluate --json``.

    inputs: Streams and/or paths with labels or truth; config: a Config or
    a path; sweep_cutoff: fixed cut-offs to sweep, Hz; baselines: also the
    covariance, NIS and velocity-jump baselines, learned on `healthy`
    (Streams or paths; default the config's calibration inputs, read with
    topic / frame as the inputs are). Returns the
    dict that ``evaluate --json`` writes (precision, recall, f1, pr_auc,
    events, sweep, and with baselines: baselines, baselines_skipped,
    by_fault).
    """
    streams = [_stream(i, topic=topic, frame=frame) for i in inputs]
    healthy_streams = None
    if healthy is not None:
        healthy_streams = [_stream(i, topic=topic, frame=frame) for i in healthy]
    if not hasattr(_core, "evaluate"):
        raise UnavailableError("evaluate is not in this build")
    text = _core.evaluate(streams, _config(config), bool(baselines),
                          [float(f) for f in sweep_cutoff], healthy_streams,
                          "" if isinstance(config, Config) else str(config),
                          topic or "", frame or "")
    return _json.loads(text)
