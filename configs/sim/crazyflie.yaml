# Indoor circle of the 27 g Crazyflie at 1 m/s with a motion-capture-like
# pose at 50 Hz: the small airframe.
schema_version: 1            # schema of this file; must be 1
name: crazyflie              # run name written into the stream (text)
airframe: crazyflie          # MJCF under models/ (x500, crazyflie) or a path to one
duration_s: 30               # flight incl. take-off and landing, s, [5, 7200]
output_rate_hz: 100          # EKF output rate, Hz, [1, 1000]
trajectory:
  type: circle               # hover | circle | figure8 | lawnmower | waypoints
  altitude_m: 1.0            # altitude above the standing height, m, [0.5, 100]
  speed_mps: 1.0             # speed along the circle, m/s, [0, 20]
  size_m: 1.0                # radius, m, [0.1, 500]
controller:
  attitude_gain: 300         # attitude gain, 1/s^2, (0, 10000]
  rate_gain: 30              # rate gain, 1/s, (0, 10000]
imu:
  rate_hz: 500               # output rate, Hz; 1000 / integer, [10, 1000]
sensors:
  - name: mocap              # unique name that fault files refer to
    type: pose               # pose | body_velocity | position
    rate_hz: 50              # measurement rate, Hz, [0.5, 500]
    latency_s: 0.01          # measurement latency, s, [0, 0.5]
    position_noise_m: 0.005  # 1 sigma per axis, m, (0, 10]
    attitude_noise_rad: 0.005 # 1 sigma per axis, rad, (0, 10]
    noise_speed_gain: 0.3    # noise growth with speed, sigma (1 + gain |v|), 1/(m/s), [0, 10]
