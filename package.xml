<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>frictionga_ros</name>
  <version>0.1.0</version>
  <description>Contact friction compensation for a constrained two-link arm with an on-line
    genetic algorithm (Liaw and Huang, 1998): plant, computed-torque controller, friction
    learners, recorder and player as rclpy nodes.</description>
  <maintainer email="frictionga-ros@example.org">frictionga_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- every key below is compared with the package's imports by test/test_package.py -->
  <!-- ROS 2 interfaces and client library -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- optional at run time: with it the plant also publishes TF live -->
  <exec_depend>tf2_msgs</exec_depend>
  <!-- third-party Python (rosdep keys of the rosdistro; -pip keys install from PyPI) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-llvmlite-pip</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>

  <!-- the optional features (setup.py's extras mujoco, sweep, live; frictionga_ros/core/
       extras.py): not needed to run the graph, record and report; the tests use them all -->
  <test_depend>python3-pyarrow-pip</test_depend>
  <test_depend>python3-dask-distributed-pip</test_depend>
  <test_depend>python3-mujoco-pip</test_depend>
  <test_depend>python3-foxglove-sdk-pip</test_depend>
  <test_depend>python3-websockets</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <test_depend>ament_index_python</test_depend>
  <test_depend>urdfdom_py</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
