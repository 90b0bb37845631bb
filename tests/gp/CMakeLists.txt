gaitopt_cc_test(NAME gp_test
  SRCS affine_golden_test.cc fit_test.cc golden_test.cc grid_posterior_test.cc lazy_ucl_test.cc likelihood_test.cc
       matern_test.cc
  DEPS gaitopt_gp nlohmann_json::nlohmann_json Eigen3::Eigen)
# The golden data is what its committed scikit-learn and numpy scripts make.
gaitopt_golden_check(NAME gp_reproducible SCRIPT tests/golden/make_gp_golden.py)
gaitopt_golden_check(NAME affine_reproducible SCRIPT tests/golden/make_affine_golden.py)
# The same tests on the x86-64 baseline kernels, which a CPU without AVX2 and FMA runs
# (server/gp/detail/stream_kernels.h).
add_test(NAME gp_test.baseline_simd COMMAND gp_test)
set_tests_properties(gp_test.baseline_simd PROPERTIES ENVIRONMENT GAITOPT_SIMD=baseline)
