# Slow drift: the pose drifts at 0.3 m/s for 10 s (the offset stays).
#
# Odometry drift. Smooth, so it carries little high-frequency power: one of
# the paper's hard cases, kept hard on purpose.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: drift                 # written in the stream's fault column (text)
    type: drift                 # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      rate: [0.3, 0.0, 0.0]   # offset growth [x, y, z], m/s (or m/s^2), each [-1000, 1000]
