# Spikes: outliers of 1 m on 20 % of measurements, twice.
#
# Single wrong matches or multipath; two episodes in one run.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: spikes                # written in the stream's fault column (text)
    type: spikes                # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 12                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 6               # length, s, (0, 1e5]
    parameters:
      probability: 0.2        # fraction of measurements hit, [0, 1]
      magnitude: 1.0          # outlier size in a random direction, m or m/s, (0, 1000]
  - name: spikes                # written in the stream's fault column (text)
    type: spikes                # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 22                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 5               # length, s, (0, 1e5]
    parameters:
      probability: 0.2        # fraction of measurements hit, [0, 1]
      magnitude: 1.0          # outlier size in a random direction, m or m/s, (0, 1000]
