#include "plot/svg.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <tuple>

namespace gaitopt::plot {
namespace {

constexpr int kLeft = 84;
constexpr int kRight = 28;
constexpr int kColourBar = 90;  // extra right margin of a panel with a colour scale
constexpr int kTitleHeight = 44;
constexpr int kSubtitleHeight = 18;
constexpr int kBelowAxis = 52;  // tick labels and the x label
constexpr int kNoteHeight = 16;

// Pixel coordinates with three decimals: finer than any screen, and compact.
std::string Px(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3f", value);
  return buffer;
}

// A full-precision number for data-* attributes.
std::string Exact(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

struct Range {
  double low = std::numeric_limits<double>::infinity();
  double high = -std::numeric_limits<double>::infinity();
  void Add(double value) {
    if (!std::isfinite(value)) return;
    low = std::min(low, value);
    high = std::max(high, value);
  }
  bool Empty() const { return !(low <= high); }
};

// The limits of one axis: given ones win; otherwise the data's, padded by `pad` of the span; a single
// value gets a unit-wide (or 10 %) range around it.
std::pair<double, double> Limits(Range range, std::optional<double> low, std::optional<double> high, double pad) {
  if (range.Empty()) range = {0.0, 1.0};
  if (range.low == range.high) {
    const double half = range.low == 0.0 ? 0.5 : std::abs(range.low) * 0.1;
    range = {range.low - half, range.high + half};
  }
  const double margin = (range.high - range.low) * pad;
  return {low ? *low : range.low - margin, high ? *high : range.high + margin};
}

// Viridis, sampled at nine points and interpolated: perceptually even, and readable in grey.
std::string Colour(double fraction) {
  static constexpr std::array<std::array<double, 3>, 9> kViridis = {{{68, 1, 84},
                                                                      {71, 44, 122},
                                                                      {59, 81, 139},
                                                                      {44, 113, 142},
                                                                      {33, 144, 141},
                                                                      {39, 173, 129},
                                                                      {92, 200, 99},
                                                                      {170, 220, 50},
                                                                      {253, 231, 37}}};
  const double at = std::clamp(fraction, 0.0, 1.0) * (kViridis.size() - 1);
  const auto i = std::min<std::size_t>(static_cast<std::size_t>(at), kViridis.size() - 2);
  const double w = at - static_cast<double>(i);
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "#%02x%02x%02x",
                static_cast<int>(std::lround(kViridis[i][0] * (1 - w) + kViridis[i + 1][0] * w)),
                static_cast<int>(std::lround(kViridis[i][1] * (1 - w) + kViridis[i + 1][1] * w)),
                static_cast<int>(std::lround(kViridis[i][2] * (1 - w) + kViridis[i + 1][2] * w)));
  return buffer;
}

class PanelWriter {
 public:
  PanelWriter(const Panel& panel, int index, double left, double top, double width, double height)
      : panel_(panel), index_(index), left_(left), top_(top), width_(width), height_(height) {
    Range xs, ys;
    for (const Line& line : panel.lines) {
      for (double x : line.x) xs.Add(x);
      for (double y : line.y) ys.Add(y);
    }
    for (const Markers& markers : panel.markers) {
      for (double x : markers.x) xs.Add(x);
      for (double y : markers.y) ys.Add(y);
    }
    for (const Band& band : panel.bands) {
      for (double x : band.x) xs.Add(x);
      for (double y : band.low) ys.Add(y);
      for (double y : band.high) ys.Add(y);
    }
    for (const Span& span : panel.spans) {
      xs.Add(span.x0);
      xs.Add(span.x1);
    }
    for (const VLine& vline : panel.vlines) xs.Add(vline.x);
    for (const Cell& cell : panel.cells) {
      xs.Add(cell.x - cell.w / 2);
      xs.Add(cell.x + cell.w / 2);
      ys.Add(cell.y - cell.h / 2);
      ys.Add(cell.y + cell.h / 2);
      values_.Add(cell.value);
    }
    const bool fitted = !panel.cells.empty();  // a heat map fills its area exactly
    if (!panel.x_tick_labels.empty()) {
      xs.Add(0.0);
      xs.Add(static_cast<double>(panel.x_tick_labels.size() - 1));
    }
    std::tie(x_min_, x_max_) = Limits(xs, panel.x_min, panel.x_max, fitted ? 0.0 : 0.02);
    std::tie(y_min_, y_max_) = Limits(ys, panel.y_min, panel.y_max, fitted ? 0.0 : 0.05);
  }

  double X(double x) const { return left_ + (x - x_min_) / (x_max_ - x_min_) * width_; }
  double Y(double y) const { return top_ + (y_max_ - y) / (y_max_ - y_min_) * height_; }

  void Write(std::ostringstream& out) const {
    out << "<g class=\"panel\" data-index=\"" << index_ << "\" data-x-min=\"" << Exact(x_min_) << "\" data-x-max=\""
        << Exact(x_max_) << "\" data-y-min=\"" << Exact(y_min_) << "\" data-y-max=\"" << Exact(y_max_)
        << "\" data-left=\"" << Exact(left_) << "\" data-top=\"" << Exact(top_) << "\" data-width=\"" << Exact(width_)
        << "\" data-height=\"" << Exact(height_) << "\">\n";
    out << "<clipPath id=\"clip" << index_ << "\"><rect x=\"" << Px(left_) << "\" y=\"" << Px(top_) << "\" width=\""
        << Px(width_) << "\" height=\"" << Px(height_) << "\"/></clipPath>\n";
    out << "<rect class=\"frame\" x=\"" << Px(left_) << "\" y=\"" << Px(top_) << "\" width=\"" << Px(width_)
        << "\" height=\"" << Px(height_) << "\" fill=\"#fff\" stroke=\"#444\"/>\n";
    WriteCells(out);
    WriteGridAndTicks(out);
    out << "<g clip-path=\"url(#clip" << index_ << ")\">\n";
    WriteSpans(out);
    WriteBands(out);
    WriteVLines(out);
    WriteLines(out);
    WriteMarkers(out);
    out << "</g>\n";
    WriteLabels(out);
    if (panel_.legend) WriteLegend(out);
    out << "</g>\n";
  }

 private:
  void WriteGridAndTicks(std::ostringstream& out) const {
    const double bottom = top_ + height_;
    std::vector<std::pair<double, std::string>> x_ticks;
    if (!panel_.x_tick_labels.empty()) {
      for (std::size_t i = 0; i < panel_.x_tick_labels.size(); ++i)
        x_ticks.emplace_back(static_cast<double>(i), panel_.x_tick_labels[i]);
    } else {
      for (double x : NiceTicks(x_min_, x_max_)) x_ticks.emplace_back(x, Number(x));
    }
    for (const auto& [x, label] : x_ticks) {
      out << "<line class=\"grid\" x1=\"" << Px(X(x)) << "\" y1=\"" << Px(top_) << "\" x2=\"" << Px(X(x)) << "\" y2=\""
          << Px(bottom) << "\" stroke=\"#e6e6e6\"/>\n";
      out << "<text class=\"x-tick\" x=\"" << Px(X(x)) << "\" y=\"" << Px(bottom + 16)
          << "\" text-anchor=\"middle\" font-size=\"11\">" << Escape(label) << "</text>\n";
    }
    for (double y : NiceTicks(y_min_, y_max_)) {
      out << "<line class=\"grid\" x1=\"" << Px(left_) << "\" y1=\"" << Px(Y(y)) << "\" x2=\"" << Px(left_ + width_)
          << "\" y2=\"" << Px(Y(y)) << "\" stroke=\"#e6e6e6\"/>\n";
      out << "<text class=\"y-tick\" x=\"" << Px(left_ - 6) << "\" y=\"" << Px(Y(y) + 4)
          << "\" text-anchor=\"end\" font-size=\"11\">" << Escape(Number(y)) << "</text>\n";
    }
  }

  void WriteLabels(std::ostringstream& out) const {
    const double bottom = top_ + height_;
    out << "<text class=\"x-label\" x=\"" << Px(left_ + width_ / 2) << "\" y=\"" << Px(bottom + 36)
        << "\" text-anchor=\"middle\" font-size=\"13\">" << Escape(panel_.x_label) << "</text>\n";
    const double middle = top_ + height_ / 2;
    out << "<text class=\"y-label\" x=\"" << Px(left_ - 58) << "\" y=\"" << Px(middle)
        << "\" text-anchor=\"middle\" font-size=\"13\" transform=\"rotate(-90 " << Px(left_ - 58) << " " << Px(middle)
        << ")\">" << Escape(panel_.y_label) << "</text>\n";
    if (!panel_.note.empty())
      out << "<text class=\"note\" x=\"" << Px(left_) << "\" y=\"" << Px(bottom + 50) << "\" font-size=\"11\" fill=\"#555\">"
          << Escape(panel_.note) << "</text>\n";
  }

  void WriteSpans(std::ostringstream& out) const {
    for (const Span& span : panel_.spans) {
      const double x0 = X(span.x0), x1 = X(span.x1);
      out << "<rect class=\"span\" data-x0=\"" << Exact(span.x0) << "\" data-x1=\"" << Exact(span.x1) << "\" x=\""
          << Px(x0) << "\" y=\"" << Px(top_) << "\" width=\"" << Px(x1 - x0) << "\" height=\"" << Px(height_)
          << "\" fill=\"" << span.color << "\" fill-opacity=\"0.15\"/>\n";
      if (!span.label.empty()) {
        // Written upwards along the band, so narrow windows side by side stay readable.
        const double cx = (x0 + x1) / 2, cy = top_ + 6;
        out << "<text class=\"span-label\" x=\"" << Px(cx) << "\" y=\"" << Px(cy)
            << "\" font-size=\"10\" text-anchor=\"end\" transform=\"rotate(-90 " << Px(cx) << " " << Px(cy)
            << ")\" dy=\"3\">" << Escape(span.label) << "</text>\n";
      }
    }
  }

  void WriteBands(std::ostringstream& out) const {
    for (const Band& band : panel_.bands) {
      out << "<polygon class=\"band\" data-name=\"" << Escape(band.name) << "\" fill=\"" << band.color
          << "\" fill-opacity=\"0.2\" stroke=\"none\" points=\"";
      for (std::size_t i = 0; i < band.x.size(); ++i) out << Px(X(band.x[i])) << "," << Px(Y(band.high[i])) << " ";
      for (std::size_t i = band.x.size(); i-- > 0;) out << Px(X(band.x[i])) << "," << Px(Y(band.low[i])) << " ";
      out << "\"/>\n";
    }
  }

  void WriteVLines(std::ostringstream& out) const {
    for (const VLine& vline : panel_.vlines) {
      out << "<line class=\"vline\" data-x=\"" << Exact(vline.x) << "\" x1=\"" << Px(X(vline.x)) << "\" y1=\""
          << Px(top_) << "\" x2=\"" << Px(X(vline.x)) << "\" y2=\"" << Px(top_ + height_)
          << "\" stroke=\"#555\" stroke-dasharray=\"4 3\"/>\n";
      if (!vline.label.empty())
        out << "<text class=\"vline-label\" x=\"" << Px(X(vline.x) + 4) << "\" y=\"" << Px(top_ + height_ - 6)
            << "\" font-size=\"11\" fill=\"#555\">" << Escape(vline.label) << "</text>\n";
    }
  }

  void WriteLines(std::ostringstream& out) const {
    for (const Line& line : panel_.lines) {
      out << "<polyline class=\"line\" data-name=\"" << Escape(line.name) << "\" data-step=\"" << (line.step ? 1 : 0)
          << "\" fill=\"none\" stroke=\"" << line.color << "\" stroke-width=\"1.4\""
          << (line.dashed ? " stroke-dasharray=\"6 3\"" : "") << " points=\"";
      for (std::size_t i = 0; i < line.x.size() && i < line.y.size(); ++i) {
        if (!std::isfinite(line.x[i]) || !std::isfinite(line.y[i])) continue;
        if (line.step && i > 0) out << Px(X(line.x[i])) << "," << Px(Y(line.y[i - 1])) << " ";
        out << Px(X(line.x[i])) << "," << Px(Y(line.y[i])) << " ";
      }
      out << "\"/>\n";
    }
  }

  void WriteMarkers(std::ostringstream& out) const {
    for (const Markers& markers : panel_.markers) {
      for (std::size_t i = 0; i < markers.x.size() && i < markers.y.size(); ++i) {
        if (!std::isfinite(markers.x[i]) || !std::isfinite(markers.y[i])) continue;
        out << "<g class=\"marker\" data-series=\"" << Escape(markers.name) << "\" data-x=\"" << Exact(markers.x[i])
            << "\" data-y=\"" << Exact(markers.y[i]) << "\" transform=\"translate(" << Px(X(markers.x[i])) << ","
            << Px(Y(markers.y[i])) << ")\">";
        if (markers.cross)
          out << "<path d=\"M-4,-4L4,4M-4,4L4,-4\" stroke=\"" << markers.color << "\" stroke-width=\"2\"/>";
        else
          out << "<circle r=\"3.2\" fill=\"" << markers.color << "\"/>";
        if (i < markers.labels.size()) out << "<title>" << Escape(markers.labels[i]) << "</title>";
        out << "</g>\n";
      }
    }
  }

  void WriteCells(std::ostringstream& out) const {
    if (panel_.cells.empty()) return;
    const double low = values_.low, high = values_.high;
    const double span = high > low ? high - low : 1.0;
    for (const Cell& cell : panel_.cells) {
      const double x0 = X(cell.x - cell.w / 2), x1 = X(cell.x + cell.w / 2);
      const double y0 = Y(cell.y + cell.h / 2), y1 = Y(cell.y - cell.h / 2);
      out << "<rect class=\"cell\" data-x=\"" << Exact(cell.x) << "\" data-y=\"" << Exact(cell.y) << "\" data-value=\""
          << Exact(cell.value) << "\" x=\"" << Px(x0) << "\" y=\"" << Px(y0) << "\" width=\"" << Px(x1 - x0)
          << "\" height=\"" << Px(y1 - y0) << "\" fill=\"" << Colour((cell.value - low) / span) << "\"><title>"
          << Escape(Number(cell.value)) << "</title></rect>\n";
    }
    // The colour scale, right of the panel.
    const double bar_left = left_ + width_ + 18;
    constexpr int kSteps = 32;
    for (int i = 0; i < kSteps; ++i) {
      const double y = top_ + height_ * (1.0 - static_cast<double>(i + 1) / kSteps);
      out << "<rect class=\"colour-scale\" x=\"" << Px(bar_left) << "\" y=\"" << Px(y) << "\" width=\"14\" height=\""
          << Px(height_ / kSteps + 0.5) << "\" fill=\"" << Colour((i + 0.5) / kSteps) << "\"/>\n";
    }
    out << "<text class=\"colour-max\" x=\"" << Px(bar_left + 18) << "\" y=\"" << Px(top_ + 10)
        << "\" font-size=\"11\">" << Escape(Number(high)) << "</text>\n";
    out << "<text class=\"colour-min\" x=\"" << Px(bar_left + 18) << "\" y=\"" << Px(top_ + height_)
        << "\" font-size=\"11\">" << Escape(Number(low)) << "</text>\n";
    const double middle = top_ + height_ / 2;
    out << "<text class=\"colour-label\" x=\"" << Px(bar_left + 56) << "\" y=\"" << Px(middle)
        << "\" font-size=\"12\" text-anchor=\"middle\" transform=\"rotate(-90 " << Px(bar_left + 56) << " "
        << Px(middle) << ")\">" << Escape(panel_.value_label) << "</text>\n";
  }

  void WriteLegend(std::ostringstream& out) const {
    std::vector<std::pair<std::string, std::string>> entries;  // name, colour
    for (const Line& line : panel_.lines)
      if (!line.name.empty()) entries.emplace_back(line.name, line.color);
    for (const Band& band : panel_.bands)
      if (!band.name.empty()) entries.emplace_back(band.name, band.color);
    for (const Markers& markers : panel_.markers)
      if (!markers.name.empty()) entries.emplace_back(markers.name, markers.color);
    if (entries.empty()) return;
    std::size_t longest = 0;
    for (const auto& entry : entries) longest = std::max(longest, entry.first.size());
    const double box_width = 30 + 6.5 * static_cast<double>(longest);
    const double x = left_ + width_ - box_width - 6, y = top_ + 6;
    out << "<g class=\"legend\"><rect x=\"" << Px(x) << "\" y=\"" << Px(y) << "\" width=\"" << Px(box_width)
        << "\" height=\"" << 16 * entries.size() + 6 << "\" fill=\"#fff\" fill-opacity=\"0.85\" stroke=\"#ccc\"/>\n";
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const double row = y + 14 + 16 * static_cast<double>(i);
      out << "<rect x=\"" << Px(x + 6) << "\" y=\"" << Px(row - 8) << "\" width=\"14\" height=\"8\" fill=\""
          << entries[i].second << "\"/><text class=\"legend-entry\" x=\"" << Px(x + 24) << "\" y=\"" << Px(row)
          << "\" font-size=\"11\">" << Escape(entries[i].first) << "</text>\n";
    }
    out << "</g>\n";
  }

  const Panel& panel_;
  int index_;
  double left_, top_, width_, height_;
  double x_min_ = 0, x_max_ = 1, y_min_ = 0, y_max_ = 1;
  Range values_;
};

}  // namespace

std::vector<double> NiceTicks(double low, double high, int count) {
  std::vector<double> ticks;
  if (!std::isfinite(low) || !std::isfinite(high) || !(high > low) || count < 1) return ticks;
  const double raw = (high - low) / count;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  double step = power;
  for (double factor : {1.0, 2.0, 5.0, 10.0})
    if (factor * power >= raw) {
      step = factor * power;
      break;
    }
  for (double tick = std::ceil(low / step) * step; tick <= high + step * 1e-9; tick += step)
    ticks.push_back(std::abs(tick) < step * 1e-9 ? 0.0 : tick);
  return ticks;
}

std::string Number(double value, int digits) {
  if (!std::isfinite(value)) return std::isnan(value) ? "NaN" : (value > 0 ? "inf" : "-inf");
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, value);
  return buffer;
}

std::string Escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string RenderSvg(const Figure& figure) {
  const double header = kTitleHeight + (figure.subtitle.empty() ? 0 : kSubtitleHeight);
  std::vector<double> tops;
  double height = header;
  for (const Panel& panel : figure.panels) {
    tops.push_back(height);
    height += figure.panel_height + (panel.note.empty() ? 0 : kNoteHeight);
  }
  height += 8;
  std::ostringstream out;
  out << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"gaitopt-plot\" width=\"" << figure.width
      << "\" height=\"" << static_cast<int>(height) << "\" viewBox=\"0 0 " << figure.width << " "
      << static_cast<int>(height) << "\" font-family=\"sans-serif\">\n";
  out << "<title>" << Escape(figure.title) << "</title>\n";
  out << "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>\n";
  out << "<text class=\"title\" x=\"" << figure.width / 2 << "\" y=\"28\" text-anchor=\"middle\" font-size=\"16\" "
      << "font-weight=\"bold\">" << Escape(figure.title) << "</text>\n";
  if (!figure.subtitle.empty())
    out << "<text class=\"subtitle\" x=\"" << figure.width / 2 << "\" y=\"" << kTitleHeight + 4
        << "\" text-anchor=\"middle\" font-size=\"12\" fill=\"#444\">" << Escape(figure.subtitle) << "</text>\n";
  for (std::size_t i = 0; i < figure.panels.size(); ++i) {
    const Panel& panel = figure.panels[i];
    const double right = kRight + (panel.cells.empty() ? 0 : kColourBar);
    const double width = figure.width - kLeft - right;
    const double plot_height = figure.panel_height - kBelowAxis;
    PanelWriter(panel, static_cast<int>(i), kLeft, tops[i] + 6, width, plot_height).Write(out);
  }
  out << "</svg>\n";
  return out.str();
}

}  // namespace gaitopt::plot
