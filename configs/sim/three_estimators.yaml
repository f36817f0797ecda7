# One flight, three estimators side by side (issue 9), like the paper's data:
# a camera-like EKF at 30 Hz (RoVIO), a LiDAR-like sliding-window smoother at
# 100 Hz (DLIO) and a radar-like smoother on Doppler velocity at 200 Hz (RIO),
# all on the same IMU. The controller flies on the LiDAR smoother. Slow
# waypoints at low altitude: most of the flight near hover, as in the paper.
# Keys left out take the defaults in sim/include/lostplot/sim/config.h.
schema_version: 1            # schema of this file; must be 1
name: three_estimators       # run name written into the streams (text)
airframe: x500               # MJCF under models/ (x500, crazyflie) or a path to one
duration_s: 60               # flight incl. take-off and landing, s, [5, 7200]
output_rate_hz: 100          # unused by multi-estimator flights (each estimator has its own), Hz, [1, 1000]
trajectory:
  type: waypoints            # hover | circle | figure8 | lawnmower | waypoints
  altitude_m: 1.5            # altitude above the standing height, m, [0.5, 100]
  speed_mps: 0.05            # mean speed, m/s, [0, 20]
  size_m: 1.0                # half-width of the waypoint box, m, [0.1, 500]
  waypoints: 6               # number of waypoints drawn from the seed, [2, 1000]
wind:
  mean_mps: [0.3, 0.0, 0.0]  # mean wind, world frame, m/s, each [-30, 30]
  turbulence_sigma_mps: 0.1  # Dryden turbulence intensity per axis, m/s, [0, 10]
imu:
  rate_hz: 200               # output rate, Hz; 1000 / integer, [10, 1000]
sensors:
  - name: vo                 # camera-like visual odometry pose; fault files name it
    type: pose               # pose | body_velocity | position
    rate_hz: 20              # measurement rate, Hz, [0.5, 500]
    latency_s: 0.03          # measurement latency, s, [0, 0.5]
    position_noise_m: 0.02   # 1 sigma per axis, m, (0, 10]
    attitude_noise_rad: 0.01 # 1 sigma per axis, rad, (0, 10]
    noise_speed_gain: 0.3    # noise growth with speed, sigma (1 + gain |v|), 1/(m/s), [0, 10]
  - name: lidar              # LiDAR-like scan-matching pose
    type: pose               # pose | body_velocity | position
    rate_hz: 10              # measurement rate, Hz, [0.5, 500]
    latency_s: 0.05          # measurement latency, s, [0, 0.5]
    position_noise_m: 0.01   # 1 sigma per axis, m, (0, 10]
    attitude_noise_rad: 0.005 # 1 sigma per axis, rad, (0, 10]
    noise_speed_gain: 0.1    # noise growth with speed, 1/(m/s), [0, 10]
  - name: radar              # radar-like Doppler body-frame velocity
    type: body_velocity      # pose | body_velocity | position
    rate_hz: 20              # measurement rate, Hz, [0.5, 500]
    latency_s: 0.02          # measurement latency, s, [0, 0.5]
    velocity_noise_mps: 0.05 # 1 sigma per axis, m/s, (0, 10]
    noise_speed_gain: 0.1    # noise growth with speed, 1/(m/s), [0, 10]
estimators:                  # the estimators of the flight, each its own stream
  - name: rovio              # stream name (text, unique)
    backend: ekf             # ekf | smoother
    sensors: [vo]            # scenario sensors it fuses
    output_rate_hz: 30       # its stream's rate, Hz, [1, 1000]
  - name: dlio
    backend: smoother
    sensors: [lidar]
    output_rate_hz: 100
    smoother:
      window_keyframes: 10   # keyframes in the window (1 s at 10 Hz), [2, 100]
      max_iterations: 3      # Levenberg-Marquardt iterations per keyframe, [1, 100]
  - name: rio
    backend: smoother
    sensors: [radar]
    output_rate_hz: 200
    smoother:
      window_keyframes: 10   # keyframes in the window (0.5 s at 20 Hz), [2, 100]
      max_iterations: 3      # Levenberg-Marquardt iterations per keyframe, [1, 100]
fly_on: dlio                 # the estimator the controller flies on (a name above)
