gaitopt_cc_test(NAME server_test
  SRCS annealing_test.cc management_test.cc nelder_mead_test.cc optimizer_test.cc queries_test.cc regret_test.cc scheduler_test.cc
       study_test.cc ucl_index_test.cc ucl_test.cc
  DEPS gaitopt_server_core gaitopt_storage nlohmann_json::nlohmann_json Eigen3::Eigen)
gaitopt_golden_check(NAME ucl_reproducible SCRIPT tests/golden/make_ucl_golden.py)
# The Nelder-Mead golden sequences are exactly what scipy makes from the committed script.
gaitopt_golden_check(NAME nelder_mead_reproducible SCRIPT tests/golden/make_nelder_mead_golden.py)
