// Trial results as they arrive on gaitopt/trial_result: the bytes are decoded as a Cyclone reader decodes
// them, and the result is submitted to the scheduler. When the decoded agent id is empty, the result
// takes the identity of a trial just issued (on the IMU-scored study when it says height_source "imu"), so
// that its trace reaches validation, scoring and storage;
// otherwise it stands as sent (a forged or foreign result). Nothing crashes, a result is accepted only
// with a finite cost, and the store keeps answering.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "idl/cdr.h"
#include "idl/messages.h"
#include "tests/fuzz/fuzz_server.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static gaitopt::fuzz::FuzzServer server;
  gaitopt::Result<gaitopt::TrialResult> decoded =
      gaitopt::wire::DecodeSample<gaitopt::TrialResult>(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!decoded.ok()) return 0;
  gaitopt::TrialResult result = std::move(decoded).value();
  if (result.agent_id.empty()) {
    // A result that says it comes from an IMU goes to the IMU-scored study, so it reaches ScoreImuTrial.
    const bool imu = result.outcome.height_source == "imu";
    std::optional<gaitopt::storage::TrialRow> trial = server.IssueTrial(imu);
    if (!trial) return 0;
    result.agent_id = trial->agent_id;
    result.trial_id = static_cast<std::uint64_t>(trial->id);
    result.lease_token = trial->lease_token;
    result.study = server.study(imu);
  }
  const gaitopt::server::ResultDecision decision = server.scheduler().SubmitResult(result, server.Now());
  if (decision.accepted && !decision.duplicate && result.outcome.kind == gaitopt::OutcomeKind::kCompleted) {
    gaitopt::Result<std::optional<gaitopt::storage::TrialRow>> stored =
        server.store()->FindTrial(static_cast<std::int64_t>(result.trial_id));
    if (!stored.ok() || !stored->has_value() || !(*stored)->metrics || !std::isfinite((*stored)->metrics->cost)) {
      std::fprintf(stderr, "an accepted result was not stored with a finite cost\n");
      std::abort();
    }
  }
  (void)server.scheduler().ExpireLeases(server.Now());
  return 0;
}
