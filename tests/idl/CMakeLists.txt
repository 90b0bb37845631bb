gaitopt_cc_test(NAME idl_test
  SRCS cdr_test.cc
  DEPS gaitopt_wire gaitopt_ros2)
