#include "gait/json_text.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

namespace gaitopt {

Status CheckJsonNesting(std::string_view text, int max_depth) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character, whatever it is
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth)
        return Status::InvalidArgument("nested deeper than " + std::to_string(max_depth) + " levels (at byte " +
                                       std::to_string(i) + ")");
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return Status::Ok();
}

Result<nlohmann::json> ParseJsonText(std::string_view text, std::size_t max_bytes, int max_depth) {
  if (text.size() > max_bytes)
    return Status::InvalidArgument("is " + std::to_string(text.size()) + " bytes, more than the " +
                                   std::to_string(max_bytes) + "-byte limit of a JSON document");
  if (Status nesting = CheckJsonNesting(text, max_depth); !nesting.ok()) return nesting;
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& error) {
    // "[json.exception.parse_error.101] parse error at line 1, column 3: ..." without the bracketed id.
    std::string what = error.what();
    const std::size_t id_end = what.find("] ");
    if (what.rfind("[json.exception.", 0) == 0 && id_end != std::string::npos) what = what.substr(id_end + 2);
    return Status::InvalidArgument("not valid JSON: " + what);
  }
}

Result<std::string> ReadTextFile(const std::string& path, const std::string& what, std::uintmax_t max_bytes) {
  const std::string name = what + " " + path;
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) return Status::IOError("cannot read " + name + ": it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IOError("cannot read " + name + ": " + std::strerror(errno));
  // A regular file's size is known before reading; a pipe or device is read up to the limit.
  const std::uintmax_t size = std::filesystem::file_size(path, error);
  if (!error && size > max_bytes)
    return Status::InvalidArgument(name + " is " + std::to_string(size) + " bytes, more than the " +
                                   std::to_string(max_bytes) + "-byte limit");
  std::string text;
  char buffer[1 << 16];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    text.append(buffer, static_cast<std::size_t>(in.gcount()));
    if (text.size() > max_bytes)
      return Status::InvalidArgument(name + " is more than the " + std::to_string(max_bytes) + "-byte limit");
  }
  if (in.bad()) return Status::IOError("cannot read " + name + ": " + std::strerror(errno));
  return text;
}

}  // namespace gaitopt
