<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>my_servo</name>
  <version>0.1.0</version>
  <description>An example hexa servo: a PID position loop with velocity feed-forward written on the hexa node SDK (hexa_ros.sdk.AxisNode), swapped into the graph with `hexa run --replace servo=my_servo/my_servo`.</description>
  <maintainer email="maintainers@users.noreply.hexa.example">Hexa maintainers</maintainer>
  <license file="LICENSE">Apache-2.0</license>

  <!-- the SDK (the contract: clock, barrier, stamps, QoS, parameters) and what it runs on -->
  <exec_depend>hexa_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- tests/ros/test_sdk.py swaps the example into the graph -->
  <test_depend>hexa_eval</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
