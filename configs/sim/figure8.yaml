# Figure-8 flight of the x500 with visual-odometry-like pose updates: the
# healthy reference case (issue 4: RMSE < 0.1 m/s, < 1 % faulty windows).
# Every key is optional except schema_version and name; defaults are in
# sim/include/lostplot/sim/config.h.
schema_version: 1            # schema of this file; must be 1
name: figure8                # run name written into the stream (text)
airframe: x500               # MJCF under models/ (x500, crazyflie) or a path to one
duration_s: 60               # flight incl. take-off and landing, s, [5, 7200]
output_rate_hz: 100          # EKF output rate, Hz, [1, 1000] (paper: 30, 100, 200)
flyaway_distance_m: 15       # run ends as a flyaway beyond this from the reference, m, [1, 1000]
trajectory:
  type: figure8              # hover | circle | figure8 | lawnmower | waypoints
  altitude_m: 2.0            # flight altitude above the standing height, m, [0.5, 100]
  speed_mps: 2.0             # mean speed along the path, m/s, [0, 20]
  size_m: 6.0                # half-length of the 8 (lobes size/2 wide), m, [0.1, 500]
  takeoff_s: 3.0             # take-off phase, s, [1, 60]
  ramp_s: 3.0                # speed ramp up and down, s, [0, 60]
  landing_s: 3.0             # landing phase, s, [1, 60]
controller:
  fly_on_truth: false        # true: the controller flies on the true state, not the EKF's
wind:
  mean_mps: [1.0, 0.5, 0.0]  # mean wind, world frame (x east, y north, z up), m/s, each [-30, 30]
  turbulence_sigma_mps: 0.3  # Dryden turbulence intensity per axis, m/s, [0, 10]
  length_scale_m: 50         # Dryden length scale, m, [1, 2000]
imu:
  rate_hz: 200                               # output rate, Hz; 1000 / integer, [10, 1000]
  latency_s: 0.0                             # IMU-to-EKF delay, s, [0, 0.1]
  accelerometer_noise_density: 2.0e-3        # Kalibr, m/s^2/sqrt(Hz), [0, 1] (ADIS16448, EuRoC)
  accelerometer_random_walk: 3.0e-3          # Kalibr, m/s^3/sqrt(Hz), [0, 1]
  gyroscope_noise_density: 1.6968e-4         # Kalibr, rad/s/sqrt(Hz), [0, 1]
  gyroscope_random_walk: 1.9393e-5           # Kalibr, rad/s^2/sqrt(Hz), [0, 1]
  accelerometer_turn_on_bias_sigma: 0.05     # bias at switch-on, 1 sigma per axis, m/s^2, [0, 2]
  gyroscope_turn_on_bias_sigma: 0.005        # bias at switch-on, 1 sigma per axis, rad/s, [0, 0.5]
  accelerometer_saturation: 156.9            # 16 g, m/s^2, (0, 1e4]
  gyroscope_saturation: 34.91                # 2000 deg/s, rad/s, (0, 1e4]
  vibration_accel_amplitude: 0.0             # blade-pass vibration, m/s^2, [0, 100]
  vibration_gyro_amplitude: 0.0              # blade-pass vibration, rad/s, [0, 10]
sensors:
  - name: vo                 # unique name that fault files refer to
    type: pose               # pose | body_velocity | position
    rate_hz: 25              # measurement rate, Hz, [0.5, 500]
    latency_s: 0.03          # measurement latency, s, [0, 0.5]
    position_noise_m: 0.02   # 1 sigma per axis, m, (0, 10]
    attitude_noise_rad: 0.01 # 1 sigma per axis, rad, (0, 10]
    noise_speed_gain: 0.3    # noise growth with speed, sigma (1 + gain |v|), 1/(m/s), [0, 10]
ekf:
  chi2_gating: false         # reject updates whose NIS exceeds the chi-square gate
  gate_probability: 0.999    # gate quantile, [0.9, 0.99999]
  gate_timeout_s: 1.0        # after this long rejected, take the next update, s, [0.1, 60]
  imu_noise_scale: 1.0       # factor on the IMU noise the filter assumes, [0.1, 100]
  measurement_noise_scale: 1.0  # factor on the measurement noise it assumes, [0.1, 100]
