// Every message type a gaitopt program reads off the network: the first byte picks the type (gaitopt's
// eight, then ROS 2's three), the rest is one serialised sample. Decoding never crashes or reads past the
// bytes, and whatever decodes re-encodes to bytes that decode to the same encoding again.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "idl/cdr.h"
#include "idl/messages.h"
#include "idl/ros2_messages.h"

namespace {

template <typename Msg, typename Decode, typename Encode>
void Check(std::string_view bytes, Decode decode, Encode encode) {
  gaitopt::Result<Msg> decoded = decode(bytes);
  if (!decoded.ok()) return;
  const std::string once = encode(*decoded);
  gaitopt::Result<Msg> again = decode(once);
  if (!again.ok() || encode(*again) != once) {
    std::fprintf(stderr, "a decoded sample does not survive re-encoding\n");
    std::abort();
  }
}

template <typename Msg>
void Gaitopt(std::string_view bytes) {
  Check<Msg>(bytes, gaitopt::wire::DecodeSample<Msg>, gaitopt::wire::EncodeSample<Msg>);
}

template <typename Msg>
void Ros2(std::string_view bytes) {
  Check<Msg>(bytes, gaitopt::wire::ros2::DecodeSample<Msg>, gaitopt::wire::ros2::EncodeSample<Msg>);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  namespace wire = gaitopt::wire;
  switch (data[0] % 11) {
    case 0: Gaitopt<wire::AgentStatusMsg>(bytes); break;
    case 1: Gaitopt<wire::ServerPresenceMsg>(bytes); break;
    case 2: Gaitopt<wire::WorkRequestMsg>(bytes); break;
    case 3: Gaitopt<wire::TrialAssignmentMsg>(bytes); break;
    case 4: Gaitopt<wire::TrialResultMsg>(bytes); break;
    case 5: Gaitopt<wire::ResultAckMsg>(bytes); break;
    case 6: Gaitopt<wire::ControlRequestMsg>(bytes); break;
    case 7: Gaitopt<wire::ControlReplyMsg>(bytes); break;
    case 8: Ros2<wire::ros2::Float64MultiArray>(bytes); break;
    case 9: Ros2<wire::ros2::JointState>(bytes); break;
    case 10: Ros2<wire::ros2::PoseStamped>(bytes); break;
  }
  return 0;
}
