# The gait and its cost: Buehler clock, harmonic score and speed (Eigen's FFT), traces, Status, this host.
gaitopt_cc_library(NAME gaitopt_gait
  SRCS buehler_clock.cc cost.cc host.cc imu.cc
  HDRS buehler_clock.h cost.h host.h imu.h status.h trace.h
  PRIVATE_DEPS Eigen3::Eigen)

# JSON text from outside the process, parsed with its nesting bounded (every reader of untrusted JSON).
gaitopt_cc_library(NAME gaitopt_json
  SRCS json_text.cc
  HDRS json_text.h
  DEPS gaitopt_gait nlohmann_json::nlohmann_json)
