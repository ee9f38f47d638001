<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexa_cam</name>
  <version>0.1.0</version>
  <description>Milling tasks: path and orientation functions, YAML and G-code loaders, sampling and the actuator set-point table, pre-run verification and feed planning, and the cam node.</description>
  <maintainer email="maintainers@users.noreply.hexa.example">Hexa maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>

  <!-- rosdep keys of every module the package imports (tests/test_packages.py checks them) -->
  <exec_depend>hexa_common</exec_depend>
  <exec_depend>hexa_plant</exec_depend>
  <exec_depend>hexa_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- a pip key of rosdep (the feed plan's time-optimal parametrisation) -->
  <exec_depend>python3-toppra-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
