<!--
  x500: a 2 kg class quadrotor in the X configuration, after PX4's x500
  simulation model (PX4-Autopilot Tools/simulation/gz/models/x500*/model.sdf).

  MuJoCo integrates the rigid body and the ground contact only. Rotors, motor
  lag, thrust, rotor drag, parasitic drag and wind are lostplot's C++
  (sim/src/dynamics.cc), which reads the parameters below from <custom>, so
  this file is their single source. Units: SI (kg, m, s, rad, N).
-->
<mujoco model="x500">
  <!-- Physics at 1 kHz (issue 4). Euler is MuJoCo's default integrator. -->
  <option timestep="0.001" gravity="0 0 -9.81" density="0" viscosity="0"/>
  <custom>
    <!-- Rotor positions in the body frame (x forward, y left, z up): the
         x500 SDF places the rotors at (+-0.174, +-0.174) m. -->
    <numeric name="arm_x_m" data="0.174"/>
    <numeric name="arm_y_m" data="0.174"/>
    <!-- Thrust = k_f w^2: PX4 x500 SDF motorConstant 8.54858e-06 N/(rad/s)^2. -->
    <numeric name="thrust_coefficient" data="8.54858e-6"/>
    <!-- Reaction torque = k_m thrust: x500 SDF momentConstant 0.016 m. -->
    <numeric name="moment_constant_m" data="0.016"/>
    <!-- x500 SDF maxRotVelocity 1000 rad/s. -->
    <numeric name="max_rotor_speed_rps" data="1000"/>
    <!-- x500 SDF timeConstantUp 0.0125 s and timeConstantDown 0.025 s. -->
    <numeric name="motor_time_constant_up_s" data="0.0125"/>
    <numeric name="motor_time_constant_down_s" data="0.025"/>
    <!-- Rotor (blade flapping / induced) drag, force = -c w v_perp per rotor:
         x500 SDF rotorDragCoefficient 8.06428e-05 N/((rad/s)(m/s)). -->
    <numeric name="rotor_drag_coefficient" data="8.06428e-5"/>
    <!-- Blades per rotor (blade-pass frequency = blades w / 2 pi): the x500's
         two-bladed 10 inch propellers. -->
    <numeric name="blades_per_rotor" data="2"/>
    <!-- Parasitic drag area Cd A per body axis, m^2: our estimate for a
         0.5 m frame with arms and a battery (Cd about 1, A about 0.02-0.04 m^2);
         not in the PX4 model, which has no body drag. -->
    <numeric name="drag_area_m2" data="0.02 0.02 0.04"/>
    <!-- Air density, kg/m^3: ISA at sea level. -->
    <numeric name="air_density_kgpm3" data="1.225"/>
  </custom>
  <worldbody>
    <geom name="ground" type="plane" size="200 200 0.1" friction="1 0.005 0.0001"/>
    <body name="body" pos="0 0 0.12">
      <freejoint name="root"/>
      <!-- x500 SDF base_link: mass 2.064 kg (sum of base link and four
           rotors' 0.016 kg each lumped in), inertia diag(0.0217, 0.0217,
           0.040) kg m^2. -->
      <inertial pos="0 0 0" mass="2.064" diaginertia="0.0217 0.0217 0.040"/>
      <!-- Collision: the frame and four landing-gear feet 0.12 m below the
           centre of mass. Their mass comes from <inertial> above. -->
      <geom name="frame" type="box" size="0.12 0.12 0.03" contype="1" conaffinity="1"/>
      <geom name="foot_fl" type="sphere" size="0.01" pos="0.1 0.1 -0.11"/>
      <geom name="foot_fr" type="sphere" size="0.01" pos="0.1 -0.1 -0.11"/>
      <geom name="foot_rl" type="sphere" size="0.01" pos="-0.1 0.1 -0.11"/>
      <geom name="foot_rr" type="sphere" size="0.01" pos="-0.1 -0.1 -0.11"/>
    </body>
  </worldbody>
</mujoco>
