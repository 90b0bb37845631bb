add_executable(gp_test
  affine_golden_test.cc
  fit_test.cc
  golden_test.cc
  grid_posterior_test.cc
  likelihood_test.cc
  matern_test.cc
)
target_link_libraries(gp_test PRIVATE gaitopt_gp GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(gp_test PRIVATE GAITOPT_GOLDEN_DIR="${PROJECT_SOURCE_DIR}/tests/golden")
gtest_discover_tests(gp_test)

# The golden data is what its committed scikit-learn script makes.
add_test(NAME golden.gp_reproducible COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/golden/make_gp_golden.py --check)
add_test(NAME golden.affine_reproducible COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/golden/make_affine_golden.py --check)
