# Fuzzing. make_fuzz_seeds (every build) writes the seed corpus, and fuzz.seeds_current checks that the
# committed corpus is its output. With GAITOPT_FUZZ (clang; the debug preset) each <name>_fuzz.cc is a
# libFuzzer target, fuzz.<name>.seeds replays its corpus once under the sanitizers, and tests/fuzz/run
# fuzzes every target for a bounded time.
add_library(gaitopt_fuzz_server STATIC fuzz_server.cc fuzz_server.h)
target_link_libraries(gaitopt_fuzz_server PUBLIC gaitopt_server_core PRIVATE nlohmann_json::nlohmann_json)

add_executable(make_fuzz_seeds make_seeds.cc)
target_link_libraries(make_fuzz_seeds PRIVATE gaitopt_fuzz_server gaitopt_wire gaitopt_ros2 nlohmann_json::nlohmann_json)
add_test(NAME fuzz.seeds_current
         COMMAND ${CMAKE_COMMAND} -DSEEDS=$<TARGET_FILE:make_fuzz_seeds> -DSOURCE=${PROJECT_SOURCE_DIR}
                 -DOUT=${CMAKE_CURRENT_BINARY_DIR}/seeds -P ${CMAKE_CURRENT_SOURCE_DIR}/seeds_current.cmake)

set(GAITOPT_FUZZ_TARGETS study_file control_verb trial_result wire_sample robot_config model_file mocap_csv)
set(study_file_DEPS gaitopt_study)
set(control_verb_DEPS gaitopt_fuzz_server)
set(trial_result_DEPS gaitopt_fuzz_server gaitopt_wire)
set(wire_sample_DEPS gaitopt_wire gaitopt_ros2)
set(robot_config_DEPS gaitopt_robot)
set(model_file_DEPS gaitopt_sim_model)
set(mocap_csv_DEPS gaitopt_robot)
if(GAITOPT_FUZZ)
  foreach(target IN LISTS GAITOPT_FUZZ_TARGETS)
    add_executable(${target}_fuzz ${target}_fuzz.cc)
    target_link_libraries(${target}_fuzz PRIVATE ${${target}_DEPS})
    target_link_options(${target}_fuzz PRIVATE -fsanitize=fuzzer)
    add_test(NAME fuzz.${target}.seeds COMMAND ${target}_fuzz -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
  endforeach()
endif()
# Inputs that once failed a target are kept in its corpus as regression-* files (make_fuzz_seeds leaves
# them alone), so fuzz.<name>.seeds replays them on every run.
