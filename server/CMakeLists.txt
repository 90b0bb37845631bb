# The optimisation daemon and the command line. gaitopt_server_core holds everything both need except
# main(), so unit tests link it too.
add_subdirectory(gp)
add_library(gaitopt_server_core
  annealing.cc
  cli_format.cc
  control.cc
  nelder_mead.cc
  optimizers.cc
  queries.cc
  regret.cc
  scheduler.cc
  study.cc
  ucl.cc
  ucl_model.cc
  ucl_index.cc
)
target_include_directories(gaitopt_server_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gaitopt_server_core PUBLIC gaitopt_gait gaitopt_gp gaitopt_storage nlohmann_json::nlohmann_json Boost::headers)

add_executable(gaitopt-server server_main.cc service.cc)
target_link_libraries(gaitopt-server PRIVATE gaitopt_server_core gaitopt_wire)

add_executable(gaitopt cli_main.cc)
target_link_libraries(gaitopt PRIVATE gaitopt_server_core gaitopt_wire)
