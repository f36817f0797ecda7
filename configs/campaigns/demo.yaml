# Demo campaign (scripts/demo): healthy flights to calibrate on and faulty
# flights to detect, all at 100 Hz (one estimator, one config), about 40
# minutes of flight in well under a minute on 2 cores. Paths are relative to
# this file; the fault `none` is a healthy run.
schema_version: 1                # schema of this file; must be 1
name: demo                       # campaign name (text)
imu_columns: true                # add attitude and IMU columns (issue 16); default false
groups:
  # Healthy flights over the speed range, for calibration only.
  - scenarios: [../sim/hover.yaml, ../sim/figure8.yaml, ../sim/circle.yaml,
                ../sim/lawnmower.yaml, ../sim/waypoints.yaml]  # scenario files
    faults: [none]               # fault files or none
    seeds: [101, 102, 103]       # run seeds, non-negative integers
    rates_hz: [100]              # EKF output rates, Hz, each [1, 1000]
    duration_s: 60               # flight length override, s, [5, 7200]
  # Faulty flights: other seeds, a mix of fault types, easy and hard.
  - scenarios: [../sim/figure8.yaml, ../sim/lawnmower.yaml]  # scenario files
    faults: [../faults/noise_inflation.yaml, ../faults/spikes.yaml,
             ../faults/stuck.yaml, ../faults/degeneracy_wrong.yaml,
             ../faults/moving_reference.yaml, ../faults/imu_vibration.yaml,
             ../faults/drift.yaml, ../faults/dropout.yaml]  # fault files or none
    seeds: [201]                 # run seeds, non-negative integers
    rates_hz: [100]              # EKF output rates, Hz, each [1, 1000]
    duration_s: 60               # flight length override, s, [5, 7200]
