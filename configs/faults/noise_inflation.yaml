# Noise inflation: the pose noise grows fifteenfold (motion blur, poor light).
#
# The estimator keeps trusting a sensor whose noise has grown: jumpy velocity.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: noise_inflation       # written in the stream's fault column (text)
    type: noise_inflation       # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      factor: 15              # times the nominal noise sigma, [1, 1000]
