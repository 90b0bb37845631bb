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

}  // namespace gaitopt::plot
