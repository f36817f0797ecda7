# Out-of-distribution noise: heavy-tailed (Student-t, 2 dof) errors.
#
# Feature mismatches give rare large errors that a Gaussian model does not expect.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: heavy_tailed_noise    # written in the stream's fault column (text)
    type: heavy_tailed_noise    # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      scale: 0.05             # Student-t scale, m or m/s, (0, 100]
      dof: 2                  # degrees of freedom, [0.5, 100] (1 = Cauchy)
