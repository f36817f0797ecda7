# Time offset: measurement content 0.15 s older than stamped.
#
# A clock offset between the sensor and the IMU.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: time_offset           # written in the stream's fault column (text)
    type: time_offset           # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      offset_s: 0.15          # content age beyond the stamp, s, [-0.5, 2], >= -latency
