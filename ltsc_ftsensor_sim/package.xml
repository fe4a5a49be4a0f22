<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ltsc_ftsensor_sim</name>
  <version>0.1.0</version>
  <description>The force/torque handle of ltsc: a simulated ATI Mini45 with two buttons (sensor model, force profiles), the 100 ms moving median filter stage (wrench_filter_node), and an ATI Net F/T RDT client (netft_rdt_node) with a loopback sensor simulator.</description>
  <maintainer email="maintainers@ltsc.example.org">ltsc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ltsc_msgs</exec_depend>
  <exec_depend>ltsc_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
