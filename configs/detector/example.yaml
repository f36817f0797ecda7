# Example lostplot detector config, every key explained (unit, range).
# `lostplot calibrate` writes files of this form; `lostplot detect` and
# `lostplot evaluate` read them. Unknown keys, wrong types, out-of-range
# values and an unknown schema_version are errors that name the key.
# Keys marked (required) must be present; the others take the default shown.

schema_version: 1        # (required) config format version; this lostplot reads 1
estimator: "dlio"        # estimator the config was learned for, free text

signal:                  # (required) how windows are made (METHOD.md, "Signal")
  sample_rate_hz: 100    # (required) nominal input rate fs, Hz, (0, 1e5]; inputs
                         #   whose median rate differs by more than 1 % are refused
  window_s: 1            # window W actually used, s, (0, 3600]; default 1
  window_samples: 100    # N = max(round(W fs), min_window_samples), samples; only
                         #   checked against window_s and sample_rate_hz
  hop_s: 0.1             # hop H between decisions, s, (0, window_s]; default 0.1
  segment_length: 50     # Welch segment length L, samples; 0 = N/2; [N/2, N]
  min_window_samples: 20 # the window grows to hold this many samples, [4, 1e7]
  max_gap_periods: 2.5   # a gap over this many periods resets the window
                         #   (a dropout, not a failure), [1.01, 1e6]

speed_bins:              # speed binning of windows
  bin_width_mps: 0.1     # bin b covers window speeds [b w, (b+1) w), m/s, (0, 100]

cutoff:                  # the rule calibration used for each bin's cut-off f_co
  rule: relative         # relative | absolute | fixed | detectable (calibrate's
                         #   default: one f_co for every bin, where added white
                         #   noise is most detectable; calib/DETECTABLE.md)
  fraction: 0.005        # relative: lowest f_k with median tail power <= this
                         #   fraction of the median total power, (0, 1)
  power_m2_s2: 1e-05     # absolute: lowest f_k with median tail power <= this,
                         #   (m/s)^2, (0, 1e6]
  fixed_hz: 0            # fixed: the one cut-off for all bins, Hz, [0, fs/2]

threshold:               # (required) a window is flagged when score > threshold
  rule: pooled           # pooled (one value) | per_bin (bins' own where they
                         #   have min_bin_windows windows)
  fp_rate: 0.015         # healthy fraction meant to exceed it, (0, 0.5]
  value_m2_s2: 9.59e-04  # (required) global threshold on the score, (m/s)^2, >= 0
  min_bin_windows: 200   # per_bin: fewest healthy windows for a bin's own
                         #   threshold, [1, 1e9]
  pooling: windows       # windows (the paper: fp_rate of all calibration
                         #   windows exceed it) | flights (the rate expected
                         #   on a new flight; calibrate --threshold-pooling)
                         #   | next_flight (calibrate's default: the larger of
                         #   flights and the loudest flight's own quantile)
  # With pooling flights or next_flight calibration also writes (informational):
  #   flights: 3               flights whose own quantile entered, [0, 1e9]
  #   flight_spread_log: 0.3   predictive sd of the flight effect, ln, [0, 100]
  #   flight_factor: 1.17      factor on the windows-pooled threshold, > 0

fallback:                # bins with too few healthy windows
  method: nearest_below  # nearest_below | speed_model
  min_bin_windows: 20    # fewer healthy windows than this: fallback, [1, 1e9]

debounce:                # flag when k of the last n scored windows exceed;
  k: 1                   #   [1, n]; k = n = 1 (default) is off, as in the paper
  n: 1                   #   [1, 1000]

# (required) The per-bin table, contiguous from 0 m/s. Per bin:
#   speed_min_mps, speed_max_mps  the bin's speed range, m/s (checked)
#   healthy_windows               healthy calibration windows in it, >= 0
#   cutoff_hz                     (required) f_co, Hz, [0, fs/2]; the score is
#                                 the power over [f_co, fs/2], (m/s)^2
#   threshold_m2_s2               per-bin threshold, (m/s)^2, or null (global);
#                                 with rule pooled, finite only in extrapolated
#                                 bins beyond the calibrated speeds (x speed^2)
#   extrapolated                  true when the bin lacked own healthy windows;
#                                 its decisions have status "extrapolated"
#   source                        measured | nearest_below | nearest_above |
#                                 speed_model
# Window speeds beyond the last bin use the last bin (status extrapolated).
bins:                    # (required) the per-bin table described above
  - {speed_min_mps: 0, speed_max_mps: 0.1, healthy_windows: 812, cutoff_hz: 12, threshold_m2_s2: null, extrapolated: false, source: measured}
  - {speed_min_mps: 0.1, speed_max_mps: 0.2, healthy_windows: 430, cutoff_hz: 14, threshold_m2_s2: null, extrapolated: false, source: measured}
  - {speed_min_mps: 0.2, speed_max_mps: 0.3, healthy_windows: 95, cutoff_hz: 16, threshold_m2_s2: null, extrapolated: false, source: measured}
  - {speed_min_mps: 0.3, speed_max_mps: 0.4, healthy_windows: 3, cutoff_hz: 16, threshold_m2_s2: null, extrapolated: true, source: nearest_below}

# speed_model (optional; written by calibrate --speed-model): monotone curves
#   y(s) = offset + direction sum_j increments[j] / (1 + exp(-(s - knots_mps[j]) / width_mps))
# with increments >= 0, fitted with Ceres to the populated bins (Huber loss,
# weights = window counts) in the direction that fits them better.
speed_model:             # optional, see above
  fitted_bins: 3            # populated bins the fit used, >= 0
  cutoff_rms_hz: 0.4        # weighted RMS residual of the cut-off fit, Hz, >= 0
  log10_threshold_rms: 0.1  # weighted RMS residual of log10 threshold, >= 0
  cutoff_hz:                # f_co(s), Hz
    offset: 11.5            # value far below the first knot
    direction: 1            # 1 non-decreasing, -1 non-increasing; default 1
    width_mps: 0.1          # sigmoid width, m/s, > 0
    knots_mps: [0.05, 0.15, 0.25]  # sigmoid centres, m/s
    increments: [0.5, 2, 2]        # step heights, >= 0 (monotone)
  log10_threshold:          # log10 of the threshold(s), log10 (m/s)^2
    offset: -3.1            # value far below the first knot
    direction: 1            # 1 non-decreasing, -1 non-increasing; default 1
    width_mps: 0.1          # sigmoid width, m/s, > 0
    knots_mps: [0.05, 0.15, 0.25]  # sigmoid centres, m/s
    increments: [0, 0.05, 0.1]     # step heights, >= 0 (monotone)

# imu (optional): the IMU consistency channel (detector/IMU_CONSISTENCY.md).
# `lostplot calibrate` writes it when every calibration input has the columns
# qw,qx,qy,qz,ax,ay,az,wx,wy,wz; without it detect and serve score the
# velocity channel alone and say the channel is off.
imu:                        # the IMU channel; optional, see above
  gravity_mps2: 9.80665     # g, m/s^2, world z up, [9, 10.5]; default 9.80665
  bias_horizon_s: 10        # the IMU bias is the median of the window-long block
                            #   means over this long before each window (scored
                            #   only with all of it), s, [1, 600]; default 10
  latency_s: 0              # IMU-to-estimator latency subtracted from the IMU's
                            #   stamps, s, [-1, 1]; default 0 (detect --imu-latency
                            #   overrides it)
  threshold: 3.1            # (required) the IMU channel alone flags when
                            #   score / bin median > this, > 0
  joint_threshold: 1.84     # (required) the black box flags when -log10 of the
                            #   joint healthy tail probability exceeds this
                            #   (each channel's ratio turned into the fraction
                            #   of healthy windows reaching it, p = 1 - (1 -
                            #   min p)^k over the k channels scoring the window),
                            #   > 0; calibrated so that fp_rate of the healthy
                            #   windows exceed it
  healthy_windows: 1340     # healthy windows the IMU channel scored, >= 0
  tail_step_decades: 0.125  # entry k of the two tails below is for the tail
                            #   fraction 10^(-k step) of the healthy windows,
                            #   (0, 1]; default 0.125
  velocity_tail_log10: [-3.1, -2.4, -2.1, -1.9, -1.7, -1.55, -1.4, -1.25, -1.1, -0.95, -0.8, -0.65, -0.5, -0.35, -0.18, 0.02, 0.1, 0.17, 0.24, 0.3, 0.36, 0.42, 0.48, 0.54, 0.6, 0.66]  # (required)
                            # log10 of the velocity ratio (score /
                            #   its bin's threshold) that fraction 10^(-k step)
                            #   of the healthy windows reach or exceed, k = 0,
                            #   1, ... while one window is left; non-decreasing
  imu_tail_log10: [-3.5, -1.6, -1.3, -1.12, -0.98, -0.86, -0.76, -0.66, -0.57, -0.48, -0.4, -0.31, -0.22, -0.14, -0.06, 0.01, 0.08, 0.14, 0.2, 0.26, 0.31, 0.36, 0.41, 0.46, 0.51, 0.56]  # (required)
                            # the same for the IMU ratio (score /
                            #   bin median / threshold); past the last entry
                            #   both tails continue with their last decade's
                            #   slope
  bins:                     # (required) per bin of speed_bins.bin_width_mps,
                            #   contiguous from 0 m/s (speeds beyond the last
                            #   bin use the last bin):
                            #   median_score_m2_s4: median healthy IMU score,
                            #     (m/s^2)^2, > 0
                            #   extrapolated: true when taken from another bin
    - {speed_min_mps: 0, speed_max_mps: 0.1, median_score_m2_s4: 0.0021, extrapolated: false}
    - {speed_min_mps: 0.1, speed_max_mps: 0.2, median_score_m2_s4: 0.0025, extrapolated: false}
    - {speed_min_mps: 0.2, speed_max_mps: 0.3, median_score_m2_s4: 0.0031, extrapolated: false}
    - {speed_min_mps: 0.3, speed_max_mps: 0.4, median_score_m2_s4: 0.0031, extrapolated: true}

provenance:                 # where the config came from (informational)
  tool_version: "0.1.0"     # lostplot version that wrote it
  created_utc: "2026-01-31T12:00:00Z"  # ISO 8601, UTC
  windows: 1340             # analysis windows in all inputs, >= 0
  healthy_windows: 1340     # windows used (not labelled faulty), >= 0
  excluded_faulty_windows: 0  # windows labelled faulty and left out, >= 0
  calibration_flagged_fraction: 0.0149  # healthy windows the config flags, [0, 1]
  inputs:                   # per input: path as given, SHA-256, counts
    - {path: "flights/dlio_healthy_01.csv", sha256: "", samples: 13500, windows: 1340, healthy_windows: 1340, excluded_faulty_windows: 0}
  # With two or more inputs each entry also has held_out_flagged_fraction:
  # the fraction of its healthy windows that a calibration on the other
  # inputs alone flags, [0, 1] (the held-out check).
