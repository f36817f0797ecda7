# IMU vibration: a loose mount shakes the IMU at the blade-pass frequency.
#
# Sampled at 1 kHz and decimated to the IMU rate without an anti-alias filter,
# the vibration aliases into the estimator's band (the paper's vibrations).
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: imu_vibration         # written in the stream's fault column (text)
    type: imu_vibration         # fault type (see sim/include/lostplot/sim/config.h)
    sensor: imu                 # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      accel_amplitude: 3.0    # accelerometer vibration amplitude, m/s^2, [0, 100]
      gyro_amplitude: 0.05    # gyroscope vibration amplitude, rad/s, [0, 10]
