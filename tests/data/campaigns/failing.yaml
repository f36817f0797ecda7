# Two healthy hovers and two runs that fail (missing airframe), 10 s each:
# a failed run must be named while the others complete (tests/apps/mpi_test.cc).
schema_version: 1                # schema of this file; must be 1
name: failing                    # campaign name (text)
groups:
  - scenarios: [../../../configs/sim/hover.yaml, broken.yaml]   # scenario files
    faults: [none]               # fault files or none
    seeds: [1, 2]                # run seeds, non-negative integers
    duration_s: 10               # flight length override, s, [5, 7200]
