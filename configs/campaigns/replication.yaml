# The paper's experiment in simulation (issue 9): about 23 minutes of flight
# with three estimators side by side on every flight (configs/sim/
# three_estimators.yaml: camera-like EKF at 30 Hz, LiDAR-like smoother at
# 100 Hz, radar-like smoother at 200 Hz), faults on one sensor at a time so
# that the other two estimators stay healthy and consensus labelling works;
# each flight flies on an estimator whose sensor stays healthy,
# as in the paper's data (about 1.5 min degraded, 17 min healthy). Most of it
# at low speed (waypoints at 0.05 m/s mean), three faster flights (0.5 to
# 0.7 m/s mean, peaks about 2 m/s). Run end to end with scripts/replicate.
# Fault entries use the fault-file syntax (sim/include/lostplot/sim/config.h);
# `sensor` names a scenario sensor.
schema_version: 1                # schema of this file; must be 1
name: replication                # campaign name (text)
imu_columns: true                # add attitude and IMU columns (issue 16: the black box in scripts/replicate)
scenario: ../sim/three_estimators.yaml  # multi-estimator scenario, relative to this file
flights:                         # one entry per flight
  - seed: 101                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: noise_inflation_vo
        type: noise_inflation
        sensor: vo
        start_s: 20              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {factor: 30}
  - seed: 102                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: rovio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: uniform_garbage_lidar
        type: uniform_garbage
        sensor: lidar
        start_s: 27              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {probability: 0.3, half_range: 0.5}
  - seed: 103                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: noise_inflation_radar
        type: noise_inflation
        sensor: radar
        start_s: 34              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {factor: 20}
  - seed: 104                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    speed_mps: 0.6               # mean waypoint speed, m/s, [0, 20]
    faults:                      # faults of this flight (fault-file syntax)
      - name: spikes_vo
        type: spikes
        sensor: vo
        start_s: 41              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {probability: 0.3, magnitude: 1.5}
  - seed: 105                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: rovio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: degeneracy_lidar
        type: degeneracy
        sensor: lidar
        start_s: 48              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {axis: [1.0, 0.0, 0.0], mode: wrong, sigma: 0.5}
  - seed: 106                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: spikes_radar
        type: spikes
        sensor: radar
        start_s: 55              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {probability: 0.3, magnitude: 1.0}
  - seed: 107                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: heavy_tailed_noise_vo
        type: heavy_tailed_noise
        sensor: vo
        start_s: 22              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {scale: 0.3, dof: 2}
  - seed: 108                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: rovio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: noise_inflation_lidar
        type: noise_inflation
        sensor: lidar
        start_s: 29              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {factor: 30}
  - seed: 109                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    speed_mps: 0.5               # mean waypoint speed, m/s, [0, 20]
    faults:                      # faults of this flight (fault-file syntax)
      - name: heavy_tailed_noise_radar
        type: heavy_tailed_noise
        sensor: radar
        start_s: 36              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {scale: 0.2, dof: 2}
  - seed: 110                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: drift_vo
        type: drift
        sensor: vo
        start_s: 43              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {rate: [0.3, 0.0, 0.0]}
  - seed: 111                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: rovio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: spikes_lidar
        type: spikes
        sensor: lidar
        start_s: 50              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {probability: 0.3, magnitude: 1.5}
  - seed: 112                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: scale_radar
        type: scale
        sensor: radar
        start_s: 57              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {factor: 2.5}
  - seed: 113                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: uniform_garbage_vo
        type: uniform_garbage
        sensor: vo
        start_s: 24              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {probability: 0.3, half_range: 0.5}
  - seed: 114                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: rovio                # estimator the controller flies on (a healthy one)
    speed_mps: 0.7               # mean waypoint speed, m/s, [0, 20]
    faults:                      # faults of this flight (fault-file syntax)
      - name: heavy_tailed_noise_lidar
        type: heavy_tailed_noise
        sensor: lidar
        start_s: 31              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {scale: 0.3, dof: 2}
  - seed: 115                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: uniform_garbage_radar
        type: uniform_garbage
        sensor: radar
        start_s: 38              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {probability: 0.3, half_range: 1.0}
  - seed: 116                  # run seed, non-negative integer
    duration_s: 86               # flight incl. take-off and landing, s, [5, 7200]
    fly_on: dlio                # estimator the controller flies on (a healthy one)
    faults:                      # faults of this flight (fault-file syntax)
      - name: noise_inflation_vo
        type: noise_inflation
        sensor: vo
        start_s: 45              # onset, s, [0, 1e5]
        duration_s: 6             # length, s, (0, 1e5]
        parameters: {factor: 15}
