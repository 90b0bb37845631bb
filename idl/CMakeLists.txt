# The wire contract: idlc generates C types from gaitopt.idl; gaitopt_wire wraps them for C++.
idlc_generate(TARGET gaitopt_wire_types FILES gaitopt.idl DEFAULT_EXTENSIBILITY final)
gaitopt_cc_library(NAME gaitopt_wire
  SRCS cdr.cc control_client.cc dds.cc identity.cc messages.cc qos.cc
  HDRS cdr.h control_client.h dds.h identity.h messages.h qos.h detail/cdr_stream.h
  DEPS CycloneDDS::ddsc gaitopt_gait nlohmann_json::nlohmann_json
  PRIVATE_DEPS gaitopt_wire_types gaitopt_json OpenSSL::Crypto)

# ROS 2 interoperability (std_msgs, sensor_msgs, geometry_msgs, nav_msgs, tf2_msgs and mocap4r2_msgs
# as DDS types with ROS 2's names): idlc generates C types from idl/ros2/*.idl into <build>/idl/ros2/;
# gaitopt_ros2 wraps them for C++.
# The IDL files include each other as "ros2/<package>.idl", hence INCLUDES and BASE_DIR of this folder.
idlc_generate(TARGET gaitopt_ros2_types
  FILES ros2/builtin_interfaces.idl ros2/std_msgs.idl ros2/geometry_msgs.idl ros2/sensor_msgs.idl
        ros2/nav_msgs.idl ros2/tf2_msgs.idl ros2/mocap4r2_msgs.idl
  INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}
  BASE_DIR ${CMAKE_CURRENT_SOURCE_DIR}
  DEFAULT_EXTENSIBILITY final)
gaitopt_cc_library(NAME gaitopt_ros2
  SRCS ros2_messages.cc
  HDRS ros2_messages.h
  DEPS gaitopt_wire
  PRIVATE_DEPS gaitopt_ros2_types)
