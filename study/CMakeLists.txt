# Study files: StudyConfig, its JSON reader and writer, the gait fields a study names, and the grid of arms.
# The server, the simulator's calibration and the benchmarks all read studies through it.
gaitopt_cc_library(NAME gaitopt_study
  SRCS study.cc study_reader.cc arm_grid.cc
  HDRS study.h arm_grid.h detail/space_names.h
  DEPS gaitopt_gait Eigen3::Eigen
  PRIVATE_DEPS gaitopt_json nlohmann_json::nlohmann_json)
