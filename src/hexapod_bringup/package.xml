<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexapod_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the hexapod node graph: which nodes run on the target and host sides, their arguments and start gates (computed as data), and the runner that starts, watches and ends them (ros2 run hexapod_bringup graph).</description>
  <maintainer email="hexapod@example.com">Hexapod maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- The runner imports only hexapod_tools (scenario check, progress), hexapod_ros.dds and .sched;
       it starts the nodes of the others, so it depends on all of them and none on it. -->
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>hexapod_tools</exec_depend>
  <exec_depend>hexapod_ros</exec_depend>
  <exec_depend>hexapod_plant</exec_depend>
  <exec_depend>hexapod_kinematics</exec_depend>
  <exec_depend>hexapod_control</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
