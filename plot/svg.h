// SVG figures: a title over one or more panels stacked vertically, each with labelled axes, lines,
// markers, shaded spans and vertical marks. One renderer, so the command line and the web view draw the
// same pictures.
//
// The SVG says what it shows, for readers and for tests: each panel is a <g class="panel"> whose data-x-min,
// data-x-max, data-y-min and data-y-max are its axis limits and data-left, data-top, data-width and
// data-height its plotting area in pixels, so any point can be mapped back to data; lines are
// <polyline class="line" data-name="...">, markers <g class="marker" data-series="..."
// transform="translate(px,py)">, spans <rect class="span" data-x0 data-x1>, vertical marks
// <line class="vline" data-x>, cells (heat maps) <rect class="cell" data-x data-y data-value>.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace gaitopt::plot {

struct Line {
  std::string name;  // in the legend
  std::vector<double> x, y;
  std::string color = "#1f77b4";
  bool dashed = false;
  bool step = false;  // a step line (constant until the next x), e.g. a best-so-far curve
};

struct Markers {
  std::string name;
  std::vector<double> x, y;
  std::vector<std::string> labels;  // a tooltip per point (optional)
  std::string color = "#d62728";
  bool cross = false;  // crosses (e.g. failed trials) instead of dots
};

// A shaded band x0 <= x <= x1 over the panel's height, with a label written inside it.
struct Span {
  double x0 = 0.0, x1 = 0.0;
  std::string label;
  std::string color = "#ff7f0e";
};

struct VLine {
  double x = 0.0;
  std::string label;
};

// A filled rectangle centred on (x, y), of width w and height h in data units, coloured by value on
// the panel's colour scale (heat maps).
struct Cell {
  double x = 0.0, y = 0.0, w = 0.0, h = 0.0, value = 0.0;
};

// A band between two curves over the same x (e.g. mean +- 2 sd).
struct Band {
  std::string name;
  std::vector<double> x, low, high;
  std::string color = "#1f77b4";
};

struct Panel {
  std::string x_label, y_label;  // with units, e.g. "time (s)"
  std::vector<Line> lines;
  std::vector<Markers> markers;
  std::vector<Span> spans;
  std::vector<VLine> vlines;
  std::vector<Band> bands;
  std::vector<Cell> cells;
  std::string value_label;  // the colour scale's label when there are cells
  std::optional<double> x_min, x_max, y_min, y_max;  // axis limits; from the data when absent
  std::vector<std::string> x_tick_labels;  // when given, tick i is at x = i and named so (categories)
  std::string note;  // a line of text under the x label
  bool legend = true;  // a legend of the named lines, bands and markers
};

struct Figure {
  std::string title;
  std::string subtitle;
  std::vector<Panel> panels;
  int width = 900;
  int panel_height = 240;
};

// The figure as a standalone SVG document.
std::string RenderSvg(const Figure& figure);

// Tick positions for the closed range [low, high]: about `count` round numbers (1, 2 or 5 times a power
// of ten) inside it.
std::vector<double> NiceTicks(double low, double high, int count = 6);

// A number for a label: up to `digits` significant digits, no trailing zeros.
std::string Number(double value, int digits = 4);

// Text made safe for SVG (&, <, >, ").
std::string Escape(const std::string& text);

}  // namespace gaitopt::plot
