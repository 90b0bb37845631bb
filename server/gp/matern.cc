#include "server/gp/matern.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "server/gp/detail/stream_kernels.h"

namespace gaitopt::gp {
namespace {

constexpr double kSqrt5 = 2.2360679774997896964;

bool PositiveFinite(double value) { return std::isfinite(value) && value > 0.0; }

}  // namespace

bool MaternHyper::Valid(int dims, std::string* why) const {
  auto fail = [why](std::string message) {
    if (why != nullptr) *why = std::move(message);
    return false;
  };
  if (length_scales.size() != dims) {
    return fail("length_scales has " + std::to_string(length_scales.size()) + " entries; the inputs have " +
                std::to_string(dims) + " parameters");
  }
  for (Eigen::Index i = 0; i < length_scales.size(); ++i) {
    if (!PositiveFinite(length_scales(i))) {
      return fail("length_scales[" + std::to_string(i) + "] must be positive and finite");
    }
  }
  if (!PositiveFinite(signal_variance)) return fail("signal_variance must be positive and finite");
  if (!PositiveFinite(noise_variance)) return fail("noise_variance must be positive and finite");
  return true;
}

Eigen::VectorXd ToLogParams(const MaternHyper& hyper) {
  const Eigen::Index dims = hyper.length_scales.size();
  Eigen::VectorXd theta(dims + 2);
  theta.head(dims) = hyper.length_scales.array().log().matrix();
  theta(dims) = std::log(hyper.signal_variance);
  theta(dims + 1) = std::log(hyper.noise_variance);
  return theta;
}

MaternHyper FromLogParams(const Eigen::VectorXd& theta) {
  const Eigen::Index dims = theta.size() - 2;
  MaternHyper hyper;
  hyper.length_scales = theta.head(dims).array().exp().matrix();
  hyper.signal_variance = std::exp(theta(dims));
  hyper.noise_variance = std::exp(theta(dims + 1));
  return hyper;
}

double MaternKernel(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b,
                    const MaternHyper& hyper) {
  const double s2 = 5.0 * ((a - b).array() / hyper.length_scales.array()).square().sum();
  return Matern52FromScaledSquare(s2, hyper.signal_variance);
}

Eigen::MatrixXd ScalePoints(const Eigen::MatrixXd& points, const Eigen::VectorXd& length_scales) {
  return points * (kSqrt5 / length_scales.array()).matrix().asDiagonal();
}

Eigen::MatrixXd KernelMatrix(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const MaternHyper& hyper) {
  const Eigen::MatrixXd scaled_b = ScalePoints(b, hyper.length_scales);
  const Eigen::MatrixXd scaled_a = ScalePoints(a, hyper.length_scales);
  // One kernel row over the rows of b per point of a, written as the columns of k^T.
  Eigen::MatrixXd k_transposed(b.rows(), a.rows());
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    MaternRowScaled(scaled_b, scaled_a.row(i).transpose(), hyper.signal_variance, k_transposed.col(i));
  }
  return k_transposed.transpose();
}

void MaternRowScaledRange(const Eigen::MatrixXd& scaled_grid, Eigen::Index begin,
                          const Eigen::Ref<const Eigen::VectorXd>& x_scaled, double signal_variance,
                          Eigen::Ref<Eigen::VectorXd> out) {
  if (detail::MaternRowFast(scaled_grid.data(), scaled_grid.rows(), scaled_grid.cols(), begin, out.size(),
                            x_scaled.data(), signal_variance, out.data()))
    return;
  // Blocks of arms small enough that the running sum of squares stays in L1 across the d passes.
  constexpr Eigen::Index kBlock = 512;
  const Eigen::Index dims = scaled_grid.cols();
  for (Eigen::Index offset = 0; offset < out.size(); offset += kBlock) {
    const Eigen::Index count = std::min(kBlock, out.size() - offset);
    const Eigen::Index first = begin + offset;
    auto s = out.segment(offset, count).array();
    s = (scaled_grid.col(0).segment(first, count).array() - x_scaled(0)).square();
    for (Eigen::Index i = 1; i < dims; ++i) {
      s += (scaled_grid.col(i).segment(first, count).array() - x_scaled(i)).square();
    }
    s = s.sqrt();  // s = sqrt5 r
    s = signal_variance * (1.0 + s + s.square() * (1.0 / 3.0)) * (-s).exp();
  }
}

void MaternRowScaled(const Eigen::MatrixXd& scaled_grid, const Eigen::Ref<const Eigen::VectorXd>& x_scaled,
                     double signal_variance, Eigen::Ref<Eigen::VectorXd> out) {
  MaternRowScaledRange(scaled_grid, 0, x_scaled, signal_variance, out);
}

}  // namespace gaitopt::gp
