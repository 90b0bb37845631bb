# Unit tests of the robot agent's pieces that need no DDS: config parsing, trial plan, safety checks,
# traces from motion capture, the csv replay, the operator prompts, the control loop's timing and the
# drivers' health check.
gaitopt_cc_test(NAME robot_test
  SRCS robot_config_test.cc trial_plan_test.cc safety_test.cc trace_builder_test.cc csv_mocap_test.cc
       operator_console_test.cc rate_loop_test.cc health_check_test.cc power_source_test.cc
       imu_source_test.cc
  DEPS gaitopt_robot gaitopt_sim_body)

# The ROS 2 motion-capture back ends' config and message handling (no DDS traffic).
gaitopt_cc_test(NAME robot_ros2_test
  SRCS ros2_mocap_test.cc
  DEPS gaitopt_robot_ros2)
