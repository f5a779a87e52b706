<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>preference_advice_interfaces</name>
  <version>0.1.0</version>
  <description>Messages and services of the preference_advice_ros robot team: advice requests, preference vectors, advice events, the world's reset and step, the lockstep robot phases and per-run metrics.</description>
  <maintainer email="preference-advice-ros@example.com">preference_advice_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
