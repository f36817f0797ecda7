# Intermittent loss: 80 % of measurements lost in bursts of 1.5 s mean.
#
# A flaky link or a front end that keeps losing and regaining track.
# `sensor: primary` is the scenario's first exteroceptive sensor; parameters
# are in metres (world frame) on pose and position sensors, in m/s (body
# frame) on velocity sensors, in m/s^2 and rad/s on the imu.
schema_version: 1              # schema of this file; must be 1
faults:
  - name: intermittent          # written in the stream's fault column (text)
    type: intermittent          # fault type (see sim/include/lostplot/sim/config.h)
    sensor: primary             # a scenario sensor name, primary, or imu
    start_s: 15                 # onset, s from the start of the run, [0, 1e5]
    duration_s: 10              # length, s, (0, 1e5]
    parameters:
      loss_fraction: 0.8      # steady-state fraction lost, [0, 1]
      burst_s: 1.5            # mean loss burst, s, (0, 60]
