gaitopt_cc_test(NAME plot_test
  SRCS plots_test.cc
  DEPS gaitopt_plot)
