<!--
  crazyflie: a 30 g class quadrotor (Bitcraze Crazyflie 2.x) in the X
  configuration. Parameters from the RotorS crazyflie2 model
  (rotors_description/urdf/crazyflie2.xacro) and from J. Foerster, "System
  identification of the Crazyflie 2.0 nano quadrocopter", ETH Zurich 2015.

  As for x500.xml, MuJoCo integrates the rigid body and contact; the rotor and
  drag models are lostplot's C++ and read the parameters below.
-->
<mujoco model="crazyflie">
  <option timestep="0.001" gravity="0 0 -9.81" density="0" viscosity="0"/>
  <custom>
    <!-- RotorS crazyflie2.xacro arm_length 0.046 m at 45 degrees: rotors at
         (+-0.0325, +-0.0325) m. -->
    <numeric name="arm_x_m" data="0.0325"/>
    <numeric name="arm_y_m" data="0.0325"/>
    <!-- RotorS crazyflie2.xacro motor_constant 1.28192e-08 N/(rad/s)^2. -->
    <numeric name="thrust_coefficient" data="1.28192e-8"/>
    <!-- RotorS crazyflie2.xacro moment_constant 5.964552e-03 m. -->
    <numeric name="moment_constant_m" data="5.964552e-3"/>
    <!-- RotorS crazyflie2.xacro max_rot_velocity 2618 rad/s. -->
    <numeric name="max_rotor_speed_rps" data="2618"/>
    <!-- RotorS time_constant_up 0.0125 s, time_constant_down 0.025 s. -->
    <numeric name="motor_time_constant_up_s" data="0.0125"/>
    <numeric name="motor_time_constant_down_s" data="0.025"/>
    <!-- Foerster 2015, K_aero x/y = 9.1785e-7 kg/rad: drag force =
         -K w v_perp per rotor. (RotorS's 8.06428e-05 is the Firefly's value,
         far too large for a 27 g craft.) -->
    <numeric name="rotor_drag_coefficient" data="9.1785e-7"/>
    <numeric name="blades_per_rotor" data="2"/>
    <!-- Parasitic drag area Cd A per axis, m^2: our estimate for a
         92 mm frame (A about 1e-3 m^2). -->
    <numeric name="drag_area_m2" data="0.001 0.001 0.002"/>
    <numeric name="air_density_kgpm3" data="1.225"/>
  </custom>
  <worldbody>
    <geom name="ground" type="plane" size="200 200 0.1" friction="1 0.005 0.0001"/>
    <body name="body" pos="0 0 0.02">
      <freejoint name="root"/>
      <!-- Foerster 2015: mass 0.027 kg, inertia diag(1.657e-5, 1.666e-5,
           2.926e-5) kg m^2 (RotorS crazyflie2.xacro). -->
      <inertial pos="0 0 0" mass="0.027" diaginertia="1.657171e-5 1.6655602e-5 2.9261652e-5"/>
      <geom name="frame" type="box" size="0.03 0.03 0.008"/>
      <geom name="foot_fl" type="sphere" size="0.003" pos="0.025 0.025 -0.017"/>
      <geom name="foot_fr" type="sphere" size="0.003" pos="0.025 -0.025 -0.017"/>
      <geom name="foot_rl" type="sphere" size="0.003" pos="-0.025 0.025 -0.017"/>
      <geom name="foot_rr" type="sphere" size="0.003" pos="-0.025 -0.025 -0.017"/>
    </body>
  </worldbody>
</mujoco>
