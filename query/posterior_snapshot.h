// The bytes of a ucl study's stored posterior snapshot (the posteriors table's snapshot column), written
// by the server after every result and read by `gaitopt posterior` and `best`.
//
// Format 3, binary: the line "gaitopt-posterior-snapshot 3\n", the header's length as 8 bytes little-endian,
// the header (JSON: the small fields, and "arrays": the names of the per-arm arrays, in order), then
// each array as `arms` little-endian IEEE doubles. Writing it is a copy of the arrays, where the JSON of
// format 2 printed every arm's numbers in decimal (tens of MB per result at 10^6 arms). A snapshot that
// starts with '{' is format 2 JSON, as earlier versions stored it, and is read as it is.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "gait/status.h"

namespace gaitopt::query {

// The snapshot of `header` with each named array of doubles (all of the same length).
std::string EncodeSnapshot(nlohmann::json header, const std::vector<std::pair<std::string, std::vector<double>>>& arrays);

// The snapshot as one JSON object: the header's fields and each array as a JSON array of numbers. Fails,
// as Corruption, on bytes that are neither format.
Result<nlohmann::json> DecodeSnapshot(std::string_view bytes);

}  // namespace gaitopt::query
