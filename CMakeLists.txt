# gaitopt: gait optimisation for RHex-style robots (README.md describes the parts, docs/ARCHITECTURE.md how
# they depend on each other). The top level finds packages, sets options and adds the folders; each folder
# declares its own targets with the helpers of cmake/GaitoptTargets.cmake.
cmake_minimum_required(VERSION 3.25)
project(gaitopt VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(GAITOPT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GAITOPT_WERROR "Treat warnings as errors" ON)
option(GAITOPT_TESTS "Build the unit, integration and golden tests (needs GoogleTest)" ON)
option(GAITOPT_BENCHMARKS "Build the benchmarks of tests/bench (needs GAITOPT_TESTS)" ON)
option(GAITOPT_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang and GAITOPT_TESTS)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
if(GAITOPT_WERROR)
  add_compile_options(-Werror)
endif()
if(GAITOPT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(GAITOPT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "GAITOPT_FUZZ needs clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Coverage instrumentation everywhere; only the fuzz targets link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CycloneDDS 0.10 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL 3 REQUIRED)  # reads the DDS Security identity certificate's subject
find_package(CLI11 2.1 REQUIRED)
find_package(Threads REQUIRED)
find_package(spdlog REQUIRED)
find_package(Boost 1.74 REQUIRED)  # header-only: Boost.Math distributions, Boost.Random Sobol

add_compile_definitions(GAITOPT_VERSION="${PROJECT_VERSION}")
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(GaitoptTargets)

add_subdirectory(gait)
add_subdirectory(program)
add_subdirectory(study)
add_subdirectory(idl)
add_subdirectory(storage)
add_subdirectory(query)
add_subdirectory(plot)
add_subdirectory(server)
add_subdirectory(web)
add_subdirectory(agent)
add_subdirectory(robot-agent)
add_subdirectory(sim-agent)
add_subdirectory(deploy)

if(GAITOPT_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
