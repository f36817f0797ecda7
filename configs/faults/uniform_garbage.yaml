# Out-of-distribution noise: 30 % of measurements are uniform garbage within 1 m.
#
# A front end that loses track and reports a wrong solution now and then.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: uniform_garbage       # written in the stream's fault column (text)
    type: uniform_garbage       # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      probability: 0.3        # fraction of measurements replaced, [0, 1]
      half_range: 1.0         # truth + U(-h, h), m or m/s, (0, 1000]
