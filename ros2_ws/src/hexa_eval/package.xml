<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexa_eval</name>
  <version>0.1.0</version>
  <description>Measurement and experiments: surface-finish metrics, the in-process simulator, the node graph launcher, recorder and bag analysis, sweeps and reports, and the hexa command.</description>
  <maintainer email="maintainers@users.noreply.hexa.example">Hexa maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>

  <!-- rosdep keys of every module the package imports (tests/test_packages.py checks them) -->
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
  <!-- not imported: what share/hexa_eval/launch/hexa.launch.yaml needs (ros2 launch, its node action) -->
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>launch_yaml</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rich</exec_depend>
  <!-- a pip key of rosdep (bag reading and writing) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- pip (no rosdep key): mcap zstandard lz4 pyarrow distributed (requirements-pip.txt;
       README "Install in a ROS 2 workspace") -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- tests/ros/test_node_limits.py sets parameters through the parameter services -->
  <test_depend>rcl_interfaces</test_depend>
  <!-- a pip key of rosdep: the independent ROS 2 decoder the bag tests read the bag with -->
  <test_depend>mcap-ros2-support</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
