<!-- The lostplot service as a ROS node.
     service_config: path of the service config (configs/service/example.yaml
       documents every key); inputs: a YAML list of "NAME:TOPIC:TYPE" with
       TYPE odometry (nav_msgs/Odometry) or twist_stamped
       (geometry_msgs/TwistStamped); learn: learn on every estimator for the
       whole run and commit at shutdown.
     Publishes /diagnostics and ~NAME/health; services ~NAME/set_healthy
     (std_srvs/SetBool) and ~NAME/commit (std_srvs/Trigger). -->
<launch>
  <arg name="service_config" />
  <arg name="inputs" default="[dlio:/dlio/odometry:odometry]" />
  <arg name="learn" default="false" />
  <node pkg="lostplot" type="lostplot_ros_node" name="lostplot" output="screen" required="true">
    <param name="service_config" value="$(arg service_config)" />
    <rosparam param="inputs" subst_value="true">$(arg inputs)</rosparam>
    <param name="learn" value="$(arg learn)" />
  </node>
</launch>
