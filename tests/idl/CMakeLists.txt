gaitopt_cc_test(NAME idl_test
  SRCS cdr_test.cc
  DEPS gaitopt_wire gaitopt_ros2 nlohmann_json::nlohmann_json)

# Uses DDS domains 124 and 125, openssl and deploy/pki/make-lab-pki.
gaitopt_cc_test(NAME identity_test
  SRCS identity_test.cc
  DEPS gaitopt_wire)

# The ROS 2 messages' wire bytes, written independently of idlc by a committed script.
gaitopt_golden_check(NAME ros2_cdr_reproducible SCRIPT tests/golden/make_ros2_cdr_golden.py)
