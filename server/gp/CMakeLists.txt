# Gaussian-process core for the UCL optimiser (DESIGN §6): Matern 5/2 kernel, exact regression with
# hyper-parameter fitting (LBFGSpp, header-only, found in the system include path), grid posterior.
add_library(gaitopt_gp
  gp_regression.cc
  hyper_prior.cc
  grid_posterior.cc
  grid_posterior_snapshot.cc
  matern.cc
)
target_include_directories(gaitopt_gp PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gaitopt_gp PUBLIC gaitopt_gait Eigen3::Eigen)
find_path(LBFGSPP_INCLUDE_DIR LBFGSB.h REQUIRED DOC "LBFGSpp (header-only L-BFGS-B)")
target_include_directories(gaitopt_gp SYSTEM PRIVATE ${LBFGSPP_INCLUDE_DIR})
