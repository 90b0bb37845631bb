// The SVG renderer and the figures built from control-verb answers: axis transforms that map back to
// the data, round ticks, escaping, failed trials marked, and errors that name what an answer lacks.
#include "plot/plots.h"
#include "plot/svg.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <regex>
#include <string>
#include <vector>

namespace gaitopt::plot {
namespace {

using nlohmann::json;

double Attribute(const std::string& svg, const std::string& name) {
  std::smatch match;
  EXPECT_TRUE(std::regex_search(svg, match, std::regex(name + "=\"([^\"]+)\""))) << name;
  return std::stod(match[1]);
}

TEST(NiceTicks, AreRoundNumbersInsideTheRange) {
  EXPECT_EQ(NiceTicks(0.0, 1.0), (std::vector<double>{0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0}));
  const std::vector<double> ticks = NiceTicks(-7.3, -2.1);
  ASSERT_FALSE(ticks.empty());
  EXPECT_DOUBLE_EQ(ticks.front(), -7.0);
  EXPECT_DOUBLE_EQ(ticks.back(), -3.0);
  EXPECT_TRUE(NiceTicks(1.0, 1.0).empty());
  EXPECT_TRUE(NiceTicks(0.0, NAN).empty());
}

TEST(Svg, TextIsEscapedAndNumbersAreShort) {
  EXPECT_EQ(Escape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
  EXPECT_EQ(Number(0.30000000000000004), "0.3");
  EXPECT_EQ(Number(-12345.678), "-1.235e+04");
  EXPECT_EQ(Number(NAN), "NaN");
}

TEST(Svg, APanelsAttributesMapItsPixelsBackToTheData) {
  Figure figure;
  figure.title = "t <1>";
  Panel panel;
  panel.x_label = "x (s)";
  panel.y_label = "y (m)";
  panel.lines.push_back({"line", {0.0, 1.0, 2.0}, {10.0, -5.0, 2.5}});
  figure.panels.push_back(panel);
  const std::string svg = RenderSvg(figure);
  EXPECT_NE(svg.find("<text class=\"title\""), std::string::npos);
  EXPECT_NE(svg.find("t &lt;1&gt;"), std::string::npos);
  EXPECT_NE(svg.find(">x (s)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">y (m)</text>"), std::string::npos);
  const double x_min = Attribute(svg, "data-x-min"), x_max = Attribute(svg, "data-x-max");
  const double y_min = Attribute(svg, "data-y-min"), y_max = Attribute(svg, "data-y-max");
  const double left = Attribute(svg, "data-left"), top = Attribute(svg, "data-top");
  const double width = Attribute(svg, "data-width"), height = Attribute(svg, "data-height");
  EXPECT_LT(x_min, 0.0);  // padded
  EXPECT_GT(y_max, 10.0);
  std::smatch match;
  ASSERT_TRUE(std::regex_search(svg, match, std::regex("points=\"([^\"]+)\"")));
  std::vector<double> xs, ys;
  const std::string points = match[1];
  const std::regex pair("([-0-9.]+),([-0-9.]+)");
  for (std::sregex_iterator it(points.begin(), points.end(), pair), end; it != end; ++it) {
    xs.push_back(x_min + (std::stod((*it)[1]) - left) / width * (x_max - x_min));
    ys.push_back(y_max - (std::stod((*it)[2]) - top) / height * (y_max - y_min));
  }
  ASSERT_EQ(xs.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(xs[i], figure.panels[0].lines[0].x[i], 1e-3);
    EXPECT_NEAR(ys[i], figure.panels[0].lines[0].y[i], 1e-3);
  }
}

TEST(HistoryFigure, MarksFailedTrialsAlongTheTopWithTheirReason) {
  const json trials = {{"study", "s"},
                       {"trials",
                        {{{"id", 1}, {"seq", 1}, {"state", "completed"}, {"cost", -3.0}},
                         {{"id", 2}, {"seq", 2}, {"state", "failed"}, {"cost", nullptr}, {"reason", "motor fault"}},
                         {{"id", 3}, {"seq", 3}, {"state", "completed"}, {"cost", -5.0}},
                         {{"id", 4}, {"seq", 4}, {"state", "issued"}, {"cost", nullptr}}}}};
  Result<Figure> figure = HistoryFigure(trials);
  ASSERT_TRUE(figure.ok()) << figure.message();
  const Panel& panel = figure->panels.at(0);
  ASSERT_EQ(panel.markers.size(), 2u);
  EXPECT_EQ(panel.markers[0].x, (std::vector<double>{1, 3}));
  EXPECT_EQ(panel.markers[0].y, (std::vector<double>{-3, -5}));
  EXPECT_TRUE(panel.markers[1].cross);
  EXPECT_EQ(panel.markers[1].x, (std::vector<double>{2}));
  EXPECT_GT(panel.markers[1].y[0], -3.0);  // above every cost
  EXPECT_NE(panel.markers[1].labels[0].find("motor fault"), std::string::npos);
  EXPECT_EQ(panel.lines[0].y, (std::vector<double>{-3, -5}));  // best so far
  EXPECT_NE(figure->title.find("study s"), std::string::npos);
  const std::string svg = RenderSvg(*figure);
  EXPECT_NE(svg.find("data-series=\"failed or abandoned\""), std::string::npos);
}

json TraceAnswer(double frequency_hz, double seconds) {
  json t = json::array(), z = json::array(), zero = json::array();
  for (int i = 0; i < static_cast<int>(seconds * 100); ++i) {
    t.push_back(i / 100.0);
    z.push_back(0.1 + 0.01 * std::sin(2 * std::numbers::pi * frequency_hz * i / 100.0));
    zero.push_back(0.0);
  }
  return {{"study", "s"},
          {"parameter_names", {"duty"}},
          {"trial", {{"id", 7}, {"seq", 1}, {"state", "completed"}, {"cost", -1.0}, {"parameters", {{"duty", 0.5}}}}},
          {"gait", {{"frequency_hz", frequency_hz}}},
          {"cost_settings", {{"alpha", 0.5}, {"harmonics", 3}, {"window_hz", 1.0}, {"settle_s", 1.0}}},
          {"trace", {{"sample_rate_hz", 100.0}, {"t_s", t}, {"z_m", z}, {"x_m", zero}, {"y_m", zero}}}};
}

TEST(FftFigure, ShadesEachHarmonicWindowAndScoresIt) {
  Result<Figure> figure = FftFigure(TraceAnswer(3.0, 9.0));
  ASSERT_TRUE(figure.ok()) << figure.message();
  const Panel& panel = figure->panels.at(0);
  ASSERT_EQ(panel.spans.size(), 3u);
  EXPECT_DOUBLE_EQ(panel.spans[1].x0, 5.0);
  EXPECT_DOUBLE_EQ(panel.spans[1].x1, 7.0);
  EXPECT_EQ(panel.spans[0].label.rfind("n=1", 0), 0u);
  // A pure 3 Hz sine: the spectrum's peak is at 3 Hz.
  const Line& line = panel.lines.at(0);
  const auto peak = std::max_element(line.y.begin(), line.y.end()) - line.y.begin();
  EXPECT_NEAR(line.x[static_cast<std::size_t>(peak)], 3.0, 0.2);
}

// The figure plots the spectrum the study scored: with the Hann taper, a sine of 3.05 Hz (between bins of
// a 9 s trace less its settle second) leaks far less into the bins a hertz away than the plain FFT shows.
TEST(FftFigure, PlotsTheSpectrumWithTheStudysTaper) {
  json plain = TraceAnswer(3.05, 9.0), hann = plain;
  hann["cost_settings"]["taper"] = "hann";
  Result<Figure> plain_figure = FftFigure(plain), hann_figure = FftFigure(hann);
  ASSERT_TRUE(plain_figure.ok()) << plain_figure.message();
  ASSERT_TRUE(hann_figure.ok()) << hann_figure.message();
  const auto at = [](const Figure& figure, double hz) {
    const Line& line = figure.panels.at(0).lines.at(0);
    const auto k = std::min_element(line.x.begin(), line.x.end(), [&](double a, double b) { return std::abs(a - hz) < std::abs(b - hz); });
    return line.y[static_cast<std::size_t>(k - line.x.begin())];
  };
  EXPECT_LT(at(*hann_figure, 2.0) / at(*hann_figure, 3.0), 0.1 * at(*plain_figure, 2.0) / at(*plain_figure, 3.0));
  hann["cost_settings"]["taper"] = "hamming";
  EXPECT_NE(FftFigure(hann).message().find("taper must be \"none\" or \"hann\""), std::string::npos);
}

// An IMU trial has no heights: its figures show the vertical acceleration and the spectrum it was scored
// from (the height's, from the acceleration), peaking at the driving frequency.
TEST(FftFigure, AnImuTrialPlotsTheSpectrumOfItsAcceleration) {
  json answer = TraceAnswer(3.0, 9.0);
  answer["trace"]["z_m"] = json::array();
  json t = json::array(), a = json::array();
  const double w = 2 * std::numbers::pi * 3.0;
  for (int i = 0; i < 9 * 500; ++i) {
    t.push_back(i / 500.0);
    a.push_back(-0.01 * w * w * std::sin(w * i / 500.0));
  }
  answer["imu"] = {{"sample_rate_hz", 500.0}, {"t_s", t}, {"accel_z_mps2", a}};
  Result<Figure> figure = FftFigure(answer);
  ASSERT_TRUE(figure.ok()) << figure.message();
  const Line& line = figure->panels.at(0).lines.at(0);
  const auto peak = std::max_element(line.y.begin(), line.y.end()) - line.y.begin();
  EXPECT_NEAR(line.x[static_cast<std::size_t>(peak)], 3.0, 0.2);
  Result<Figure> trace = TraceFigure(answer);
  ASSERT_TRUE(trace.ok()) << trace.message();
  EXPECT_EQ(trace->panels.at(0).y_label, "vertical acceleration, IMU (m/s^2)");
  EXPECT_EQ(trace->panels.at(0).lines.at(0).y.size(), 9u * 500u);
  answer["imu"].erase("accel_z_mps2");
  EXPECT_FALSE(FftFigure(answer).ok());
}

TEST(RegretFigure, PlotsPerTrialAndCumulativeRegret) {
  const json regret = {{"study", "s"},
                       {"reference", {{"kind", "best-mean"}, {"cost", -10.0}}},
                       {"trials",
                        {{{"t", 1}, {"regret", 4.0}, {"cumulative_regret", 4.0}},
                         {{"t", 2}, {"regret", 1.0}, {"cumulative_regret", 5.0}}}}};
  Result<Figure> figure = RegretFigure(regret);
  ASSERT_TRUE(figure.ok()) << figure.message();
  ASSERT_EQ(figure->panels.size(), 2u);
  EXPECT_EQ(figure->panels[0].lines[0].y, (std::vector<double>{4, 1}));
  EXPECT_EQ(figure->panels[1].lines[0].y, (std::vector<double>{4, 5}));
  EXPECT_NE(figure->subtitle.find("C* = -10"), std::string::npos);
}

// A 3 x 2 grid over a and b whose best-mean arm is (a=1, b=0).
json Posterior() {
  json arms = json::array();
  int index = 0;
  for (double a : {0.0, 1.0, 2.0})
    for (double b : {0.0, 1.0})
      arms.push_back({{"arm", index++}, {"parameters", {{"a", a}, {"b", b}}}, {"mean_cost", a + 10 * b},
                      {"sd_reward", 0.5}, {"observations", a == 1.0 ? 1 : 0}});
  return {{"study", "s"}, {"trial_count", 3}, {"parameters", {"a", "b"}}, {"arms", arms},
          {"best_mean", {{"arm", 2}, {"parameters", {{"a", 1.0}, {"b", 0.0}}}}}};
}

TEST(PosteriorFigure, SlicesThroughTheBestArmAndMapsTwoParameters) {
  Result<Figure> figure = PosteriorFigure(Posterior());
  ASSERT_TRUE(figure.ok()) << figure.message();
  ASSERT_EQ(figure->panels.size(), 3u);
  // Along a with b held at 0: costs 0, 1, 2, band +-1.
  EXPECT_EQ(figure->panels[0].lines[0].x, (std::vector<double>{0, 1, 2}));
  EXPECT_EQ(figure->panels[0].lines[0].y, (std::vector<double>{0, 1, 2}));
  EXPECT_EQ(figure->panels[0].bands[0].high, (std::vector<double>{1, 2, 3}));
  // Along b with a held at 1: costs 1, 11.
  EXPECT_EQ(figure->panels[1].lines[0].y, (std::vector<double>{1, 11}));
  EXPECT_EQ(figure->panels[2].cells.size(), 6u);
  EXPECT_EQ(PosteriorFigure(Posterior(), "a", "c").message(), "the study has no parameter 'c'");
  EXPECT_EQ(PosteriorFigure(Posterior(), "a", "a").message(), "the heat map needs two different parameters, not a twice");
  const std::string svg = RenderSvg(*figure);
  EXPECT_NE(svg.find("class=\"cell\""), std::string::npos);
  EXPECT_NE(svg.find("class=\"band\""), std::string::npos);
}

TEST(ParallelFigure, PutsEachTrialOnItsAxesScaledToTheSpace) {
  const json study = {{"study", {{"config", {{"space", {{{"name", "a"}, {"lower", 0.0}, {"upper", 2.0}},
                                                         {{"name", "b"}, {"lower", -1.0}, {"upper", 1.0}}}}}}}}};
  const json trials = {{"study", "s"},
                       {"trials",
                        {{{"id", 1}, {"cost", -5.0}, {"parameters", {{"a", 1.0}, {"b", 1.0}}}},
                         {{"id", 2}, {"cost", -1.0}, {"parameters", {{"a", 2.0}, {"b", -1.0}}}},
                         {{"id", 3}, {"cost", nullptr}, {"parameters", {{"a", 0.0}, {"b", 0.0}}}}}}};
  Result<Figure> figure = ParallelFigure(trials, study);
  ASSERT_TRUE(figure.ok()) << figure.message();
  const Panel& panel = figure->panels.at(0);
  ASSERT_EQ(panel.lines.size(), 2u);  // the trial without a cost is left out
  EXPECT_EQ(panel.lines[0].y, (std::vector<double>{0.5, 1.0, 0.0}));  // cost -5 is the lowest
  EXPECT_EQ(panel.lines[1].y, (std::vector<double>{1.0, 0.0, 1.0}));
  EXPECT_EQ(panel.x_tick_labels, (std::vector<std::string>{"a", "b", "cost"}));
  EXPECT_EQ(ParallelFigure(trials, json::object()).message(), "the study holds no space");
}

TEST(Figures, NameWhatAnAnswerLacks) {
  EXPECT_EQ(TraceFigure(json{{"study", "s"}}).message(), "the answer holds no trace");
  EXPECT_NE(FftFigure(TraceAnswer(3.0, 1.1)).message().find("trial 7 (#1) of study s: trace too short"),
            std::string::npos);
  json no_gait = TraceAnswer(3.0, 9.0);
  no_gait.erase("gait");
  EXPECT_EQ(FftFigure(no_gait).message(), "the gait has no number frequency_hz");
  EXPECT_EQ(HistoryFigure(json::object()).message(), "the answer holds no trials");
}

}  // namespace
}  // namespace gaitopt::plot
