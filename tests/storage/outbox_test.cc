#include "storage/outbox.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

namespace gaitopt::storage {
namespace {

class OutboxTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = (std::filesystem::temp_directory_path() / ("gaitopt-outbox-" + std::to_string(::getpid()) + ".db")).string();
    Remove();
  }
  void TearDown() override { Remove(); }
  void Remove() {
    for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path_ + suffix);
  }
  static OutboxEntry Entry(std::uint64_t trial_id) {
    OutboxEntry entry;
    entry.trial_id = trial_id;
    entry.agent_id = "sim-a";
    entry.study = "bound";
    entry.lease_token = 0x8000000000000001ULL;
    entry.outcome.kind = OutcomeKind::kCompleted;
    entry.outcome.trace = Trace{100.0, {0.0, 0.01}, {0.1, 0.11}, {0.0, 0.002}, {0.0, 0.0}};
    entry.outcome.energy_j = 12.0;
    entry.outcome.energy_source = "joint-mechanical";
    entry.outcome.late_feedback_fraction = 0.0625;
    entry.outcome.mass_kg = 4.225;
    entry.created_unix_ms = static_cast<std::int64_t>(trial_id);
    return entry;
  }
  std::string path_;
};

TEST(OutboxInMemory, PendingUntilAcked) {
  Result<std::unique_ptr<Outbox>> outbox = Outbox::Open(":memory:");
  ASSERT_TRUE(outbox.ok()) << outbox.message();
  OutboxEntry entry;
  entry.trial_id = 3;
  entry.outcome.trace.sample_rate_hz = 100;
  ASSERT_TRUE((*outbox)->Put(entry).ok());
  EXPECT_EQ((*outbox)->Pending()->size(), 1u);
  ASSERT_TRUE((*outbox)->MarkAcked(3, false, "wrong lease token", 10).ok());
  EXPECT_TRUE((*outbox)->Pending()->empty());
  EXPECT_EQ(*(*outbox)->CountAcked(false), 1);
}

TEST_F(OutboxTest, ResultSurvivesReopeningUntilAcknowledged) {
  {
    Result<std::unique_ptr<Outbox>> outbox = Outbox::Open(path_);
    ASSERT_TRUE(outbox.ok()) << outbox.message();
    ASSERT_TRUE((*outbox)->Put(Entry(7)).ok());
    ASSERT_TRUE((*outbox)->Put(Entry(5)).ok());
    ASSERT_TRUE((*outbox)->NoteSent(7).ok());
  }
  Result<std::unique_ptr<Outbox>> reopened = Outbox::Open(path_);
  ASSERT_TRUE(reopened.ok()) << reopened.message();
  Result<std::vector<OutboxEntry>> pending = (*reopened)->Pending();
  ASSERT_TRUE(pending.ok());
  ASSERT_EQ(pending->size(), 2u);
  EXPECT_EQ((*pending)[0].trial_id, 5u);  // oldest first
  EXPECT_EQ((*pending)[1].trial_id, 7u);
  EXPECT_EQ((*pending)[1].sent_count, 1);
  EXPECT_EQ((*pending)[1].lease_token, 0x8000000000000001ULL);
  EXPECT_EQ((*pending)[1].outcome.trace.x_m, (std::vector<double>{0.0, 0.002}));
  EXPECT_EQ((*pending)[1].outcome.energy_j, 12.0);
  EXPECT_EQ((*pending)[1].outcome.energy_source, "joint-mechanical");
  EXPECT_EQ((*pending)[1].outcome.late_feedback_fraction, 0.0625);
  ASSERT_TRUE((*reopened)->MarkAcked(7, true, "", 100).ok());
  EXPECT_EQ((*reopened)->Pending()->size(), 1u);
  EXPECT_EQ(*(*reopened)->CountAcked(true), 1);
}

TEST_F(OutboxTest, AnImuTrialKeepsItsSourcesAccelerationAndOperatorDistance) {
  {
    Result<std::unique_ptr<Outbox>> outbox = Outbox::Open(path_);
    ASSERT_TRUE(outbox.ok()) << outbox.message();
    OutboxEntry entry = Entry(9);
    entry.outcome.trace.z_m.clear();
    entry.outcome.height_source = "imu";
    entry.outcome.imu = ImuTrace{500.0, {0.0, 0.002, 0.004}, {0.5, -0.25, 0.125}};
    entry.outcome.speed_source = "operator";
    entry.outcome.operator_distance_m = 4.5;
    ASSERT_TRUE((*outbox)->Put(entry).ok());
    ASSERT_TRUE((*outbox)->Put(Entry(10)).ok());
  }
  Result<std::unique_ptr<Outbox>> reopened = Outbox::Open(path_);
  ASSERT_TRUE(reopened.ok()) << reopened.message();
  Result<std::vector<OutboxEntry>> pending = (*reopened)->Pending();
  ASSERT_TRUE(pending.ok() && pending->size() == 2u);
  const TrialOutcome& imu = (*pending)[0].outcome;
  EXPECT_EQ(imu.height_source, "imu");
  EXPECT_TRUE(imu.trace.z_m.empty());
  EXPECT_EQ(imu.imu.sample_rate_hz, 500.0);
  EXPECT_EQ(imu.imu.t_s, (std::vector<double>{0.0, 0.002, 0.004}));
  EXPECT_EQ(imu.imu.accel_z_mps2, (std::vector<double>{0.5, -0.25, 0.125}));
  EXPECT_EQ(imu.speed_source, "operator");
  EXPECT_EQ(imu.operator_distance_m, 4.5);
  const TrialOutcome& mocap = (*pending)[1].outcome;
  EXPECT_EQ(mocap.height_source, "mocap");
  EXPECT_EQ(mocap.speed_source, "mocap");
  EXPECT_FALSE(mocap.operator_distance_m.has_value());
  EXPECT_TRUE(mocap.imu.t_s.empty());
}

TEST_F(OutboxTest, PuttingTheSameTrialTwiceKeepsTheFirstCopy) {
  Result<std::unique_ptr<Outbox>> outbox = Outbox::Open(path_);
  ASSERT_TRUE(outbox.ok());
  OutboxEntry first = Entry(9);
  OutboxEntry second = Entry(9);
  second.outcome.reason = "changed";
  ASSERT_TRUE((*outbox)->Put(first).ok());
  ASSERT_TRUE((*outbox)->Put(second).ok());
  Result<std::vector<OutboxEntry>> pending = (*outbox)->Pending();
  ASSERT_EQ(pending->size(), 1u);
  EXPECT_EQ(pending->front().outcome.reason, "");
}

}  // namespace
}  // namespace gaitopt::storage
