// Study files as a lab (or anyone) writes them: ParseStudy never crashes, and what it accepts is Valid and
// survives the database's round trip (StudyToJson, then ParseStudy, gives the same document).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "study/study.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  gaitopt::Result<gaitopt::StudyConfig> config = gaitopt::ParseStudy(text);
  if (!config.ok()) return 0;
  std::string why;
  if (!config->Valid(&why)) {
    std::fprintf(stderr, "ParseStudy accepted a config that is not Valid: %s\n", why.c_str());
    std::abort();
  }
  const std::string stored = gaitopt::StudyToJson(*config);
  gaitopt::Result<gaitopt::StudyConfig> reread = gaitopt::ParseStudy(stored);
  if (!reread.ok() || gaitopt::StudyToJson(*reread) != stored) {
    std::fprintf(stderr, "the stored form does not parse back: %s\n%s\n", reread.message().c_str(), stored.c_str());
    std::abort();
  }
  return 0;
}
