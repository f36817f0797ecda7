# IMU bias step: accelerometer +0.4 m/s^2 on x and gyro +0.02 rad/s on z.
#
# A temperature or shock-induced bias change that the filter must re-learn.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: imu_bias_step         # written in the stream's fault column (text)
    type: imu_bias_step         # fault type (see sim/include/lostplot/sim/config.h)
    sensor: imu                 # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      accel_offset: [0.4, 0.0, 0.0]# accelerometer step [x, y, z], m/s^2, each [-1000, 1000]
      gyro_offset: [0.0, 0.0, 0.02]# gyroscope step [x, y, z], rad/s, each [-10, 10]
