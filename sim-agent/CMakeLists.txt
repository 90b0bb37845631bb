# The planar QRHex simulator model: a library the sim agent's Body, calibration and the emulator build on.
gaitopt_cc_library(NAME gaitopt_sim_model
  SRCS qrhex_model.cc detail/qrhex_dynamics.cc model_file.cc reality_gap.cc calibration.cc imu_model.cc
  HDRS qrhex_model.h detail/qrhex_dynamics.h model_file.h reality_gap.h calibration.h imu_model.h
  DEPS gaitopt_gait Eigen3::Eigen Threads::Threads
  PRIVATE_DEPS gaitopt_json nlohmann_json::nlohmann_json)
# The integrator's inner loop calls sqrt, sin and cos every step: without errno (which nothing here reads)
# sqrt compiles to one instruction instead of a call guarded by a domain check. Results are unchanged.
set_source_files_properties(detail/qrhex_dynamics.cc PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")

# The simulation agent's Body.
gaitopt_cc_library(NAME gaitopt_sim_body
  SRCS sim_body.cc
  HDRS sim_body.h
  DEPS gaitopt_sim_model gaitopt_agent)

# The hardware emulator (`gaitopt-sim emulate`): the model in real time behind ROS 2 driver topics.
gaitopt_cc_library(NAME gaitopt_sim_emulator
  SRCS emulator.cc emulate_command.cc
  HDRS emulator.h commands.h
  DEPS gaitopt_sim_model gaitopt_ros2 gaitopt_wire gaitopt_program
  PRIVATE_DEPS spdlog::spdlog)

# `gaitopt-sim calibrate`: eq. 1 against a study read from the server (or its database file, read-only).
gaitopt_cc_library(NAME gaitopt_sim_calibrate
  SRCS calibrate_command.cc
  HDRS commands.h
  DEPS gaitopt_sim_model gaitopt_wire gaitopt_program
  PRIVATE_DEPS gaitopt_query gaitopt_study nlohmann_json::nlohmann_json spdlog::spdlog)

gaitopt_cc_binary(NAME gaitopt-sim
  SRCS sim_main.cc
  DEPS gaitopt_sim_body gaitopt_sim_calibrate gaitopt_sim_emulator gaitopt_program spdlog::spdlog)
