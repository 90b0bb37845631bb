// The SVG of tests/bench/compare.cc (the paper's Fig. 4): cumulative regret against trial, one mean line
// and one ±1 sd band per method, with axes, ticks and a legend, drawn by plot/ like every gaitopt plot.
#pragma once

#include <string>
#include <vector>

namespace gaitopt::bench {

// One method's cumulative regret, mean and sd over epochs, at trials 1..T.
struct Curve {
  std::string method;
  std::vector<double> mean, sd;
};

// The whole SVG document for `curves` over trials 1..trials, titled `caption` over `subtitle` (plain text).
std::string RegretSvg(const std::vector<Curve>& curves, int trials, const std::string& caption,
                      const std::string& subtitle);

}  // namespace gaitopt::bench
