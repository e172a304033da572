<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vehicle_dcc</name>
  <version>0.2.0</version>
  <description>Decentralized compliance control (DCC) of multi-axle heavy trucks with electro-hydraulic actuator suspension on a ROS 2 node graph: plant simulation, per-corner controllers, the centralized M-PID baseline, MCAP recording and bus-traffic measurement.</description>
  <maintainer email="maintainers@vehicle-dcc.org">vehicle_dcc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>vehicle_dcc_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- rosdep keys of the Python libraries (requirements.txt pins them for the venv). Keys ending in -pip
       are rosdep's pip keys: python3-cantools-pip is in rosdistro's python.yaml; mcap, mcap_ros2 and
       zstandard have no key there yet (python3-numba resolves on Debian, not on Ubuntu noble). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <exec_depend>python3-zstandard-pip</exec_depend>
  <exec_depend>python3-cantools-pip</exec_depend>
  <exec_depend>python3-control-pip</exec_depend>
  <!-- the studies (vehicle-dcc study): Dask runs them, pyarrow writes the Parquet table. dask and
       distributed carry the names of their Debian packages; pyarrow has none in Debian 12, hence a pip key. -->
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>python3-psutil</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
