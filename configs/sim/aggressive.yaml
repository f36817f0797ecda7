# Aggressive figure-8 of the x500 at 5 m/s mean (over 7 m/s peak) with
# turbulence, camera-like pose at 30 Hz and chi-square gating: the fast case.
schema_version: 1            # schema of this file; must be 1
name: aggressive             # run name written into the stream (text)
airframe: x500               # MJCF under models/ (x500, crazyflie) or a path to one
duration_s: 60               # flight incl. take-off and landing, s, [5, 7200]
output_rate_hz: 200          # EKF output rate, Hz, [1, 1000]
flyaway_distance_m: 20       # run ends as a flyaway beyond this from the reference, m, [1, 1000]
trajectory:
  type: figure8              # hover | circle | figure8 | lawnmower | waypoints
  altitude_m: 3.0            # altitude above the standing height, m, [0.5, 100]
  speed_mps: 5.0             # mean speed along the path, m/s, [0, 20]
  size_m: 12.0               # half-length of the 8 (lobes size/2 wide), m, [0.1, 500]
  takeoff_s: 3.0             # take-off phase, s, [1, 60]
  ramp_s: 5.0                # speed ramp up and down, s, [0, 60]
  landing_s: 3.0             # landing phase, s, [1, 60]
controller:
  max_tilt_rad: 0.7          # largest commanded tilt, rad, (0, 1.4]
wind:
  mean_mps: [3.0, 0.0, 0.0]  # mean wind, world frame, m/s, each [-30, 30]
  turbulence_sigma_mps: 1.0  # Dryden turbulence intensity per axis, m/s, [0, 10]
  length_scale_m: 50         # Dryden length scale, m, [1, 2000]
imu:
  rate_hz: 200                     # output rate, Hz; 1000 / integer, [10, 1000]
  vibration_accel_amplitude: 0.3   # blade-pass vibration, m/s^2, [0, 100]
  vibration_gyro_amplitude: 0.01   # blade-pass vibration, rad/s, [0, 10]
sensors:
  - name: vo                 # unique name that fault files refer to
    type: pose               # pose | body_velocity | position
    rate_hz: 30              # measurement rate, Hz, [0.5, 500]
    latency_s: 0.03          # measurement latency, s, [0, 0.5]
    position_noise_m: 0.03   # 1 sigma per axis, m, (0, 10]
    attitude_noise_rad: 0.01 # 1 sigma per axis, rad, (0, 10]
    noise_speed_gain: 0.3    # noise growth with speed, sigma (1 + gain |v|), 1/(m/s), [0, 10]
ekf:
  chi2_gating: true          # reject updates whose NIS exceeds the chi-square gate
  gate_probability: 0.9999   # gate quantile, [0.9, 0.99999]
  gate_timeout_s: 1.0        # after this long rejected, take the next update, s, [0.1, 60]
  imu_noise_scale: 2.0       # factor on the IMU noise the filter assumes (vibration), [0.1, 100]
