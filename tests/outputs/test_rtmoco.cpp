// RTMOCO: packet layout in both byte orders, the status map, and the scanner->tracker receiver
// (size checks, edge-triggered reference reset, table location).
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "io/rtmoco/rtmoco_output.hpp"
#include "tests/outputs/sample_pose.hpp"
#include "tests/outputs/udp_test_socket.hpp"

namespace headtrack {
namespace {

using rtmoco::ByteOrder;

class FakeControl final : public TrackerControl {
 public:
  void request_reference_reset(const std::string& reason) override {
    std::lock_guard lock(m_);
    reasons_.push_back(reason);
    cv_.notify_all();
  }
  size_t count() {
    std::lock_guard lock(m_);
    return reasons_.size();
  }
  std::string last() {
    std::lock_guard lock(m_);
    return reasons_.empty() ? "" : reasons_.back();
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<std::string> reasons_;
};

// Waits until the receive thread has seen `packets` valid packets and `bad` bad ones.
bool wait_for(const RtmocoOutput& out, uint64_t packets, uint64_t bad) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (std::chrono::steady_clock::now() < until) {
    if (out.scanner_state().packets >= packets && out.counters().bad_input >= bad) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // test-side wait only
  }
  return false;
}

TEST(RtmocoPacket, StatusMapFollowsTheDocumentedTable) {
  PublishedPose p = test::sample_pose();
  p.status = PoseStatus::ok;
  p.flags = 0;
  p.frame = PoseFrame::scanner;
  EXPECT_EQ(rtmoco::status_bits(p), 0u);
  p.status = PoseStatus::lost;
  EXPECT_EQ(rtmoco::status_bits(p), rtmoco::kMarkerNotFound);
  p.status = PoseStatus::suspect;
  p.flags = kFlagHighVelocity | kFlagIllConditioned | kFlagInsufficientPoints | kFlagCameraMissing;
  EXPECT_EQ(rtmoco::status_bits(p), rtmoco::kHighVelocity | rtmoco::kIllCond | rtmoco::kInsufficientPoints);
  p.flags = 0;
  p.reference_id = 0;
  p.frame = PoseFrame::tracker;
  EXPECT_EQ(rtmoco::status_bits(p), rtmoco::kReferencePosNotSet | rtmoco::kSystemUncalibrated);
  EXPECT_EQ(rtmoco::kSystemUncalibrated, 1u << 12);
  EXPECT_EQ(rtmoco::kReferencePosNotSet, 1u << 11);
}

TEST(RtmocoPacket, TrackerPacketInBothByteOrders) {
  PublishedPose p = test::sample_pose();
  p.status = PoseStatus::lost;
  const auto packet = rtmoco::make_tracker_packet(p, 2);
  const Eigen::Matrix3d R = p.q.toRotationMatrix();
  for (ByteOrder order : {ByteOrder::little, ByteOrder::big}) {
    const auto bytes = rtmoco::encode_tracker_packet(packet, order);
    ASSERT_EQ(bytes.size(), 60u);
    auto d = rtmoco::decode_tracker_packet(bytes, order);
    ASSERT_TRUE(d) << d.error().message;
    EXPECT_EQ(d->packet_type, 2);
    EXPECT_EQ(d->status, rtmoco::status_bits(p));
    EXPECT_EQ(d->seq_type, 0);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(d->R_row_major[static_cast<size_t>(3 * r + c)], R(r, c), 1e-7);  // row-major
    EXPECT_FLOAT_EQ(d->t_mm[0], 1.25f);
    EXPECT_FLOAT_EQ(d->t_mm[2], 3.125f);
  }
  // Byte-level: float 2.0 = 0x40000000, first in big-endian, last in little-endian.
  const auto be = rtmoco::encode_tracker_packet(packet, ByteOrder::big);
  const auto le = rtmoco::encode_tracker_packet(packet, ByteOrder::little);
  EXPECT_EQ(be[0], 0x40);
  EXPECT_EQ(le[3], 0x40);
  EXPECT_EQ(le[0], 0x00);
  EXPECT_FALSE(rtmoco::decode_tracker_packet(std::span<const uint8_t>(le.data(), 59), ByteOrder::little));
}

TEST(RtmocoPacket, ScannerPacketSizeChecked) {
  rtmoco::ScannerPacket s;
  s.frame = 17;
  s.slice = -3;
  s.table_location = 123456;
  s.initial_position = 1;
  s.reserved[5] = 9;
  for (ByteOrder order : {ByteOrder::little, ByteOrder::big}) {
    const auto bytes = rtmoco::encode_scanner_packet(s, order);
    auto d = rtmoco::decode_scanner_packet(bytes, order);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->frame, 17);
    EXPECT_EQ(d->slice, -3);
    EXPECT_EQ(d->table_location, 123456);
    EXPECT_EQ(d->initial_position, 1);
    EXPECT_EQ(d->reserved[5], 9);
    EXPECT_FALSE(rtmoco::decode_scanner_packet(std::span<const uint8_t>(bytes.data(), 39), order));
  }
  EXPECT_EQ(rtmoco::encode_scanner_packet(s, ByteOrder::big)[3], 17);
  EXPECT_FALSE(rtmoco::parse_byte_order("native"));
}

class RtmocoOutputTest : public ::testing::TestWithParam<ByteOrder> {};

TEST_P(RtmocoOutputTest, SendsPosesAndResetsOnlyOnRisingEdge) {
  const ByteOrder order = GetParam();
  test::UdpTestSocket scanner;
  ASSERT_TRUE(scanner.ok());
  FakeControl control;
  RtmocoOutputConfig c;
  c.destination = scanner.address();
  c.listen_port = test::free_udp_port();
  c.byte_order = order == ByteOrder::big ? "big" : "little";
  auto out = RtmocoOutput::create(c, &control);
  ASSERT_TRUE(out) << out.error().message;

  const PublishedPose p = test::sample_pose();
  (*out)->publish(p);
  auto bytes = scanner.receive();
  ASSERT_TRUE(bytes);
  ASSERT_EQ(bytes->size(), 60u);
  auto d = rtmoco::decode_tracker_packet(*bytes, order);
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_FLOAT_EQ(d->t_mm[1], -2.5f);
  EXPECT_EQ((*out)->counters().sent, 1u);

  auto send = [&](int32_t initial, int32_t table) {
    rtmoco::ScannerPacket s;
    s.frame = table;
    s.table_location = table;
    s.initial_position = initial;
    const auto b = rtmoco::encode_scanner_packet(s, order);
    ASSERT_TRUE(scanner.send_to((*out)->listen_port(), b.data(), b.size()));
  };
  send(0, 100);
  send(1, 101);  // rising edge: one reset
  send(1, 102);  // held: no reset
  send(1, 103);
  send(0, 104);
  send(1, 105);  // second rising edge
  ASSERT_TRUE(wait_for(**out, 6, 0));
  EXPECT_EQ(control.count(), 2u);
  EXPECT_NE(control.last().find("set initial position"), std::string::npos);
  const auto st = (*out)->scanner_state();
  EXPECT_EQ(st.resets_requested, 2u);
  ASSERT_TRUE(st.last);
  EXPECT_EQ(st.last->table_location, 105);

  // Wrong sizes are counted and ignored, never acted on.
  const uint8_t junk[41] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1};
  ASSERT_TRUE(scanner.send_to((*out)->listen_port(), junk, 39));
  ASSERT_TRUE(scanner.send_to((*out)->listen_port(), junk, 41));
  ASSERT_TRUE(scanner.send_to((*out)->listen_port(), junk, 1));
  ASSERT_TRUE(wait_for(**out, 6, 3));
  EXPECT_EQ((*out)->counters().bad_input, 3u);
  EXPECT_EQ(control.count(), 2u);
  EXPECT_EQ((*out)->scanner_state().last->table_location, 105);
}

INSTANTIATE_TEST_SUITE_P(ByteOrders, RtmocoOutputTest,
                         ::testing::Values(ByteOrder::little, ByteOrder::big));

TEST(RtmocoOutput, ConfigurationErrors) {
  RtmocoOutputConfig c;
  c.byte_order = "middle";
  EXPECT_FALSE(make_rtmoco_output(c, nullptr));
  c = {};
  c.destination = "scanner";
  auto r = make_rtmoco_output(c, nullptr);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("rtmoco.destination"), std::string::npos);
  c = {};
  c.listen_port = 4951;
  auto n = make_rtmoco_output(c, nullptr);  // listening without anything to reset
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find("rtmoco.listen_port"), std::string::npos);
  c = {};
  auto ok = make_rtmoco_output(c, nullptr);  // send-only needs no control
  EXPECT_TRUE(ok);
}

}  // namespace
}  // namespace headtrack
