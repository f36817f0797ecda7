<!-- The lostplot service as a ROS node.
     service_config: path of the service config (configs/service/example.yaml
       documents every key); inputs: a YAML list of "NAME:TOPIC:TYPE" with
       TYPE odometry (nav_msgs/Odometry) or twist_stamped
       (geometry_msgs/TwistStamped); learn: learn on every estimator for the
       whole run and commit at shutdown; imu_inputs: a YAML list of
       "NAME:TOPIC" (sensor_msgs/Imu) for the IMU channel of an estimator
       with an odometry input and a config with the imu block (default none:
       the channel is off).
     Publishes /diagnostics and ~NAME/health; services ~NAME/set_healthy
     (std_srvs/SetBool) and ~NAME/commit (std_srvs/Trigger). -->
<launch>
  <arg name="service_config" />
  <arg name="inputs" default="[dlio:/dlio/odometry:odometry]" />
  <arg name="learn" default="false" />
  <arg name="imu_inputs" default="[]" />
  <node pkg="lostplot" type="lostplot_ros_node" name="lostplot" output="screen" required="true">
    <param name="service_config" value="$(arg service_config)" />
    <rosparam param="inputs" subst_value="true">$(arg inputs)</rosparam>
    <param name="learn" value="$(arg learn)" />
    <rosparam param="imu_inputs" subst_value="true">$(arg imu_inputs)</rosparam>
  </node>
</launch>
