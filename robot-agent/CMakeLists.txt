# The robot agent's pieces that need no DDS: config, control-loop timing, trial plan, safety, traces,
# csv motion capture, operator prompts, the drivers' health check, and the Body that runs a trial on any MotorBus and MocapSource.
gaitopt_cc_library(NAME gaitopt_robot
  SRCS robot_config.cc rate_loop.cc trial_plan.cc safety.cc trace_builder.cc csv_mocap.cc operator_console.cc
       robot_body.cc health_check.cc power_source.cc imu_source.cc
  HDRS robot_config.h rate_loop.h trial_plan.h safety.h trace_builder.h csv_mocap.h operator_console.h
       robot_body.h motor_bus.h mocap_source.h health_check.h power_source.h imu_source.h
  DEPS gaitopt_gait gaitopt_agent
  PRIVATE_DEPS gaitopt_json nlohmann_json::nlohmann_json spdlog::spdlog)

# The ROS 2 back ends: ros2-control motors and the ros2-* motion-capture sources.
gaitopt_cc_library(NAME gaitopt_robot_ros2
  SRCS ros2_backends.cc
  HDRS ros2_backends.h
  DEPS gaitopt_robot gaitopt_ros2
  PRIVATE_DEPS spdlog::spdlog)

gaitopt_cc_binary(NAME gaitopt-robot
  SRCS robot_main.cc
  DEPS gaitopt_robot_ros2 gaitopt_program spdlog::spdlog)
