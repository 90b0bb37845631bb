// Reading the gp tests' golden JSON files (made by the scripts in tests/golden) into Eigen types.
#pragma once

#include <fstream>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace gaitopt::gp::testing {

// The parsed file GAITOPT_GOLDEN_DIR/name, or a null json when it is missing or unreadable.
inline nlohmann::json LoadGolden(const std::string& name) {
  std::ifstream in(std::string(GAITOPT_GOLDEN_DIR) + "/" + name);
  return in ? nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false) : nlohmann::json();
}

inline Eigen::VectorXd Vector(const nlohmann::json& values) {
  Eigen::VectorXd vector(static_cast<Eigen::Index>(values.size()));
  for (std::size_t i = 0; i < values.size(); ++i) vector(static_cast<Eigen::Index>(i)) = values[i].get<double>();
  return vector;
}

// Rows of numbers as a matrix; an empty array gives a 0 x 0 matrix.
inline Eigen::MatrixXd Matrix(const nlohmann::json& rows) {
  if (rows.empty()) return Eigen::MatrixXd();
  Eigen::MatrixXd matrix(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(rows.at(0).size()));
  for (std::size_t i = 0; i < rows.size(); ++i) matrix.row(static_cast<Eigen::Index>(i)) = Vector(rows[i]).transpose();
  return matrix;
}

}  // namespace gaitopt::gp::testing
