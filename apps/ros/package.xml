<?xml version="1.0"?>
<package format="2">
  <name>lostplot</name>
  <version>0.1.0</version>
  <description>Estimator-failure detection from the high-frequency power of the
    estimated velocity: the lostplot service as a ROS 1 node.</description>
  <maintainer email="maintainers@example.com">lostplot maintainers</maintainer>
  <license>MIT</license>
  <depend>roscpp</depend>
  <depend>nav_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>std_srvs</depend>
</package>
