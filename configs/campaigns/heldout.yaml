# Held-out campaign (scripts/heldout --sim): many healthy seeds over five
# scenarios, to calibrate on some flights and measure the flagged fraction on
# flights left out, and faulty flights on other seeds, to measure what a
# threshold rule costs in recall. 100 Hz, 60 s flights. Paths are relative to
# this file; the fault `none` is a healthy run.
schema_version: 1                # schema of this file; must be 1
name: heldout                    # campaign name (text)
groups:
  # Healthy flights: five scenarios, six seeds each.
  - scenarios: [../sim/hover.yaml, ../sim/figure8.yaml, ../sim/circle.yaml,
                ../sim/lawnmower.yaml, ../sim/waypoints.yaml]  # scenario files
    faults: [none]               # fault files or none
    seeds: [301, 302, 303, 304, 305, 306]  # run seeds, non-negative integers
    rates_hz: [100]              # EKF output rates, Hz, each [1, 1000]
    duration_s: 60               # flight length override, s, [5, 7200]
  # Faulty flights on other seeds: loud and quiet faults.
  - scenarios: [../sim/figure8.yaml, ../sim/lawnmower.yaml, ../sim/circle.yaml]
    faults: [../faults/noise_inflation.yaml, ../faults/spikes.yaml,
             ../faults/stuck.yaml, ../faults/degeneracy_wrong.yaml,
             ../faults/moving_reference.yaml, ../faults/imu_vibration.yaml,
             ../faults/drift.yaml, ../faults/dropout.yaml]  # fault files or none
    seeds: [401, 402]            # run seeds, non-negative integers
    rates_hz: [100]              # EKF output rates, Hz, each [1, 1000]
    duration_s: 60               # flight length override, s, [5, 7200]
