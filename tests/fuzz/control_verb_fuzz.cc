// Control requests as any participant on the domain can send them: the first byte picks a verb (or, past
// the list, the verb is the text up to the first newline), the rest is the body. AnswerControl never
// crashes, and the server's database stays readable after every request.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "server/control_verbs.h"
#include "tests/fuzz/fuzz_server.h"

namespace {

// New verbs go at the end: a seed's first byte keeps naming the verb it was written for.
const char* const kVerbs[] = {"study.create", "study.list", "study.show", "trials",  "best", "posterior",
                              "regret",       "agents",     "events",     "study.calibration.add", "ping",
                              "study.enqueue", "study.tell", "trace", "trial", "study.stop", "study.resume",
                              "study.extend", "study.clone", "study.archive"};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static gaitopt::fuzz::FuzzServer server;
  if (size == 0) return 0;
  std::string verb, body;
  const std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] < std::size(kVerbs)) {
    verb = kVerbs[data[0]];
    body = rest;
  } else {
    const std::size_t newline = rest.find('\n');
    verb = rest.substr(0, newline);
    body = newline == std::string::npos ? "" : rest.substr(newline + 1);
  }
  gaitopt::Result<nlohmann::json> answer =
      gaitopt::server::AnswerControl(&server.scheduler(), server.store(), verb, body, server.Now());
  if (answer.ok()) (void)answer->dump();  // a reply is always printable JSON
  if (!gaitopt::server::AnswerControl(&server.scheduler(), server.store(), "study.list", "", server.Now()).ok()) {
    std::fprintf(stderr, "the database stopped answering after %s\n", verb.c_str());
    std::abort();
  }
  return 0;
}
