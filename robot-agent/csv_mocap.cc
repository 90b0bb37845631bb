#include "robot-agent/csv_mocap.h"
#include "gait/json_text.h"

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>

namespace gaitopt::robot {
namespace {

// A Vicon export of a 600 s trial at 1 kHz with a few markers is about 150 MB.
constexpr std::uintmax_t kMaxMocapExportBytes = 512u << 20;

std::vector<std::string> SplitCells(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    cells.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

bool ParseNumber(const std::string& cell, double* value) {
  if (cell.empty()) return false;
  char* end = nullptr;
  *value = std::strtod(cell.c_str(), &end);
  return end != nullptr && *end == '\0' && std::isfinite(*value);
}

// Quaternion of a helical (rotation-vector) angle, rad.
void HelicalToQuaternion(double rx, double ry, double rz, MocapSample* s) {
  const double angle = std::sqrt(rx * rx + ry * ry + rz * rz);
  if (angle < 1e-12) {
    s->qx = s->qy = s->qz = 0.0;
    s->qw = 1.0;
    return;
  }
  const double k = std::sin(angle / 2.0) / angle;
  s->qx = rx * k;
  s->qy = ry * k;
  s->qz = rz * k;
  s->qw = std::cos(angle / 2.0);
}

Status LineError(int line, const std::string& what) {
  return Status::InvalidArgument("line " + std::to_string(line) + ": " + what);
}

// Column of each header-row name (the last, when a name repeats).
using Columns = std::map<std::string, std::size_t>;

// The scales from the units row to metres and radians.
struct Units {
  double length_scale = 1e-3;
  double angle_scale = std::numbers::pi / 180.0;
};

// An export's lines that are not blank, with their line numbers in the text (from 1).
class ExportLines {
 public:
  explicit ExportLines(const std::string& text) : in_(text) {}

  // Moves to the next line with a non-empty cell, or more than one cell; false at the end of the text.
  bool Next() {
    while (std::getline(in_, line_)) {
      ++number_;
      if (!SplitCells(line_).empty() && !(SplitCells(line_).size() == 1 && SplitCells(line_)[0].empty())) return true;
    }
    return false;
  }
  // The cells of the current line; after Next returned true, there is at least one.
  std::vector<std::string> Cells() const { return SplitCells(line_); }
  // The number of the current line, or of the last line read when Next returned false.
  int number() const { return number_; }

 private:
  std::istringstream in_;
  std::string line_;
  int number_ = 0;
};

// The optional "Objects" title and the frame rate row.
Status ParseFrameRate(ExportLines* lines, double* frame_rate_hz) {
  if (!lines->Next()) return Status::InvalidArgument("empty motion-capture export");
  if (lines->Cells()[0] == "Objects" && !lines->Next()) return LineError(lines->number(), "frame rate missing");
  const std::string cell = lines->Cells()[0];
  if (!ParseNumber(cell, frame_rate_hz) || *frame_rate_hz <= 0.0 || *frame_rate_hz > 10000.0)
    return LineError(lines->number(), "expected the frame rate in Hz, (0, 10000], got \"" + cell + "\"");
  return Status::Ok();
}

// The optional object-name row, then the header row, which must name every column a frame needs.
Result<Columns> ParseHeaderRow(ExportLines* lines) {
  Columns column;
  while (lines->Next()) {
    const std::vector<std::string> cells = lines->Cells();
    if (cells[0] != "Frame") continue;
    for (std::size_t i = 0; i < cells.size(); ++i) column[cells[i]] = i;
    break;
  }
  for (const char* name : {"Frame", "RX", "RY", "RZ", "TX", "TY", "TZ"})
    if (!column.count(name)) return Status::InvalidArgument(std::string("no \"") + name + "\" column in the header row");
  return column;
}

// The units row: mm or m under TX, deg or rad under RX.
Result<Units> ParseUnitsRow(ExportLines* lines, const Columns& column) {
  if (!lines->Next()) return Status::InvalidArgument("units row missing");
  const std::vector<std::string> units = lines->Cells();
  auto unit = [&](const char* name) { return column.at(name) < units.size() ? units[column.at(name)] : std::string(); };
  const int line = lines->number();
  Units scales;
  if (unit("TX") == "m") scales.length_scale = 1.0;
  else if (unit("TX") != "mm") return LineError(line, "TX unit must be mm or m, got \"" + unit("TX") + "\"");
  if (unit("RX") == "rad") scales.angle_scale = 1.0;
  else if (unit("RX") != "deg") return LineError(line, "RX unit must be deg or rad, got \"" + unit("RX") + "\"");
  return scales;
}

// The pose of one frame row, in metres and radians; not valid when the body was not tracked.
Result<MocapSample> ParsePose(const std::vector<std::string>& cells, int line, const Columns& column,
                              const Units& units) {
  MocapSample sample;
  double v[6];
  const char* names[6] = {"RX", "RY", "RZ", "TX", "TY", "TZ"};
  int present = 0;
  for (int i = 0; i < 6; ++i) {
    const std::size_t at = column.at(names[i]);
    if (at < cells.size() && ParseNumber(cells[at], &v[i])) ++present;
    else if (at < cells.size() && !cells[at].empty())
      return LineError(line, std::string(names[i]) + " \"" + cells[at] + "\" is not a number");
  }
  sample.valid = present == 6;  // Vicon leaves the cells of an untracked frame empty
  if (sample.valid) {
    HelicalToQuaternion(v[0] * units.angle_scale, v[1] * units.angle_scale, v[2] * units.angle_scale, &sample);
    sample.x_m = v[3] * units.length_scale;
    sample.y_m = v[4] * units.length_scale;
    sample.z_m = v[5] * units.length_scale;
  }
  return sample;
}

// The frame rows to the end of the export, each stamped from the first frame's number.
Status ParseFrameRows(ExportLines* lines, const Columns& column, const Units& units, MocapRecording* recording) {
  double first_frame = std::nan("");
  while (lines->Next()) {
    const std::vector<std::string> cells = lines->Cells();
    double frame = 0.0;
    if (!ParseNumber(cells[0], &frame))
      return LineError(lines->number(), "frame number \"" + cells[0] + "\" is not a number");
    if (std::isnan(first_frame)) first_frame = frame;
    Result<MocapSample> sample = ParsePose(cells, lines->number(), column, units);
    if (!sample.ok()) return sample.status();
    sample->stamp_unix_s = (frame - first_frame) / recording->frame_rate_hz;
    if (!recording->frames.empty() && sample->stamp_unix_s <= recording->frames.back().stamp_unix_s)
      return LineError(lines->number(), "frame numbers must increase");
    recording->frames.push_back(*sample);
  }
  return Status::Ok();
}

}  // namespace

Result<MocapRecording> ParseViconCsv(const std::string& text) {
  ExportLines lines(text);
  MocapRecording recording;
  if (Status status = ParseFrameRate(&lines, &recording.frame_rate_hz); !status.ok()) return status;
  Result<Columns> column = ParseHeaderRow(&lines);
  if (!column.ok()) return column.status();
  Result<Units> units = ParseUnitsRow(&lines, *column);
  if (!units.ok()) return units.status();
  if (Status status = ParseFrameRows(&lines, *column, *units, &recording); !status.ok()) return status;
  if (recording.frames.empty()) return Status::InvalidArgument("the export holds no frames");
  return recording;
}

Result<MocapRecording> LoadViconCsv(const std::string& path) {
  Result<std::string> text = ReadTextFile(path, "motion-capture export", kMaxMocapExportBytes);
  if (!text.ok()) return text.status();
  Result<MocapRecording> recording = ParseViconCsv(*text);
  if (!recording.ok()) return Status::InvalidArgument(path + ": " + recording.message());
  return recording;
}

CsvReplaySource::CsvReplaySource(MocapRecording recording, std::string path)
    : recording_(std::move(recording)), path_(std::move(path)) {}

void CsvReplaySource::Restart(double now_unix_s) {
  start_unix_s_ = now_unix_s;
  next_ = 0;
}

Result<std::vector<MocapSample>> CsvReplaySource::Poll(double now_unix_s) {
  std::vector<MocapSample> due;
  while (next_ < recording_.frames.size() && start_unix_s_ + recording_.frames[next_].stamp_unix_s <= now_unix_s) {
    MocapSample sample = recording_.frames[next_++];
    sample.stamp_unix_s += start_unix_s_;
    due.push_back(sample);
  }
  return due;
}

std::string CsvReplaySource::Describe() const {
  std::ostringstream out;
  out << "csv replay of " << path_ << " (" << recording_.frames.size() << " frames at " << recording_.frame_rate_hz
      << " Hz)";
  return out.str();
}

}  // namespace gaitopt::robot
