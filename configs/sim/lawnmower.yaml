# Lawnmower survey of the x500 at 3 m/s with LiDAR-like pose updates at
# 10 Hz, like the paper's DLIO (100 Hz output).
schema_version: 1            # schema of this file; must be 1
name: lawnmower              # run name written into the stream (text)
airframe: x500               # MJCF under models/ (x500, crazyflie) or a path to one
duration_s: 90               # flight incl. take-off and landing, s, [5, 7200]
output_rate_hz: 100          # EKF output rate, Hz, [1, 1000]
trajectory:
  type: lawnmower            # hover | circle | figure8 | lawnmower | waypoints
  altitude_m: 3.0            # altitude above the standing height, m, [0.5, 100]
  speed_mps: 3.0             # speed along the lines, m/s, [0, 20]
  size_m: 20.0               # line length, m, [0.1, 500]
  spacing_m: 4.0             # line spacing (turn diameter), m, [0.1, 100]
  lines: 4                   # number of lines (rounded up to even), [1, 100]
  takeoff_s: 3.0             # take-off phase, s, [1, 60]
  ramp_s: 3.0                # speed ramp up and down, s, [0, 60]
  landing_s: 3.0             # landing phase, s, [1, 60]
wind:
  mean_mps: [2.0, -1.0, 0.0] # mean wind, world frame, m/s, each [-30, 30]
  turbulence_sigma_mps: 0.5  # Dryden turbulence intensity per axis, m/s, [0, 10]
  length_scale_m: 80         # Dryden length scale, m, [1, 2000]
sensors:
  - name: lidar              # unique name that fault files refer to
    type: pose               # pose | body_velocity | position
    rate_hz: 10              # scan rate, Hz, [0.5, 500]
    latency_s: 0.05          # scan-matching latency, s, [0, 0.5]
    position_noise_m: 0.03   # 1 sigma per axis, m, (0, 10]
    attitude_noise_rad: 0.005  # 1 sigma per axis, rad, (0, 10]
    noise_speed_gain: 0.3    # noise growth with speed, sigma (1 + gain |v|), 1/(m/s), [0, 10]
