# Random smooth waypoints (seeded) of the x500 at 2.5 m/s mean, radar-like
# Doppler velocity at 17 Hz plus GNSS-like position at 5 Hz, like the paper's
# RIO (200 Hz output).
schema_version: 1            # schema of this file; must be 1
name: waypoints              # run name written into the stream (text)
airframe: x500               # MJCF under models/ (x500, crazyflie) or a path to one
duration_s: 60               # flight incl. take-off and landing, s, [5, 7200]
output_rate_hz: 200          # EKF output rate, Hz, [1, 1000]
trajectory:
  type: waypoints            # hover | circle | figure8 | lawnmower | waypoints
  altitude_m: 3.0            # altitude above the standing height, m, [0.5, 100]
  speed_mps: 2.5             # mean speed, m/s, [0, 20]
  size_m: 8.0                # half-width of the waypoint box, m, [0.1, 500]
  waypoints: 8               # number of waypoints drawn from the seed, [2, 1000]
wind:
  mean_mps: [1.5, 0.0, 0.0]  # mean wind, world frame, m/s, each [-30, 30]
  turbulence_sigma_mps: 0.4  # Dryden turbulence intensity per axis, m/s, [0, 10]
sensors:
  - name: radar              # unique name that fault files refer to
    type: body_velocity      # pose | body_velocity | position
    rate_hz: 17              # measurement rate, Hz, [0.5, 500]
    latency_s: 0.02          # measurement latency, s, [0, 0.5]
    velocity_noise_mps: 0.05 # 1 sigma per axis, m/s, (0, 10]
    noise_speed_gain: 0.1    # noise growth with speed, sigma (1 + gain |v|), 1/(m/s), [0, 10]
  - name: gnss               # unique name that fault files refer to
    type: position           # pose | body_velocity | position
    rate_hz: 5               # measurement rate, Hz, [0.5, 500]
    latency_s: 0.1           # measurement latency, s, [0, 0.5]
    position_noise_m: 0.3    # 1 sigma per axis, m, (0, 10]
