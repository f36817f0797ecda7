# Paper-like campaign: healthy and faulty flights over the paper's three
# estimator rates (RoVIO-like 30 Hz camera, DLIO-like 100 Hz LiDAR, RIO-like
# 200 Hz radar), about 100 minutes of flight (the paper had 23), in well under
# 3 minutes on 2 cores. Paths are relative to this file; `none` is healthy.
schema_version: 1                # schema of this file; must be 1
name: paper                      # campaign name (text)
imu_columns: true                # add attitude and IMU columns (issue 16); default false
groups:
  # Healthy flights for calibration: every scenario, two seeds, three rates.
  - scenarios: [../sim/hover.yaml, ../sim/figure8.yaml, ../sim/circle.yaml,
                ../sim/lawnmower.yaml, ../sim/waypoints.yaml, ../sim/aggressive.yaml]  # scenario files
    faults: [none]               # fault files or none
    seeds: [11, 12]              # run seeds, non-negative integers
    rates_hz: [30, 100, 200]     # EKF output rates, Hz, each [1, 1000]
  # Camera-like estimator at 30 Hz.
  - scenarios: [../sim/figure8.yaml, ../sim/circle.yaml, ../sim/hover.yaml]  # scenario files
    faults: [none, ../faults/noise_inflation.yaml, ../faults/heavy_tailed_noise.yaml,
             ../faults/spikes.yaml, ../faults/drift.yaml, ../faults/dropout.yaml,
             ../faults/scale.yaml, ../faults/stuck.yaml, ../faults/delay.yaml,
             ../faults/imu_vibration.yaml, ../faults/moving_reference.yaml]  # fault files or none
    seeds: [1]                   # run seeds, non-negative integers
    rates_hz: [30]               # EKF output rates, Hz, each [1, 1000]
  # LiDAR-like estimator at 100 Hz.
  - scenarios: [../sim/lawnmower.yaml, ../sim/figure8.yaml]  # scenario files
    faults: [none, ../faults/uniform_garbage.yaml, ../faults/bias_step.yaml,
             ../faults/degeneracy.yaml, ../faults/degeneracy_wrong.yaml,
             ../faults/drift.yaml, ../faults/dropout.yaml, ../faults/intermittent.yaml,
             ../faults/time_offset.yaml, ../faults/imu_bias_step.yaml]  # fault files or none
    seeds: [2]                   # run seeds, non-negative integers
    rates_hz: [100]              # EKF output rates, Hz, each [1, 1000]
  # Radar-like estimator at 200 Hz.
  - scenarios: [../sim/waypoints.yaml, ../sim/aggressive.yaml]  # scenario files
    faults: [none, ../faults/spikes.yaml, ../faults/noise_inflation.yaml,
             ../faults/heavy_tailed_noise.yaml, ../faults/drift.yaml,
             ../faults/dropout.yaml, ../faults/delay.yaml, ../faults/scale.yaml,
             ../faults/imu_vibration.yaml]  # fault files or none
    seeds: [3]                   # run seeds, non-negative integers
    rates_hz: [200]              # EKF output rates, Hz, each [1, 1000]
