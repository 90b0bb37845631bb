#include "query/posterior_snapshot.h"

#include <bit>
#include <cstdint>
#include <cstring>

namespace gaitopt::query {
namespace {

constexpr std::string_view kMagic = "gaitopt-posterior-snapshot 3\n";
static_assert(std::endian::native == std::endian::little, "snapshots are stored little-endian");

}  // namespace

std::string EncodeSnapshot(nlohmann::json header, const std::vector<std::pair<std::string, std::vector<double>>>& arrays) {
  nlohmann::json names = nlohmann::json::array();
  for (const auto& [name, values] : arrays) names.push_back(name);
  header["arrays"] = names;
  header["format"] = 3;
  const std::string text = header.dump();
  std::string bytes(kMagic);
  const auto length = static_cast<std::uint64_t>(text.size());
  bytes.append(reinterpret_cast<const char*>(&length), sizeof(length));
  bytes += text;
  for (const auto& [name, values] : arrays)
    bytes.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(double));
  return bytes;
}

Result<nlohmann::json> DecodeSnapshot(std::string_view bytes) {
  const auto unreadable = [](const std::string& why) {
    return Status::Corruption("the stored posterior snapshot is not readable: " + why);
  };
  if (!bytes.empty() && bytes.front() == '{') {  // format 2
    nlohmann::json snapshot = nlohmann::json::parse(bytes, nullptr, false);
    if (snapshot.is_discarded() || !snapshot.is_object()) return unreadable("it is not JSON");
    return snapshot;
  }
  if (bytes.substr(0, kMagic.size()) != kMagic) return unreadable("it has no known format line");
  bytes.remove_prefix(kMagic.size());
  std::uint64_t length = 0;
  if (bytes.size() < sizeof(length)) return unreadable("it ends before its header");
  std::memcpy(&length, bytes.data(), sizeof(length));
  bytes.remove_prefix(sizeof(length));
  if (length > bytes.size()) return unreadable("its header is longer than the snapshot");
  nlohmann::json snapshot = nlohmann::json::parse(bytes.substr(0, length), nullptr, false);
  bytes.remove_prefix(length);
  if (snapshot.is_discarded() || !snapshot.is_object() || !snapshot.contains("arrays") ||
      !snapshot.at("arrays").is_array() || !snapshot.contains("arms") || !snapshot.at("arms").is_number_integer() ||
      snapshot.at("arms").get<std::int64_t>() < 0)
    return unreadable("its header is not the expected JSON");
  const std::size_t arms = snapshot.at("arms").get<std::size_t>();
  const nlohmann::json names = snapshot.at("arrays");
  if (bytes.size() != names.size() * arms * sizeof(double))
    return unreadable("it holds " + std::to_string(bytes.size()) + " bytes of arrays, not " +
                      std::to_string(names.size()) + " x " + std::to_string(arms) + " doubles");
  for (const nlohmann::json& name : names) {
    if (!name.is_string()) return unreadable("an array has no name");
    std::vector<double> values(arms);
    std::memcpy(values.data(), bytes.data(), arms * sizeof(double));
    bytes.remove_prefix(arms * sizeof(double));
    snapshot[name.get<std::string>()] = std::move(values);
  }
  snapshot.erase("arrays");
  return snapshot;
}

}  // namespace gaitopt::query
