// gaitopt's plots, built from the JSON answers of the control verbs (query/queries.h), so that the
// command line (over DDS or --db) and the web view draw the same figures from the same documents.
// Each fails with a message naming what is missing when the answer lacks what the plot needs.
#pragma once

#include <nlohmann/json.hpp>

#include "gait/status.h"
#include "plot/svg.h"

namespace gaitopt::plot {

// z(t), x(t) and y(t) of one trial with its settle time marked; from the answer of "trace".
Result<Figure> TraceFigure(const nlohmann::json& trace);
// The height spectrum |Z| of the settled samples with each harmonic window of eq. 2 shaded and its
// max/mean written on it (the paper's Figs. 3 and 5); `compare`, when given, overlays a second trial.
Result<Figure> FftFigure(const nlohmann::json& trace, const nlohmann::json* compare = nullptr);
// Cost per trial in issue order, the best so far, and failed or abandoned trials marked; from "trials".
Result<Figure> HistoryFigure(const nlohmann::json& trials);
// Per-trial and cumulative regret against the answer's reference cost; from "regret".
Result<Figure> RegretFigure(const nlohmann::json& regret);
// A ucl study's posterior mean cost with a +-2 sd band along each parameter through the best-mean arm
// (the others held there), and a heat map of the mean cost over parameters x_name and y_name (the first
// two when empty) through the same arm; from "posterior" with every arm.
Result<Figure> PosteriorFigure(const nlohmann::json& posterior, const std::string& x_name = "",
                               const std::string& y_name = "");
// Parallel coordinates of the completed trials: one line per trial across its parameters (each axis from
// its lowest to its highest value in the space) and its cost, coloured by cost; from "trials" and the
// study's "study.show" (for the space).
Result<Figure> ParallelFigure(const nlohmann::json& trials, const nlohmann::json& study);

}  // namespace gaitopt::plot
