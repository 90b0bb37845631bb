# Unit tests per module (GoogleTest), multi-process integration tests on loopback DDS, benchmarks.
include(GoogleTest)
add_subdirectory(gait)
add_subdirectory(storage)
add_subdirectory(server)
add_subdirectory(sim)
add_subdirectory(robot)
add_subdirectory(integration)
add_subdirectory(gp)
add_subdirectory(idl)
add_subdirectory(plot)
add_subdirectory(web)
add_subdirectory(fuzz)
if(GAITOPT_BENCHMARKS)
  add_subdirectory(bench)
endif()

# A daemon-only build (no tests, no benchmarks) configures on a machine without GoogleTest.
add_test(NAME build.daemon_only_configures
         COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR} -B ${CMAKE_CURRENT_BINARY_DIR}/daemon-only -G ${CMAKE_GENERATOR}
                 -DGAITOPT_TESTS=OFF -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON)
