gaitopt_cc_test(NAME gait_test
  SRCS buehler_clock_test.cc cost_test.cc gait_presets_test.cc host_test.cc imu_test.cc json_text_test.cc status_test.cc
  DEPS gaitopt_gait gaitopt_json nlohmann_json::nlohmann_json)
gaitopt_golden_check(NAME cost_reproducible SCRIPT tests/golden/make_cost_golden.py)
# The IMU golden data (rotation by scipy, spectrum by numpy) are exactly what the committed script makes.
gaitopt_golden_check(NAME imu_reproducible SCRIPT tests/golden/make_imu_golden.py)
