# Benchmarks: executables printing JSON; not registered as ctest tests (only the unit test of the paired
# statistics that compare reports is).
add_executable(sim_bench
  sim_bench.cc
)
target_link_libraries(sim_bench PRIVATE gaitopt_sim_model)
target_link_libraries(sim_bench PRIVATE CLI11::CLI11)

add_executable(sim_landscape
  sim_landscape.cc
)
target_link_libraries(sim_landscape PRIVATE gaitopt_sim_model CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(gp_bench
  gp_bench.cc
)
target_link_libraries(gp_bench PRIVATE gaitopt_gp CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(gp_bench PRIVATE GAITOPT_GP_BENCH_SKLEARN="${CMAKE_CURRENT_SOURCE_DIR}/gp_bench_sklearn.py")

# The statistics of a paired comparison (Wilcoxon signed-rank, medians, convergence trial).
add_library(gaitopt_paired_stats STATIC
  paired_stats.cc
)
target_include_directories(gaitopt_paired_stats PUBLIC ${PROJECT_SOURCE_DIR})

gaitopt_cc_test(NAME paired_stats_test SRCS paired_stats_test.cc DEPS gaitopt_paired_stats nlohmann_json::nlohmann_json)
# The golden values are what scipy.stats.wilcoxon makes from the committed script.
gaitopt_golden_check(NAME paired_stats_reproducible SCRIPT tests/golden/make_paired_stats_golden.py)

# The paper's comparison (Table II, Fig. 4) on the simulated robot, paired over epochs against a reference
# no method ran; docs/RESULTS.md quotes it.
add_executable(compare
  bench_trials.cc
  compare.cc
  compare_options.cc
  compare_report.cc
  reference.cc
  regret_svg.cc
)
target_link_libraries(compare PRIVATE gaitopt_server_core gaitopt_sim_model gaitopt_paired_stats gaitopt_json gaitopt_plot
                      CLI11::CLI11 nlohmann_json::nlohmann_json)
# Its trials scored from a simulated IMU stay paired with capture-only ones.
gaitopt_cc_test(NAME bench_trials_test SRCS bench_trials_test.cc bench_trials.cc DEPS gaitopt_server_core gaitopt_sim_model
                nlohmann_json::nlohmann_json)

# The bo_suite benchmark (tests/bench/bo_suite.py): an agent answering trials from a known noisy test
# function, so ucl runs through the real server over DDS. Its --quick run is a smoke test of the path.
add_executable(bo_function_agent
  bo_function_agent.cc
)
target_link_libraries(bo_function_agent PRIVATE gaitopt_agent gaitopt_program CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
add_test(NAME bench.bo_suite_quick
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/bo_suite.py --quick --bindir ${PROJECT_BINARY_DIR}
                 --srcdir ${PROJECT_SOURCE_DIR} --domain 130 --json ${CMAKE_CURRENT_BINARY_DIR}/bo_suite_quick.json)
set_tests_properties(bench.bo_suite_quick PROPERTIES TIMEOUT 180 LABELS integration)

# How long ucl's default model (MAP refit and rebuild after every result) holds the loop, against a
# scikit-learn refit on the same data.
add_executable(ucl_bench ucl_bench.cc)
target_link_libraries(ucl_bench PRIVATE gaitopt_server_core CLI11::CLI11 nlohmann_json::nlohmann_json)

# Canned-result agents in one process for the server's ingest and round-trip benchmarks (server_load.py).
add_executable(load_agents load_agents.cc)
target_link_libraries(load_agents PRIVATE gaitopt_wire gaitopt_program CLI11::CLI11 nlohmann_json::nlohmann_json)

# The IMU's height spectrum against the true height's over a grid of gaits on the simulated robot.
add_executable(imu_landscape
  imu_landscape.cc
)
target_link_libraries(imu_landscape PRIVATE gaitopt_sim_model CLI11::CLI11 nlohmann_json::nlohmann_json Eigen3::Eigen)
