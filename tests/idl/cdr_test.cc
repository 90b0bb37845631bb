// Tests of one sample as bytes: what EncodeSample writes decodes back to the same message, in either byte
// order, and bytes that are not a valid sample are refused with a reason rather than read past their end.
#include "idl/cdr.h"
#include "idl/messages.h"
#include "idl/ros2_messages.h"

#include <gtest/gtest.h>

#include <string>

namespace gaitopt::wire {
namespace {

TrialResultMsg SomeResult() {
  TrialResultMsg result;
  result.agent_id = "sim-1";
  result.trial_id = 42;
  result.lease_token = 0x1234567890abcdefULL;
  result.study = "qrhex";
  result.outcome.kind = OutcomeKind::kCompleted;
  result.outcome.trace = Trace{100.0, {0.0, 0.01, 0.02}, {0.1, 0.11, 0.12}, {0.0, 0.001, 0.002}, {0.0, 0.0, 0.0}};
  result.outcome.energy_j = 12.5;
  result.outcome.mass_kg = 7.0;
  return result;
}

TEST(CdrSample, TrialResultRoundTrips) {
  const TrialResultMsg sent = SomeResult();
  const std::string bytes = EncodeSample(sent);
  ASSERT_GE(bytes.size(), 4u);
  EXPECT_EQ(bytes.substr(0, 4), std::string("\x00\x01\x00\x00", 4));  // little-endian plain CDR
  Result<TrialResultMsg> got = DecodeSample<TrialResultMsg>(bytes);
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->agent_id, sent.agent_id);
  EXPECT_EQ(got->trial_id, sent.trial_id);
  EXPECT_EQ(got->lease_token, sent.lease_token);
  EXPECT_EQ(got->study, sent.study);
  EXPECT_EQ(got->outcome.trace.t_s, sent.outcome.trace.t_s);
  EXPECT_EQ(got->outcome.trace.z_m, sent.outcome.trace.z_m);
  EXPECT_EQ(got->outcome.energy_j, sent.outcome.energy_j);
}

// A big-endian writer's sample: the same bytes with each value swapped and identifier CDR_BE.
TEST(CdrSample, BigEndianSampleDecodes) {
  const WorkRequestMsg sent{"robot-7", "study-a", 9, AgentKind::kRobot};
  std::string bytes = EncodeSample(sent);
  // agent_id: uint32 length 8 then "robot-7\0"; make it big-endian by hand for this one struct.
  std::string big = std::string("\x00\x00\x00\x00", 4);
  const auto u32 = [](std::uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
  };
  big += u32(8) + std::string("robot-7\0", 8) + u32(8) + std::string("study-a\0", 8);
  big += u32(0) + u32(9) + u32(static_cast<std::uint32_t>(AgentKind::kRobot));  // uint64 9, then the enum
  Result<WorkRequestMsg> got = DecodeSample<WorkRequestMsg>(big);
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->agent_id, "robot-7");
  EXPECT_EQ(got->study, "study-a");
  EXPECT_EQ(got->request_seq, 9u);
  EXPECT_EQ(got->kind, AgentKind::kRobot);
  EXPECT_EQ(DecodeSample<WorkRequestMsg>(bytes)->agent_id, "robot-7");
}

TEST(CdrSample, TruncatedAndForeignBytesAreRefused) {
  const std::string bytes = EncodeSample(SomeResult());
  for (std::size_t cut : {0u, 3u, 4u, 10u}) {
    Result<TrialResultMsg> got = DecodeSample<TrialResultMsg>(bytes.substr(0, cut));
    EXPECT_FALSE(got.ok()) << cut;
  }
  EXPECT_FALSE(DecodeSample<TrialResultMsg>(bytes.substr(0, bytes.size() - 9)).ok());
  EXPECT_EQ(DecodeSample<TrialResultMsg>(std::string("\x00\x02\x00\x00xxxx", 8)).message(),
            "sample has encapsulation identifier 2, not plain CDR or XCDR2");
  // A sequence length far beyond the bytes that follow.
  std::string lying = bytes;
  lying[4] = '\xff';
  lying[5] = '\xff';
  lying[6] = '\xff';
  lying[7] = '\x7f';
  Result<TrialResultMsg> got = DecodeSample<TrialResultMsg>(lying);
  ASSERT_FALSE(got.ok());
  EXPECT_EQ(got.message(), "sample is not a valid gaitopt::wire::TrialResult in CDR");
}

TEST(CdrSample, Ros2PoseStampedRoundTrips) {
  ros2::PoseStamped sent;
  sent.header.frame_id = "world";
  sent.header.stamp = {12, 500};
  sent.pose.position = {1.0, 2.0, 0.3};
  Result<ros2::PoseStamped> got = ros2::DecodeSample<ros2::PoseStamped>(ros2::EncodeSample(sent));
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->header.frame_id, "world");
  EXPECT_EQ(got->header.stamp.sec, 12);
  EXPECT_EQ(got->pose.position.z, 0.3);
}

}  // namespace
}  // namespace gaitopt::wire
