# Scale error: displacements read 30 % too long.
#
# Monocular visual odometry with a wrong scale.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: scale                 # written in the stream's fault column (text)
    type: scale                 # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      factor: 1.3             # scale on displacement since onset (or on velocity), [0.1, 10]
