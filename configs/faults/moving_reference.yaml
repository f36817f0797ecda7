# Moving reference: the sensor tracks a frame moving at 1 m/s.
#
# The paper's train: features on a moving object give a consistent, wrong
# velocity. Consistent, so it is hard to see in the spectrum.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: moving_reference      # written in the stream's fault column (text)
    type: moving_reference      # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      velocity: [1.0, 0.0, 0.0]# velocity of the tracked frame, world, m/s, each [-1000, 1000]
