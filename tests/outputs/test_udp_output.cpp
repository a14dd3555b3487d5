// UdpPoseOutput over real sockets: datagrams checked by the document-only receiver, multicast on
// loopback, destinations that do not exist, configuration errors, and the cost of a send.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <net/if.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <iostream>
#include <vector>

#include "io/udp/udp_output.hpp"
#include "tests/outputs/doc_receiver.hpp"
#include "tests/outputs/sample_pose.hpp"
#include "tests/outputs/udp_test_socket.hpp"

namespace headtrack {
namespace {

std::unique_ptr<PoseOutput> make_output(std::vector<std::string> destinations, bool events = true) {
  UdpOutputConfig c;
  c.destinations = std::move(destinations);
  c.events = events;
  auto out = make_udp_output(c);
  EXPECT_TRUE(out) << out.error().message;
  return out ? std::move(*out) : nullptr;
}

void expect_agrees(const doc_receiver::Pose& d, const PublishedPose& p) {
  EXPECT_EQ(d.sequence, p.sequence);
  EXPECT_EQ(d.frame_set, p.frame_set);
  EXPECT_EQ(d.t_mid_rt, p.t_mid_exposure_realtime_ns);
  EXPECT_EQ(d.t_mid_mono, p.t_mid_exposure_monotonic_ns);
  EXPECT_EQ(d.t_pub_rt, p.t_publish_realtime_ns);
  EXPECT_EQ(d.t_pub_mono, p.t_publish_monotonic_ns);
  EXPECT_EQ(d.latency, p.latency_ns());
  EXPECT_EQ(d.status, static_cast<uint8_t>(p.status));
  EXPECT_EQ(d.frame, static_cast<uint8_t>(p.frame));
  EXPECT_EQ(d.flags, p.flags);
  EXPECT_EQ(d.reference_id, p.reference_id);
  EXPECT_EQ(d.landmarks, p.landmarks);
  EXPECT_EQ(d.inliers, p.inliers);
  EXPECT_EQ(d.rms_px, p.rms_px);
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(d.cov[i], p.covariance_diag[i]);
  EXPECT_EQ(d.qw, p.q.w());
  EXPECT_EQ(d.qx, p.q.x());
  EXPECT_EQ(d.qy, p.q.y());
  EXPECT_EQ(d.qz, p.q.z());
  EXPECT_EQ(d.tx, p.t_mm.x());
  EXPECT_EQ(d.ty, p.t_mm.y());
  EXPECT_EQ(d.tz, p.t_mm.z());
}

TEST(UdpOutput, DocumentReceiverAgreesOverLoopbackToEveryDestination) {
  test::UdpTestSocket a, b;
  ASSERT_TRUE(a.ok() && b.ok());
  auto out = make_output({a.address(), b.address()});
  ASSERT_TRUE(out);
  EXPECT_EQ(out->name(), "udp");
  for (uint64_t s = 0; s < 5; ++s) {
    PublishedPose p = test::sample_pose(s);
    p.status = static_cast<PoseStatus>(s % 3);
    out->publish(p);
    for (auto* sock : {&a, &b}) {
      auto bytes = sock->receive();
      ASSERT_TRUE(bytes) << "no datagram for sequence " << s;
      auto d = doc_receiver::parse_pose(*bytes);
      ASSERT_TRUE(d) << "document receiver rejected the datagram";
      expect_agrees(*d, p);
    }
  }
  TrackerEvent e;
  e.sequence = 3;
  e.type = EventType::reference_reset;
  e.value = 2;
  e.t_realtime_ns = 11;
  e.t_monotonic_ns = 22;
  e.text = "operator";
  out->publish_event(e);
  auto bytes = a.receive();
  ASSERT_TRUE(bytes);
  auto d = doc_receiver::parse_event(*bytes);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->sequence, 3u);
  EXPECT_EQ(d->type, 4);
  EXPECT_EQ(d->value, 2);
  EXPECT_EQ(d->t_rt, 11);
  EXPECT_EQ(d->t_mono, 22);
  EXPECT_EQ(d->text, "operator");
  const auto c = out->counters();
  EXPECT_EQ(c.sent, 12u);
  EXPECT_EQ(c.clients, 2u);
  EXPECT_EQ(c.errors, 0u);
}

TEST(UdpOutput, EventsCanBeDisabled) {
  test::UdpTestSocket a;
  auto out = make_output({a.address()}, /*events=*/false);
  ASSERT_TRUE(out);
  out->publish_event(TrackerEvent{});
  out->publish(test::sample_pose());
  auto bytes = a.receive();
  ASSERT_TRUE(bytes);
  EXPECT_TRUE(doc_receiver::parse_pose(*bytes)) << "the first datagram must be the pose";
}

TEST(UdpOutput, BadDestinationsNameTheKeyAndIndex) {
  UdpOutputConfig c;
  c.destinations = {"127.0.0.1:27500", "foo:99999"};
  auto r = make_udp_output(c);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "udp.destinations[1]: 'foo:99999': port out of range");
  for (const char* bad : {"127.0.0.1", "127.0.0.1:", ":80", "127.0.0.1:0", "127.0.0.1:x1",
                          "[::1]:80", "no-such-host.invalid:80"}) {
    c.destinations = {bad};
    auto e = make_udp_output(c);
    ASSERT_FALSE(e) << bad;
    EXPECT_NE(e.error().message.find("udp.destinations[0]: '"), std::string::npos) << e.error().message;
  }
  c.destinations = {};
  EXPECT_FALSE(make_udp_output(c));
  c.destinations = {"239.1.2.3:5000"};
  c.multicast_interface = "no-such-if0";
  auto m = make_udp_output(c);
  ASSERT_FALSE(m);
  EXPECT_NE(m.error().message.find("udp.multicast_interface"), std::string::npos);
}

TEST(UdpOutput, UnreachableDestinationsNeverBlock) {
  // A closed local port (ICMP port unreachable) and a TEST-NET-1 address (RFC 5737) that
  // routes nowhere: publish must return at once, every attempt accounted for.
  const uint16_t closed = test::free_udp_port();
  auto out = make_output({"127.0.0.1:" + std::to_string(closed), "192.0.2.1:9"});
  ASSERT_TRUE(out);
  const int n = 2000;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) out->publish(test::sample_pose(static_cast<uint64_t>(i)));
  const auto dt = std::chrono::steady_clock::now() - t0;
  EXPECT_LT(std::chrono::duration<double>(dt).count(), 2.0);
  const auto c = out->counters();
  EXPECT_EQ(c.sent + c.dropped + c.errors, static_cast<uint64_t>(2 * n));
}

TEST(UdpOutput, MulticastOnLoopback) {
  const char* group = "239.255.77.1";
  // Probe with plain sockets first: containers and CI hosts often have no multicast route.
  test::UdpTestSocket rx("0.0.0.0");
  ASSERT_TRUE(rx.ok());
  ip_mreqn m{};
  inet_pton(AF_INET, group, &m.imr_multiaddr);
  if (::setsockopt(rx.fd(), IPPROTO_IP, IP_ADD_MEMBERSHIP, &m, sizeof m) != 0)
    GTEST_SKIP() << "cannot join " << group << " (" << std::strerror(errno)
                 << "): this host has no multicast route";
  UdpOutputConfig c;
  c.destinations = {std::string(group) + ":" + std::to_string(rx.port())};
  c.multicast_loop = true;
  c.multicast_ttl = 0;  // never leaves the host
  auto out = make_udp_output(c);
  ASSERT_TRUE(out) << out.error().message;
  const PublishedPose p = test::sample_pose(99);
  (*out)->publish(p);
  if ((*out)->counters().errors != 0)
    GTEST_SKIP() << "multicast send failed (" << (*out)->counters().last_error
                 << "): this host has no multicast route";
  auto bytes = rx.receive(1000);
  if (!bytes) GTEST_SKIP() << "multicast loopback not delivered on this host (no multicast-capable route)";
  auto d = doc_receiver::parse_pose(*bytes);
  ASSERT_TRUE(d);
  expect_agrees(*d, p);
}

TEST(UdpOutput, EncodeAndSendCostPerDatagram) {
  test::UdpTestSocket rx;
  auto out = make_output({rx.address()});
  ASSERT_TRUE(out);
  std::vector<double> us;
  const int n = 5000;
  us.reserve(n);
  PublishedPose p = test::sample_pose();
  for (int i = 0; i < n; ++i) {
    p.sequence = static_cast<uint64_t>(i);
    const auto t0 = std::chrono::steady_clock::now();
    out->publish(p);
    us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  std::nth_element(us.begin(), us.begin() + n / 2, us.end());
  const double median = us[n / 2];
  std::cout << "encode+send median " << median << " us per datagram (" << n << " sends to 127.0.0.1)\n";
  RecordProperty("encode_send_median_us", std::to_string(median));
  EXPECT_LT(median, 1000.0);  // a frame period is >= 10 ms; anything near 1 ms is a bug
}

}  // namespace
}  // namespace headtrack
