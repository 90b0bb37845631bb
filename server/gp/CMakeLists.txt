# Gaussian-process core for the ucl optimiser: Matern 5/2 kernel, exact regression with MAP hyper-parameter
# fits (LBFGSpp, header-only, found in the system include path), the grid posterior.
find_path(LBFGSPP_INCLUDE_DIR LBFGSB.h REQUIRED DOC "LBFGSpp (header-only L-BFGS-B)")
gaitopt_cc_library(NAME gaitopt_gp
  SRCS gp_regression.cc hyper_prior.cc grid_posterior.cc matern.cc detail/stream_kernels.cc
  HDRS gp_regression.h hyper_prior.h grid_posterior.h matern.h
  DEPS gaitopt_gait Eigen3::Eigen)
target_include_directories(gaitopt_gp SYSTEM PRIVATE ${LBFGSPP_INCLUDE_DIR})
# glibc's vector math (the AVX2 exp of the Matern kernel row, detail/stream_kernels.cc).
target_link_libraries(gaitopt_gp PRIVATE mvec)
