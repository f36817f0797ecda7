# Circle of the x500 at 3 m/s, radius 5 m, with visual-odometry-like pose.
schema_version: 1            # schema of this file; must be 1
name: circle                 # run name written into the stream (text)
airframe: x500               # MJCF under models/ (x500, crazyflie) or a path to one
duration_s: 45               # flight incl. take-off and landing, s, [5, 7200]
output_rate_hz: 100          # EKF output rate, Hz, [1, 1000]
trajectory:
  type: circle               # hover | circle | figure8 | lawnmower | waypoints
  altitude_m: 2.5            # altitude above the standing height, m, [0.5, 100]
  speed_mps: 3.0             # speed along the circle, m/s, [0, 20]
  size_m: 5.0                # radius, m, [0.1, 500]
wind:
  mean_mps: [1.0, 1.0, 0.0]  # mean wind, world frame, m/s, each [-30, 30]
  turbulence_sigma_mps: 0.3  # Dryden turbulence intensity per axis, m/s, [0, 10]
sensors:
  - name: vo                 # unique name that fault files refer to
    type: pose               # pose | body_velocity | position
    rate_hz: 25              # measurement rate, Hz, [0.5, 500]
    latency_s: 0.03          # measurement latency, s, [0, 0.5]
    position_noise_m: 0.02   # 1 sigma per axis, m, (0, 10]
    attitude_noise_rad: 0.01 # 1 sigma per axis, rad, (0, 10]
    noise_speed_gain: 0.3    # noise growth with speed, sigma (1 + gain |v|), 1/(m/s), [0, 10]
