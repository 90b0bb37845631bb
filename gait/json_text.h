// JSON text from outside the process (study files, control messages, config and model files): parsed
// without exceptions, and refused before parsing when it is larger, or its arrays and objects nest deeper,
// than any gaitopt document, so that no input can exhaust the memory or the stack of the code that later
// walks, prints or frees it. ReadTextFile reads such a file with the same kind of bound.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <string_view>

#include "gait/status.h"

namespace gaitopt {

// gaitopt's own documents nest at most 5 deep (a study's initial simplex); 64 leaves room for any other.
inline constexpr int kMaxJsonDepth = 64;
// The largest input document: study files and config files are a few KB, the largest control body (a
// calibration of a 100 000-trial study) about 8 MB. Replies from the server are not inputs and have no limit.
inline constexpr std::size_t kMaxJsonBytes = 16u << 20;

// Ok when text's arrays and objects nest at most max_depth deep (brackets inside strings do not count);
// else InvalidArgument giving the byte offset where it goes deeper.
Status CheckJsonNesting(std::string_view text, int max_depth = kMaxJsonDepth);

// The parsed document, or InvalidArgument "not valid JSON: ..." (with the parser's position), "is N bytes,
// more than ..." or "nested deeper than 64 levels ...". Callers put the source's name in front
// (Status::Prefixed).
Result<nlohmann::json> ParseJsonText(std::string_view text, std::size_t max_bytes = kMaxJsonBytes,
                                     int max_depth = kMaxJsonDepth);

// The whole of the file at path, or "cannot read <what> <path>: <reason>" (IOError) or "<what> <path> is N
// bytes, more than the M-byte limit" (InvalidArgument), checked before it is read.
Result<std::string> ReadTextFile(const std::string& path, const std::string& what, std::uintmax_t max_bytes);

}  // namespace gaitopt
