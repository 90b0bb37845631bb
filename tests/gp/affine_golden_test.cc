// Golden tests of ucl's model against numpy and scipy (tests/golden/make_affine_golden.py makes
// affine_golden.json): the grid posterior with the affine simulation prior's rank-2 basis agrees with
// Rasmussen and Williams' explicit-basis formulas (mean, sd, the posterior of (rho, b), the likelihood),
// and the MAP fit with ucl's starts reaches the best log posterior scipy's L-BFGS-B finds from 11 starts.
// Also the priors' gradients against central differences.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "server/gp/gp_regression.h"
#include "tests/gp/golden_json.h"
#include "server/gp/grid_posterior.h"
#include "server/gp/hyper_prior.h"

namespace gaitopt::gp {
namespace {

using nlohmann::json;

const json& Golden() {
  static const json golden = testing::LoadGolden("affine_golden.json");
  return golden;
}

using testing::Matrix;
using testing::Vector;

TEST(AffineGolden, GridPosteriorWithTheRankTwoBasisMatchesTheExplicitBasisFormulas) {
  ASSERT_FALSE(Golden().is_null()) << "affine_golden.json missing or unreadable";
  for (const json& c : Golden().at("affine")) {
    const Eigen::MatrixXd grid = Matrix(c.at("grid"));
    const Eigen::VectorXd sim = Vector(c.at("sim_mean"));
    const Eigen::VectorXd beta0 = Vector(c.at("beta0"));
    const Eigen::VectorXd sd = Vector(c.at("beta_prior_sd"));
    Eigen::MatrixXd basis(grid.rows(), 2);
    basis.col(0) = sd(0) * sim;
    basis.col(1).setConstant(sd(1));
    MaternHyper hyper;
    hyper.length_scales = Vector(c.at("length_scales"));
    hyper.signal_variance = c.at("signal_variance").get<double>();
    hyper.noise_variance = c.at("noise_variance").get<double>();
    const Eigen::VectorXd prior_mean = beta0(0) * sim + Eigen::VectorXd::Constant(grid.rows(), beta0(1));
    Result<GridPosterior> posterior = GridPosterior::Create(grid, hyper, prior_mean, basis);
    ASSERT_TRUE(posterior.ok()) << posterior.message();
    const Eigen::VectorXd y = Vector(c.at("y"));
    for (std::size_t i = 0; i < c.at("arms").size(); ++i)
      ASSERT_TRUE(posterior->Observe(c.at("arms")[i].get<int>(), y(static_cast<Eigen::Index>(i))).ok());
    const double mean_error = (posterior->mean() - Vector(c.at("mean"))).cwiseAbs().maxCoeff();
    const double sd_error = (posterior->stddev() - Vector(c.at("std"))).cwiseAbs().maxCoeff();
    EXPECT_LT(mean_error, 1e-9) << c.at("name");
    EXPECT_LT(sd_error, 1e-9) << c.at("name");
    // (rho, b) = beta0 + C c with C = diag(sd): mean and covariance.
    const GridPosterior::Coefficients coefficients = posterior->BasisPosterior();
    const Eigen::Vector2d beta = beta0 + sd.cwiseProduct(coefficients.mean);
    const Eigen::Matrix2d covariance = sd.asDiagonal() * coefficients.covariance * sd.asDiagonal();
    EXPECT_LT((beta - Vector(c.at("beta_mean"))).cwiseAbs().maxCoeff(), 1e-9) << c.at("name");
    EXPECT_LT((covariance - Matrix(c.at("beta_covariance"))).cwiseAbs().maxCoeff(), 1e-9) << c.at("name");
    EXPECT_NEAR(posterior->LogMarginalLikelihood(), c.at("lml").get<double>(), 1e-9) << c.at("name");
    // The dense likelihood with the basis as a fixed covariance term agrees.
    const Eigen::MatrixXd x = posterior->ObservedInputs();
    const Eigen::MatrixXd observed_basis = posterior->ObservedBasis();
    Result<LogLikelihood> dense = LogMarginalLikelihood(x, posterior->ObservedResiduals(),
                                                        Eigen::VectorXd::Ones(x.rows()), hyper, false, &observed_basis);
    ASSERT_TRUE(dense.ok()) << dense.message();
    EXPECT_NEAR(dense->value, c.at("lml").get<double>(), 1e-9) << c.at("name");
    std::cout << c.at("name").get<std::string>() << ": mean error " << mean_error << ", sd error " << sd_error
              << ", rho " << beta(0) << ", b " << beta(1) << "\n";
  }
}

HyperPrior PriorFrom(const json& entry) {
  HyperPrior prior;
  prior.log_length_scale_mean = Vector(entry.at("log_length_scale_mean"));
  prior.log_length_scale_sd = entry.at("log_length_scale_sd").get<double>();
  prior.log_signal_variance_mean = entry.at("log_signal_variance_mean").get<double>();
  prior.log_signal_variance_sd = entry.at("log_signal_variance_sd").get<double>();
  prior.log_noise_variance_mean = entry.at("log_noise_variance_mean").get<double>();
  prior.log_noise_variance_sd = entry.at("log_noise_variance_sd").get<double>();
  return prior;
}

TEST(AffineGolden, MapFitReachesScipysBestLogPosteriorFromElevenStarts) {
  ASSERT_FALSE(Golden().is_null());
  for (const json& c : Golden().at("map_fits")) {
    const Eigen::MatrixXd x = Matrix(c.at("x"));
    const Eigen::VectorXd y = Vector(c.at("y"));
    const Eigen::VectorXd ones = Eigen::VectorXd::Ones(x.rows());
    FitOptions options;
    const json& bounds = c.at("bounds");
    options.bounds = {bounds.at("length_scale_min"), bounds.at("length_scale_max"), bounds.at("signal_variance_min"),
                      bounds.at("signal_variance_max"), bounds.at("noise_variance_min"), bounds.at("noise_variance_max")};
    options.prior = PriorFrom(c.at("prior"));
    options.basis = Matrix(c.at("basis"));
    // ucl's rule: the current values and the prior's mode, then four seeded draws from the prior.
    MaternHyper current, mode;
    current.length_scales = Eigen::VectorXd::Constant(x.cols(), 0.3);
    current.signal_variance = 1.0;
    current.noise_variance = 0.1;
    mode.length_scales = options.prior->log_length_scale_mean.array().exp().matrix();
    mode.signal_variance = 1.0;
    mode.noise_variance = std::exp(-4.0);
    options.starts_at = {current, mode};
    options.random_starts = 4;
    options.seed = 11;
    Result<MaternHyper> fitted = FitHyperparameters(x, y, ones, options);
    ASSERT_TRUE(fitted.ok()) << fitted.message();
    const Eigen::MatrixXd* basis = options.basis.cols() > 0 ? &options.basis : nullptr;
    Result<LogLikelihood> value = LogMarginalPosterior(x, y, ones, *fitted, *options.prior, basis);
    ASSERT_TRUE(value.ok());
    const double best = c.at("best_log_posterior").get<double>();
    EXPECT_GE(value->value, best - 1e-6 * std::max(1.0, std::abs(best))) << c.at("name");
    std::cout << c.at("name").get<std::string>() << ": log posterior " << value->value << " (scipy best " << best
              << "), l = (" << fitted->length_scales.transpose() << "), sf2 = " << fitted->signal_variance
              << ", sn2 = " << fitted->noise_variance << "\n";
  }
}

TEST(HyperPrior, GradientMatchesCentralDifferences) {
  HyperPrior prior = HyperPrior::CentredOn(Eigen::Vector3d(0.2, 0.5, 1.1));
  prior.log_signal_variance_mean = std::log(0.25);
  const Eigen::VectorXd theta = (Eigen::VectorXd(5) << -1.0, 0.3, -2.0, 0.7, -5.0).finished();
  Eigen::VectorXd gradient = Eigen::VectorXd::Zero(5);
  prior.LogDensity(theta, &gradient);
  for (Eigen::Index i = 0; i < 5; ++i) {
    Eigen::VectorXd up = theta, down = theta;
    up(i) += 1e-5;
    down(i) -= 1e-5;
    const double numeric = (prior.LogDensity(up, nullptr) - prior.LogDensity(down, nullptr)) / 2e-5;
    EXPECT_NEAR(gradient(i), numeric, 1e-7 * std::max(1.0, std::abs(numeric))) << i;
  }
  // Its value is the sum of the five normal log densities.
  double expected = 0.0;
  const double means[] = {std::log(0.2), std::log(0.5), std::log(1.1), std::log(0.25), -4.0};
  const double sds[] = {std::sqrt(3.0), std::sqrt(3.0), std::sqrt(3.0), 1.0, 1.0};
  for (int i = 0; i < 5; ++i) {
    const double z = (theta(i) - means[i]) / sds[i];
    expected += -0.5 * z * z - std::log(sds[i] * std::sqrt(2.0 * M_PI));
  }
  EXPECT_NEAR(prior.LogDensity(theta, nullptr), expected, 1e-12);
}

TEST(LogMarginalPosterior, GradientWithABasisMatchesCentralDifferences) {
  const json& c = Golden().at("map_fits").at(2);  // the case with a basis
  const Eigen::MatrixXd x = Matrix(c.at("x"));
  const Eigen::VectorXd y = Vector(c.at("y"));
  const Eigen::MatrixXd basis = Matrix(c.at("basis"));
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(x.rows());
  const HyperPrior prior = PriorFrom(c.at("prior"));
  const Eigen::VectorXd theta = (Eigen::VectorXd(5) << std::log(0.3), std::log(0.7), std::log(1.4), 0.2, -3.0).finished();
  Result<LogLikelihood> at = LogMarginalPosterior(x, y, ones, FromLogParams(theta), prior, &basis);
  ASSERT_TRUE(at.ok()) << at.message();
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    Eigen::VectorXd up = theta, down = theta;
    up(i) += 1e-6;
    down(i) -= 1e-6;
    const double numeric = (LogMarginalPosterior(x, y, ones, FromLogParams(up), prior, &basis)->value -
                            LogMarginalPosterior(x, y, ones, FromLogParams(down), prior, &basis)->value) / 2e-6;
    EXPECT_NEAR(at->gradient(i), numeric, 1e-6 * std::max(1.0, std::abs(numeric))) << i;
  }
}

}  // namespace
}  // namespace gaitopt::gp
