// Native datagram codec: every field round-trips; every validation check rejects what it should.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "io/udp/crc32.hpp"
#include "io/udp/datagram.hpp"
#include "io/udp/wire.hpp"
#include "tests/outputs/sample_pose.hpp"

namespace headtrack {
namespace {

using udp::decode_event;
using udp::decode_pose;
using udp::encode_event;
using udp::encode_pose;

void refresh_crc(std::span<uint8_t> d) {
  wire::put_u32(d.data() + d.size() - 4, wire::crc32(d.data(), d.size() - 4));
}

TEST(Crc32, MatchesIeeeCheckValue) {
  const char* check = "123456789";
  EXPECT_EQ(wire::crc32(reinterpret_cast<const uint8_t*>(check), 9), 0xCBF43926u);
  EXPECT_EQ(wire::crc32(nullptr, 0), 0u);
}

TEST(PoseDatagram, RoundTripsEveryField) {
  const PublishedPose p = test::sample_pose();
  const auto d = encode_pose(p);
  ASSERT_EQ(d.size(), 172u);
  auto r = decode_pose(d);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->sequence, p.sequence);
  EXPECT_EQ(r->frame_set, p.frame_set);
  EXPECT_EQ(r->t_mid_exposure_realtime_ns, p.t_mid_exposure_realtime_ns);
  EXPECT_EQ(r->t_mid_exposure_monotonic_ns, p.t_mid_exposure_monotonic_ns);
  EXPECT_EQ(r->t_publish_realtime_ns, p.t_publish_realtime_ns);
  EXPECT_EQ(r->t_publish_monotonic_ns, p.t_publish_monotonic_ns);
  EXPECT_EQ(r->latency_ns(), 20'000'000);
  EXPECT_EQ(r->status, p.status);
  EXPECT_EQ(r->flags, p.flags);
  EXPECT_EQ(r->reference_id, p.reference_id);
  EXPECT_EQ(r->frame, p.frame);
  EXPECT_EQ(r->landmarks, p.landmarks);
  EXPECT_EQ(r->inliers, p.inliers);
  EXPECT_EQ(r->rms_px, p.rms_px);
  EXPECT_EQ(r->covariance_diag, p.covariance_diag);
  EXPECT_EQ(r->q.coeffs(), p.q.coeffs());  // doubles on the wire: bit exact
  EXPECT_EQ(r->t_mm, p.t_mm);
}

TEST(PoseDatagram, LayoutIsLittleEndianAtDocumentedOffsets) {
  const PublishedPose p = test::sample_pose();
  const auto d = encode_pose(p);
  EXPECT_EQ(std::string(d.begin(), d.begin() + 4), "HTPS");
  EXPECT_EQ(d[4], 1);  // version 1, little-endian
  EXPECT_EQ(d[5], 0);
  EXPECT_EQ(d[6], 172);
  EXPECT_EQ(d[8], 0x08);  // sequence 0x0102030405060708, low byte first
  EXPECT_EQ(d[15], 0x01);
  EXPECT_EQ(wire::get_i64(d.data() + 56), 20'000'000);  // latency
  EXPECT_EQ(d[64], 1);                                  // suspect
  EXPECT_EQ(d[65], 1);                                  // scanner frame
  EXPECT_EQ(wire::get_f64(d.data() + 112), p.q.w());
  EXPECT_EQ(wire::get_f64(d.data() + 160), p.t_mm.z());
}

TEST(PoseDatagram, LostPoseKeepsItsStatus) {
  PublishedPose p;  // default: lost, identity
  p.sequence = 7;
  auto r = decode_pose(encode_pose(p));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->status, PoseStatus::lost);
  EXPECT_TRUE(r->q.isApprox(Eigen::Quaterniond::Identity()));
}

TEST(PoseDatagram, RejectsEachBrokenCheckWithItsReason) {
  const auto good = encode_pose(test::sample_pose());
  auto expect_error = [](std::span<const uint8_t> bytes, const std::string& needle) {
    auto r = decode_pose(bytes);
    ASSERT_FALSE(r) << "accepted, expected: " << needle;
    EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
  };
  expect_error(std::span<const uint8_t>(good.data(), 5), "too short");
  expect_error(std::span<const uint8_t>(good.data(), 100), "truncated");
  std::vector<uint8_t> big(good.begin(), good.end());
  big.resize(200);
  expect_error(big, "oversized");

  auto bad = good;
  bad[0] = 'X';
  expect_error(bad, "bad magic");
  bad = good;
  bad[4] = 2;
  refresh_crc(bad);
  expect_error(bad, "unsupported version 2");
  bad = good;
  bad[6] = 171;
  refresh_crc(bad);
  expect_error(bad, "length field 171");
  bad = good;
  bad[100] ^= 0x01;
  expect_error(bad, "CRC mismatch");
  bad = good;
  bad[64] = 3;
  refresh_crc(bad);
  expect_error(bad, "status 3");
  bad = good;
  bad[65] = 9;
  refresh_crc(bad);
  expect_error(bad, "frame 9");
  bad = good;
  wire::put_f64(bad.data() + 112, 0.9);
  refresh_crc(bad);
  expect_error(bad, "quaternion norm");
  bad = good;
  wire::put_f64(bad.data() + 144, std::numeric_limits<double>::quiet_NaN());
  refresh_crc(bad);
  expect_error(bad, "non-finite translation");
}

TEST(EventDatagram, RoundTripsAndTruncatesText) {
  TrackerEvent e;
  e.sequence = 42;
  e.type = EventType::camera_error;
  e.t_realtime_ns = 1765000000000000001ll;
  e.t_monotonic_ns = 5551212;
  e.value = -3;
  e.text = "camera 2: frame timeout";
  const auto d = encode_event(e);
  ASSERT_EQ(d.size(), 116u);
  EXPECT_EQ(udp::classify(d), udp::DatagramKind::event);
  auto r = decode_event(d);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->sequence, 42u);
  EXPECT_EQ(r->type, EventType::camera_error);
  EXPECT_EQ(r->t_realtime_ns, e.t_realtime_ns);
  EXPECT_EQ(r->t_monotonic_ns, e.t_monotonic_ns);
  EXPECT_EQ(r->value, -3);
  EXPECT_EQ(r->text, e.text);

  e.text = std::string(100, 'x');
  auto t = decode_event(encode_event(e));
  ASSERT_TRUE(t);
  EXPECT_EQ(t->text, std::string(64, 'x'));
}

TEST(EventDatagram, RejectsBadInput) {
  TrackerEvent e;
  e.type = EventType::sync_pulse;
  auto d = encode_event(e);
  EXPECT_FALSE(decode_pose(d));  // a decoder never mistakes one type for the other
  EXPECT_FALSE(decode_event(encode_pose(test::sample_pose())));
  auto bad = d;
  wire::put_u16(bad.data() + 18, 65);
  refresh_crc(bad);
  EXPECT_FALSE(decode_event(bad));
  bad = d;
  wire::put_u16(bad.data() + 16, 0);
  refresh_crc(bad);
  EXPECT_FALSE(decode_event(bad));
  bad = d;
  bad[50] ^= 0xFF;
  EXPECT_FALSE(decode_event(bad));
  EXPECT_FALSE(decode_event(std::span<const uint8_t>(d.data(), 115)));
}

TEST(Datagram, ClassifyByMagic) {
  EXPECT_EQ(udp::classify(encode_pose(test::sample_pose())), udp::DatagramKind::pose);
  const uint8_t junk[] = {1, 2, 3, 4, 5};
  EXPECT_EQ(udp::classify(junk), udp::DatagramKind::unknown);
  EXPECT_EQ(udp::classify(std::span<const uint8_t>()), udp::DatagramKind::unknown);
}

}  // namespace
}  // namespace headtrack
