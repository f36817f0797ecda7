# A hover whose airframe file does not exist: its runs fail in the simulator
# (not when the campaign is loaded), for the failed-run tests of issue 10.
# Keys left out take the defaults in sim/include/lostplot/sim/config.h.
schema_version: 1            # schema of this file; must be 1
name: broken               # run name written into the stream (text)
airframe: no_such_airframe.xml  # a missing MJCF: every run of this scenario fails
duration_s: 30               # flight incl. take-off and landing, s, [5, 7200]
output_rate_hz: 100          # EKF output rate, Hz, [1, 1000]
trajectory:
  type: hover                # hover | circle | figure8 | lawnmower | waypoints
  altitude_m: 2.0            # hover altitude above the standing height, m, [0.5, 100]
  takeoff_s: 3.0             # take-off phase, s, [1, 60]
  landing_s: 3.0             # landing phase, s, [1, 60]
wind:
  mean_mps: [0.5, 0.0, 0.0]  # mean wind, world frame (x east, y north, z up), m/s, each [-30, 30]
  turbulence_sigma_mps: 0.2  # Dryden turbulence intensity per axis, m/s, [0, 10]
  length_scale_m: 50         # Dryden length scale, m, [1, 2000]
imu:
  rate_hz: 200               # output rate, Hz; 1000 / integer, [10, 1000]
sensors:
  - name: vo                 # unique name that fault files refer to
    type: pose               # pose | body_velocity | position
    rate_hz: 25              # measurement rate, Hz, [0.5, 500]
    latency_s: 0.03          # measurement latency, s, [0, 0.5]
    position_noise_m: 0.02   # 1 sigma per axis, m, (0, 10]
    attitude_noise_rad: 0.01 # 1 sigma per axis, rad, (0, 10]
    noise_speed_gain: 0.3    # noise growth with speed, sigma (1 + gain |v|), 1/(m/s), [0, 10]
