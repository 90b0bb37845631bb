# What every main() shares: program options, usage errors, logging to stderr, stop signals (header-only).
# --version names the git commit, from a header the gaitopt_git_commit target keeps current.
set(generated ${PROJECT_BINARY_DIR}/generated)
add_custom_target(gaitopt_git_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DOUT=${generated}/gaitopt_git_commit.h
          -P ${PROJECT_SOURCE_DIR}/cmake/git_commit.cmake
  BYPRODUCTS ${generated}/gaitopt_git_commit.h
  COMMENT "Recording the git commit for --version")
gaitopt_cc_library(NAME gaitopt_program HDRS program.h DEPS CLI11::CLI11 spdlog::spdlog CycloneDDS::ddsc)
target_include_directories(gaitopt_program INTERFACE ${generated})
add_dependencies(gaitopt_program gaitopt_git_commit)
