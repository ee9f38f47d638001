<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexa_eval</name>
  <version>0.1.0</version>
  <description>Measurement and experiments: surface-finish metrics, the in-process simulator, the node graph launcher, recorder and bag analysis, sweeps and reports, and the hexa command.</description>
  <maintainer email="hexa@example.com">hexa developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hexa_common</exec_depend>
  <exec_depend>hexa_plant</exec_depend>
  <exec_depend>hexa_cam</exec_depend>
  <exec_depend>hexa_cnc</exec_depend>
  <exec_depend>hexa_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>  <!-- PyPI mcap-ros2-support, pinned in requirements.txt: the bag tests' independent ROS 2 decoder (rosdep key in the -pip convention, not checked against rosdistro here) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
