# Dropout: no measurements for 8 s.
#
# A camera blackout or a LiDAR in fog; the EKF dead-reckons on the IMU. Smooth
# until the sensor returns: one of the paper's hard cases.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: dropout               # written in the stream's fault column (text)
    type: dropout               # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 8               # length, s, (0, 1e5]
