# The optimisation daemon and the command line. gaitopt_server_core holds everything both need except
# main() and the DDS service, so unit tests and benchmarks link it too.
add_subdirectory(gp)
gaitopt_cc_library(NAME gaitopt_server_core
  SRCS annealing.cc cli_format.cc control_verbs.cc model_worker.cc nelder_mead.cc optimizers.cc scheduler.cc
       ucl.cc ucl_model.cc ucl_index.cc
  HDRS annealing.h cli_format.h control_verbs.h model_worker.h nelder_mead.h optimizer.h scheduler.h
       ucl.h ucl_model.h ucl_index.h
  DEPS gaitopt_gait gaitopt_gp gaitopt_storage gaitopt_study gaitopt_query nlohmann_json::nlohmann_json Eigen3::Eigen
  PRIVATE_DEPS gaitopt_json Boost::headers Threads::Threads)

gaitopt_cc_binary(NAME gaitopt-server
  SRCS server_main.cc service.cc single_server.cc agent_writers.h
  DEPS gaitopt_server_core gaitopt_wire gaitopt_json gaitopt_program spdlog::spdlog)

gaitopt_cc_binary(NAME gaitopt
  SRCS cli_main.cc
  DEPS gaitopt_server_core gaitopt_wire gaitopt_json gaitopt_program gaitopt_plot)
