gaitopt_cc_test(NAME idl_test
  SRCS cdr_test.cc
  DEPS gaitopt_wire gaitopt_ros2)

# Uses DDS domains 124 and 125, openssl and deploy/pki/make-lab-pki.
gaitopt_cc_test(NAME identity_test
  SRCS identity_test.cc
  DEPS gaitopt_wire)
