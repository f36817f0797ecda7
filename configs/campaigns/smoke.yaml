# Smoke campaign: a few short runs for the test suite (well under 30 s on 2
# cores). Paths are relative to this file; the fault `none` is a healthy run.
schema_version: 1                # schema of this file; must be 1
name: smoke                      # campaign name (text)
groups:
  - scenarios: [../sim/hover.yaml, ../sim/figure8.yaml]   # scenario files
    faults: [none, ../faults/spikes.yaml, ../faults/drift.yaml, ../faults/dropout.yaml,
             ../faults/imu_vibration.yaml]  # fault files or none
    seeds: [1]                   # run seeds, non-negative integers
    rates_hz: [100]              # EKF output rates, Hz, each [1, 1000] (default: the scenario's)
    duration_s: 30               # flight length override, s, [5, 7200] (default: the scenario's)
