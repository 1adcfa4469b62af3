<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rollover_monitor</name>
  <version>0.1.0</version>
  <description>Lateral-rollover safety monitor for agricultural tractors and field robots: planar rollover physics (phases A-F), OECD Code 6 checks, IMU + J1939 fusion, graded warnings, bag replay.</description>
  <maintainer email="maintainers@rollover-monitor.invalid">rollover_monitor maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rollover_monitor_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <!-- filterpy, cantools and rosbags come from PyPI (rosdep's "-pip" keys); requirements.txt pins
       every runtime and test dependency for a plain pip install (make test / make demo). -->
  <exec_depend>python3-filterpy-pip</exec_depend>
  <exec_depend>python3-cantools-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
