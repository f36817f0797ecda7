# Bias step: the position jumps by 0.6 m and stays off for 10 s.
#
# A relocalisation or loop closure onto a wrong place.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: bias_step             # written in the stream's fault column (text)
    type: bias_step             # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      offset: [0.6, -0.3, 0.0]# added offset [x, y, z], m or m/s, each [-1000, 1000]
