// The regret SVG (see regret_svg.h), drawn by the plotting module every gaitopt plot uses.
#include "tests/bench/regret_svg.h"

#include "plot/svg.h"

namespace gaitopt::bench {

std::string RegretSvg(const std::vector<Curve>& curves, int trials, const std::string& caption,
                      const std::string& subtitle) {
  static constexpr const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  plot::Panel panel;
  panel.x_label = "trial";
  panel.y_label = "cumulative regret (cost units)";
  panel.x_min = 1.0;
  panel.x_max = static_cast<double>(trials);
  for (std::size_t i = 0; i < curves.size(); ++i) {
    const Curve& curve = curves[i];
    const std::string colour = kColours[i % std::size(kColours)];
    plot::Line mean{curve.method, {}, {}, colour};
    plot::Band band{"", {}, {}, {}, colour};  // its line names it in the legend
    for (std::size_t t = 0; t < curve.mean.size(); ++t) {
      const double trial = static_cast<double>(t + 1);
      mean.x.push_back(trial);
      mean.y.push_back(curve.mean[t]);
      band.x.push_back(trial);
      band.low.push_back(curve.mean[t] - curve.sd[t]);
      band.high.push_back(curve.mean[t] + curve.sd[t]);
    }
    panel.lines.push_back(std::move(mean));
    panel.bands.push_back(std::move(band));
  }
  plot::Figure figure;
  figure.title = caption;
  figure.subtitle = subtitle;
  figure.panel_height = 440;
  figure.panels.push_back(std::move(panel));
  return plot::RenderSvg(figure);
}

}  // namespace gaitopt::bench
