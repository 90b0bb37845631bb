gaitopt_cc_test(NAME sim_test
  SRCS qrhex_model_test.cc model_file_test.cc emulation_test.cc reality_gap_test.cc physics_test.cc imu_model_test.cc
  DEPS gaitopt_sim_body Eigen3::Eigen)

# The ROS 2 interop types and the hardware emulator, over loopback DDS (domains 150-159).
gaitopt_cc_test(NAME emulator_test
  SRCS emulator_test.cc
  DEPS gaitopt_sim_emulator gaitopt_wire gaitopt_ros2
  TIMEOUT 60)
