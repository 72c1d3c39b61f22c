<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lv_aeroelastic</name>
  <version>0.1.0</version>
  <description>
    Real-time launch vehicle bending mode coupled with transonic flow-state alternations at the
    payload fairing (Dotson et al.): exact event-to-event solver, multiple-scales analytic
    envelope, a ROS 2 node, flight replay and MCAP recording.
  </description>
  <maintainer email="maintainers@users.noreply.lvaeroelastic.example">lv_aeroelastic maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosidl_adapter</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <!-- python3-numba has no rosdep rule for Ubuntu noble (Jazzy): the pip key -->
  <exec_depend>python3-numba-pip</exec_depend>
  <exec_depend>python3-dask-pip</exec_depend>

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-psutil</test_depend>
  <test_depend>python3-pandas</test_depend>
  <test_depend>python3-polars-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
