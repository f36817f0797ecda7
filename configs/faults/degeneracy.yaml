# Degeneracy, no information: along world y the sensor sees no motion.
#
# A LiDAR in a featureless corridor along y: the scan match has no information along
# the corridor (it returns the estimator's own prediction) while it still claims
# its usual accuracy.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: degeneracy            # written in the stream's fault column (text)
    type: degeneracy            # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10             # length, s, (0, 1e5]
    parameters:
      axis: [0.0, 1.0, 0.0]   # degenerate axis, normalised, world (pose) or body (velocity) frame
      mode: frozen            # frozen (no information) or wrong (a random walk)
      sigma: 0.0              # wrong mode: random walk, m/sqrt(s) or m/s/sqrt(s), [0, 100]
