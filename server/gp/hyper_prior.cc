#include "server/gp/hyper_prior.h"

#include <cmath>
#include <numbers>

namespace gaitopt::gp {
namespace {

bool PositiveFinite(double value) { return std::isfinite(value) && value > 0.0; }

// log N(x; mean, sd^2), adding its derivative in x to *derivative.
double LogNormalDensity(double x, double mean, double sd, double* derivative) {
  const double z = (x - mean) / sd;
  if (derivative != nullptr) *derivative += -z / sd;
  return -0.5 * z * z - std::log(sd) - 0.5 * std::log(2.0 * std::numbers::pi);
}

}  // namespace

HyperPrior HyperPrior::Default(int dims) {
  HyperPrior prior;
  prior.log_length_scale_mean =
      Eigen::VectorXd::Constant(dims, std::numbers::sqrt2 + 0.5 * std::log(static_cast<double>(dims)));
  return prior;
}

HyperPrior HyperPrior::LowDimensional(int dims) {
  // E[log l] = digamma(3) - log 6 and sd[log l] = sqrt(trigamma(3)) for l ~ Gamma(3, rate 6).
  constexpr double kDigamma3 = 0.92278433509846713939;
  constexpr double kTrigamma3 = 0.39493406684822643647;
  HyperPrior prior;
  prior.log_length_scale_mean = Eigen::VectorXd::Constant(dims, kDigamma3 - std::log(6.0));
  prior.log_length_scale_sd = std::sqrt(kTrigamma3);
  return prior;
}

HyperPrior HyperPrior::CentredOn(const Eigen::VectorXd& length_scales) {
  HyperPrior prior = Default(static_cast<int>(length_scales.size()));
  prior.log_length_scale_mean = length_scales.array().log().matrix();
  return prior;
}

bool HyperPrior::Valid(int dims, std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why != nullptr) *why = message;
    return false;
  };
  if (log_length_scale_mean.size() != dims)
    return fail("log_length_scale_mean has " + std::to_string(log_length_scale_mean.size()) +
                " entries; the inputs have " + std::to_string(dims) + " parameters");
  if (!log_length_scale_mean.allFinite()) return fail("log_length_scale_mean has a value that is not finite");
  if (!std::isfinite(log_signal_variance_mean) || !std::isfinite(log_noise_variance_mean))
    return fail("the log signal and noise variance means must be finite");
  if (!PositiveFinite(log_length_scale_sd) || !PositiveFinite(log_signal_variance_sd) ||
      !PositiveFinite(log_noise_variance_sd))
    return fail("every prior sd must be positive and finite");
  return true;
}

double HyperPrior::LogDensity(const Eigen::VectorXd& theta, Eigen::VectorXd* gradient) const {
  const Eigen::Index dims = log_length_scale_mean.size();
  double value = 0.0;
  for (Eigen::Index i = 0; i < dims; ++i)
    value += LogNormalDensity(theta(i), log_length_scale_mean(i), log_length_scale_sd,
                              gradient ? &(*gradient)(i) : nullptr);
  value += LogNormalDensity(theta(dims), log_signal_variance_mean, log_signal_variance_sd,
                            gradient ? &(*gradient)(dims) : nullptr);
  value += LogNormalDensity(theta(dims + 1), log_noise_variance_mean, log_noise_variance_sd,
                            gradient ? &(*gradient)(dims + 1) : nullptr);
  return value;
}

}  // namespace gaitopt::gp
