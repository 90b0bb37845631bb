# Plots as SVG: one renderer (svg) and the figures of gaitopt's data (plots), shared by the command line
# and the web view.
gaitopt_cc_library(NAME gaitopt_plot
  SRCS svg.cc plots.cc
  HDRS svg.h plots.h
  DEPS gaitopt_gait nlohmann_json::nlohmann_json)
