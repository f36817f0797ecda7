# Stuck output: the sensor repeats its last measurement for 2 s.
#
# A frozen driver or camera that keeps publishing the same frame.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: stuck                 # written in the stream's fault column (text)
    type: stuck                 # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 2               # length, s, (0, 1e5]
