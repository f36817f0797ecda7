# Degeneracy, wrong axis: along world y the solution wanders.
#
# A degenerate scan match that slides along the corridor: a random walk of
# 0.3 m/sqrt(s) along y.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: degeneracy_wrong      # written in the stream's fault column (text)
    type: degeneracy            # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10             # length, s, (0, 1e5]
    parameters:
      axis: [0.0, 1.0, 0.0]   # degenerate axis, normalised, world (pose) or body (velocity) frame
      mode: wrong             # frozen (no information) or wrong (a random walk)
      sigma: 0.3              # random walk, m/sqrt(s) or m/s/sqrt(s), [0, 100]
