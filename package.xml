<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cdpr_reconfig_ros</name>
  <version>0.1.0</version>
  <description>
    Stability-checked cable reconfiguration planning for reconfigurable cable-driven parallel
    robots: library, command line (cdpr-reconfig) and ROS 2 nodes.
  </description>
  <maintainer email="dev@example.com">cdpr_reconfig developers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>cdpr_reconfig_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>rcl_interfaces</depend>
  <depend>visualization_msgs</depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rtree</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- Not in rosdep: install with pip (versions in requirements.txt): trimesh, mcap, mcap-ros2-support, foxglove-sdk -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
