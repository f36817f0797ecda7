# lostplot serve: the service config (SERVICE.yaml).
# Every key is listed with its unit and range; keys not listed here are
# errors. Relative paths are relative to this file's folder.
schema_version: 1                # Schema of this file; this build reads 1.

input:
  source: udp                    # stdin | udp (datagrams on 127.0.0.1 only).
  udp_port: 47800                # UDP port on 127.0.0.1, [0, 65535]; 0 = a free
                                 # port (reported in the "start" line).
  format: auto                   # auto | csv | json. CSV: name,t,vx,vy,vz
                                 # (s, m/s body frame), and for a config with
                                 # an imu block name,imu,t,ax,ay,az,wx,wy,wz
                                 # (m/s^2, rad/s body frame) and
                                 # name,att,t,qw,qx,qy,qz (world from body,
                                 # stamped like the velocity; CSV only);
                                 # JSON: {"estimator":..,
                                 # "t":..,"vx":..,"vy":..,"vz":..}; auto: a line
                                 # starting with '{' is JSON.
  queue_capacity: 4096           # Lines held between reader and detectors,
                                 # [1, 1e6]; all allocated at start.
  max_line_bytes: 512            # Longest line, bytes, [64, 65536]; longer
                                 # lines are reported and dropped.
  on_full: drop                  # drop (counted) | block (stdin only: the
                                 # reader waits; lossless replay of a file).
  max_speed_mps: 1e4             # Largest |vx|,|vy|,|vz| (each, not the
                                 # norm), m/s, [1e-3, 1e7]; a sample beyond
                                 # it (a diverged estimator), NaN or inf
                                 # gives an "invalid" decision, counted, and
                                 # restarts the window.

emit_decisions: true             # true: a JSON line per decision (every
                                 # 0.1 s per estimator); false: only health
                                 # changes, errors, status.
status_interval_s: 10            # Seconds between status lines, [0, 86400];
                                 # 0 = only on request (!status).
max_errors_per_s: 100            # Error lines per second at most, [1, 1e6];
                                 # the rest are counted in the status.

estimators:
  - name: dlio                   # Tag of input lines, 1-64 of [A-Za-z0-9_.-].
    config: dlio.yaml            # Detector config from `lostplot calibrate`.
    learned_config: dlio.learned.yaml  # Where !commit writes the learned
                                 # config; used at start when present and
                                 # valid. Empty: commit is refused.
    stale_timeout_s: 0.5         # Wall time without a sample before the
                                 # estimator is stale, s, (0, 3600].
    hysteresis:
      degrade_after: 3           # Consecutive flagged windows for healthy ->
                                 # degraded, [1, 10000].
      recover_after: 10          # Consecutive clear windows for degraded ->
                                 # healthy, [1, 10000].
    learn:
      enabled: true              # Allocate self-calibration statistics at
                                 # start (needed for !healthy and !commit).
      max_speed_mps: 5.0         # Speeds the statistics (and the learned
                                 # table) cover, m/s, (0, 1000].
      histogram_min_m2_s2: 1.0e-12  # Tail-power histogram range, (m/s)^2:
      histogram_max_m2_s2: 1.0e+3   # 0 < min < 1, min < max <= 1e12.
      bins_per_decade: 100       # Log buckets per decade, [1, 10000]; the
                                 # quantile error bound is 10^(0.5/n) - 1
                                 # (1.16 % at 100).
      max_flights: 100           # Learned flights kept apart (each
                                 # !healthy,on or !flight starts one), [1, 10000].
      threshold_pooling: next_flight  # !commit's threshold: next_flight
                                 # (calibrate's default), flights or windows.
      stats: dlio.stats          # Where !commit writes the mergeable
                                 # statistics; empty = not written.
  - name: rio
    config: rio.yaml
    stale_timeout_s: 0.5
  - name: rovio
    config: rovio.yaml
    stale_timeout_s: 1.0
    hysteresis:
      degrade_after: 2
      recover_after: 5
