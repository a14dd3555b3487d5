// OpenIGTLink server tested with libopenigtlink's own client classes.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <igtlClientSocket.h>
#include <igtlMessageHeader.h>
#include <igtlStatusMessage.h>
#include <igtlTrackingDataMessage.h>
#include <igtlTransformMessage.h>
#include <igtl_util.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "io/igtl/igtl_output.hpp"
#include "io/igtl/igtl_wire.hpp"

namespace headtrack {
namespace {

using namespace std::chrono_literals;

std::unique_ptr<IgtlOutput> start(int max_clients = 8, IgtlOutput::Options o = {}) {
  IgtlOutputConfig c;
  c.bind = "127.0.0.1";
  c.port = 0;
  c.max_clients = max_clients;
  auto out = IgtlOutput::create(c, o);
  EXPECT_TRUE(out.ok()) << (out.ok() ? "" : out.error().message);
  return std::move(out.value());
}

template <typename Pred>
bool wait_for(Pred pred, std::chrono::milliseconds limit = 2000ms) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(2ms);
  }
  return true;
}

igtl::ClientSocket::Pointer connect_client(IgtlOutput& server, uint32_t expect_clients) {
  auto s = igtl::ClientSocket::New();
  EXPECT_EQ(s->ConnectToServer("127.0.0.1", server.port()), 0);
  s->SetReceiveTimeout(2000);
  EXPECT_TRUE(wait_for([&] { return server.counters().clients >= expect_clients; }));
  return s;
}

struct Received {
  std::string type, device;
  igtl::Matrix4x4 m{};
  uint32_t sec = 0, nsec = 0;
  int status_code = -1;
  int tdata_elements = 0;
  std::string tdata_name;
};

// Reads one message; false on timeout or close.
bool receive(igtl::ClientSocket* s, Received& r) {
  auto header = igtl::MessageHeader::New();
  header->InitPack();
  if (s->Receive(header->GetPackPointer(), header->GetPackSize()) != header->GetPackSize()) return false;
  header->Unpack();
  r = Received{};
  r.type = header->GetDeviceType();
  r.device = header->GetDeviceName();
  auto read_body = [&](igtl::MessageBase* msg) {
    msg->SetMessageHeader(header);
    msg->AllocatePack();
    if (msg->GetPackBodySize() > 0 && s->Receive(msg->GetPackBodyPointer(), msg->GetPackBodySize()) != msg->GetPackBodySize())
      return false;
    return (msg->Unpack(1) & igtl::MessageHeader::UNPACK_BODY) != 0 || msg->GetPackBodySize() == 0;
  };
  auto ts = igtl::TimeStamp::New();
  if (r.type == "TRANSFORM") {
    auto t = igtl::TransformMessage::New();
    if (!read_body(t)) return false;
    t->GetMatrix(r.m);
    t->GetTimeStamp(ts);
  } else if (r.type == "STATUS") {
    auto t = igtl::StatusMessage::New();
    if (!read_body(t)) return false;
    r.status_code = t->GetCode();
    t->GetTimeStamp(ts);
  } else if (r.type == "TDATA") {
    auto t = igtl::TrackingDataMessage::New();
    if (!read_body(t)) return false;
    r.tdata_elements = t->GetNumberOfTrackingDataElements();
    if (r.tdata_elements > 0) {
      igtl::TrackingDataElement::Pointer e;
      t->GetTrackingDataElement(0, e);
      r.tdata_name = e->GetName();
      e->GetMatrix(r.m);
    }
    t->GetTimeStamp(ts);
  } else {
    s->Skip(static_cast<int>(header->GetBodySizeToRead()));
    return true;
  }
  ts->GetTimeStamp(&r.sec, &r.nsec);
  return true;
}

PublishedPose pose(int k, PoseStatus status = PoseStatus::ok) {
  PublishedPose p;
  p.sequence = static_cast<uint64_t>(k);
  p.status = status;
  p.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()));
  p.t_mm = Eigen::Vector3d(1.5 * k, -2.25, 0.125 * k);
  p.t_mid_exposure_realtime_ns = 1'700'000'000'123'456'789 + int64_t{k} * 33'333'333;
  return p;
}

void expect_transform(const Received& r, const PublishedPose& p, const char* device = "HeadToTracker") {
  ASSERT_EQ(r.type, "TRANSFORM");
  EXPECT_EQ(r.device, device);
  const Eigen::Matrix3d R = p.q.toRotationMatrix();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(r.m[i][j], R(i, j), 1e-6);
    EXPECT_NEAR(r.m[i][3], p.t_mm[i], 1e-5);
  }
  const int64_t t = int64_t{r.sec} * 1'000'000'000 + r.nsec;
  EXPECT_NEAR(static_cast<double>(t), static_cast<double>(p.t_mid_exposure_realtime_ns), 2.0);
}

TEST(Igtl, TimestampConversionRoundTripsToTheNanosecond) {
  for (int64_t t : {int64_t{0} + 1, int64_t{1'700'000'000'999'999'999}, int64_t{1'700'000'000'000'000'001}}) {
    EXPECT_NEAR(static_cast<double>(igtl_wire::igtl_to_realtime_ns(igtl_wire::realtime_ns_to_igtl(t))),
                static_cast<double>(t), 1.0);
  }
}

TEST(Igtl, ClientReceivesTransformsEqualToThePublishedPoses) {
  auto server = start();
  auto client = connect_client(*server, 1);
  for (int k = 0; k < 5; ++k) server->publish(pose(k));
  for (int k = 0; k < 5; ++k) {
    Received r;
    ASSERT_TRUE(receive(client, r));
    expect_transform(r, pose(k));
  }
  PublishedPose scanner = pose(7);
  scanner.frame = PoseFrame::scanner;
  server->publish(scanner);
  Received r;
  ASSERT_TRUE(receive(client, r));
  expect_transform(r, scanner, "HeadToScanner");
  EXPECT_GE(server->counters().sent, 6u);
}

TEST(Igtl, TwoClientsAtOnceAndExtraClientsAreRefusedPolitely) {
  auto server = start(2);
  auto a = connect_client(*server, 1);
  auto b = connect_client(*server, 2);
  auto c = igtl::ClientSocket::New();
  ASSERT_EQ(c->ConnectToServer("127.0.0.1", server->port()), 0);
  c->SetReceiveTimeout(2000);
  Received refusal;
  ASSERT_TRUE(receive(c, refusal));
  EXPECT_EQ(refusal.type, "STATUS");
  EXPECT_EQ(refusal.status_code, igtl::StatusMessage::STATUS_BUSY);
  EXPECT_TRUE(wait_for([&] { return server->clients_refused() == 1; }));
  for (int k = 0; k < 3; ++k) server->publish(pose(k));
  for (auto* s : {a.GetPointer(), b.GetPointer()}) {
    for (int k = 0; k < 3; ++k) {
      Received r;
      ASSERT_TRUE(receive(s, r));
      expect_transform(r, pose(k));
    }
  }
  EXPECT_EQ(server->counters().clients, 2u);
}

int raw_connect(int port, int rcvbuf = 0) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (rcvbuf > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  return fd;
}

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int64_t median_publish_ns(IgtlOutput& server, int n) {
  std::vector<int64_t> cost;
  cost.reserve(static_cast<size_t>(n));
  const PublishedPose p = pose(3);
  for (int i = 0; i < n; ++i) {
    const int64_t t0 = now_ns();
    server.publish(p);
    cost.push_back(now_ns() - t0);
    if (i % 256 == 255) std::this_thread::sleep_for(200us);  // let the I/O thread drain
  }
  std::sort(cost.begin(), cost.end());
  return cost[cost.size() / 2];
}

TEST(Igtl, StalledClientNeverBlocksPublishAndIsDropped) {
  IgtlOutput::Options o;
  o.client_buffer_bytes = 8 * 1024;
  o.stall_timeout_ns = 200'000'000;
  auto server = start(8, o);
  const int stalled = raw_connect(server->port(), 4096);  // connects, never reads
  ASSERT_TRUE(wait_for([&] { return server->counters().clients == 1; }));
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 10000; ++k) server->publish(pose(k));
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_LT(took, 1s);
  // The tracker keeps publishing; once the kernel buffers are full the backlog stops draining.
  int k = 0;
  EXPECT_TRUE(wait_for([&] {
    for (int i = 0; i < 20; ++i) server->publish(pose(k++));
    return server->slow_clients_dropped() == 1;
  }, 5000ms));
  // The drop is counted just before the client leaves the list: wait for both (it flaked once
  // under a loaded ctest -j2, clients still 1).
  EXPECT_TRUE(wait_for([&] { return server->counters().clients == 0; }));
  EXPECT_GT(server->counters().dropped, 0u);
  ::close(stalled);
}

TEST(Igtl, PublishCostWithZeroAndTwoClients) {
  auto server = start();
  const int64_t zero = median_publish_ns(*server, 5000);
  auto a = connect_client(*server, 1);
  auto b = connect_client(*server, 2);
  std::atomic<bool> stop{false};
  auto drain = [&stop](igtl::ClientSocket* s) {
    std::vector<char> buf(1 << 16);
    s->SetReceiveTimeout(50);
    while (!stop) s->Receive(buf.data(), static_cast<int>(buf.size()), 0);
  };
  std::thread da(drain, a.GetPointer()), db(drain, b.GetPointer());
  const int64_t two = median_publish_ns(*server, 5000);
  stop = true;
  da.join();
  db.join();
  std::printf("igtl publish(): median %lld ns with 0 clients, %lld ns with 2 clients\n",
              static_cast<long long>(zero), static_cast<long long>(two));
  EXPECT_LT(two, 50'000);
}

std::vector<uint8_t> raw_message(const char* type, const std::vector<uint8_t>& body, uint64_t body_size, uint16_t version = 1) {
  std::vector<uint8_t> m(58, 0);
  m[0] = static_cast<uint8_t>(version >> 8);
  m[1] = static_cast<uint8_t>(version);
  std::memcpy(&m[2], type, std::strlen(type));
  std::memcpy(&m[14], "Evil", 4);
  std::vector<uint8_t> b = body;
  uint64_t crc = crc64(b.data(), b.size(), 0);
  for (int i = 0; i < 8; ++i) {
    m[static_cast<size_t>(42 + i)] = static_cast<uint8_t>(body_size >> (56 - 8 * i));
    m[static_cast<size_t>(50 + i)] = static_cast<uint8_t>(crc >> (56 - 8 * i));
  }
  m.insert(m.end(), body.begin(), body.end());
  return m;
}

TEST(Igtl, MalformedMessagesAreCountedAndDoNotCrashTheServer) {
  auto server = start();
  const int evil = raw_connect(server->port());
  ASSERT_TRUE(wait_for([&] { return server->counters().clients == 1; }));
  // STATUS with BODY_SIZE 1 (libopenigtlink 1.11 would read past it), then STT_TDATA too short.
  auto short_status = raw_message("STATUS", {0x01}, 1);
  auto short_stt = raw_message("STT_TDATA", {0, 0}, 2);
  ASSERT_EQ(::send(evil, short_status.data(), short_status.size(), 0), static_cast<ssize_t>(short_status.size()));
  ASSERT_EQ(::send(evil, short_stt.data(), short_stt.size(), 0), static_cast<ssize_t>(short_stt.size()));
  EXPECT_TRUE(wait_for([&] { return server->counters().bad_input == 2; }));
  EXPECT_EQ(server->counters().clients, 1u);  // framing intact: still connected
  // A garbage header cannot be resynchronised: counted and that client dropped.
  std::vector<uint8_t> garbage(58, 0xff);
  ASSERT_EQ(::send(evil, garbage.data(), garbage.size(), 0), 58);
  EXPECT_TRUE(wait_for([&] { return server->counters().bad_input == 3 && server->counters().clients == 0; }));
  ::close(evil);
  // Oversized unknown type: dropped too.
  const int big = raw_connect(server->port());
  ASSERT_TRUE(wait_for([&] { return server->counters().clients == 1; }));
  auto huge = raw_message("IMAGE", {}, uint64_t{1} << 40);
  ASSERT_EQ(::send(big, huge.data(), huge.size(), 0), 58);
  EXPECT_TRUE(wait_for([&] { return server->counters().bad_input == 4 && server->counters().clients == 0; }));
  ::close(big);
  // The server still serves.
  auto client = connect_client(*server, 1);
  server->publish(pose(1));
  Received r;
  ASSERT_TRUE(receive(client, r));
  expect_transform(r, pose(1));
}

TEST(Igtl, WireReaderHandlesOneByteFragmentsAndSkipsUnknownTypes) {
  std::vector<uint8_t> stream = raw_message("GET_IMAGE", {1, 2, 3, 4, 5}, 5);
  std::vector<uint8_t> stt_body(36, 0);
  stt_body[3] = 50;  // resolution 50 ms, big-endian
  auto stt = raw_message("STT_TDATA", stt_body, 36);
  stream.insert(stream.end(), stt.begin(), stt.end());
  auto stp = raw_message("STP_TDATA", {}, 0);
  stream.insert(stream.end(), stp.begin(), stp.end());
  auto bad_crc = raw_message("STT_TDATA", stt_body, 36);
  bad_crc[57] ^= 1;
  stream.insert(stream.end(), bad_crc.begin(), bad_crc.end());
  igtl_wire::Reader reader;
  std::vector<igtl_wire::Message> got;
  for (uint8_t byte : stream) {
    const uint8_t* p = &byte;
    igtl_wire::Message m;
    while (p < &byte + 1) {
      const auto step = reader.next(p, &byte + 1, m);
      ASSERT_NE(step, igtl_wire::Reader::Step::fatal) << reader.problem();
      if (step == igtl_wire::Reader::Step::message) got.push_back(m);
    }
  }
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[0].kind, igtl_wire::Kind::other);
  EXPECT_EQ(got[1].kind, igtl_wire::Kind::start_tdata);
  EXPECT_EQ(got[1].resolution_ms, 50);
  EXPECT_EQ(got[2].kind, igtl_wire::Kind::stop_tdata);
  EXPECT_EQ(got[3].kind, igtl_wire::Kind::bad);
}

void send_message(igtl::ClientSocket* s, igtl::MessageBase* m) {
  m->Pack();
  ASSERT_EQ(s->Send(m->GetPackPointer(), m->GetPackSize()), 1);
}

TEST(Igtl, SttAndStpTdataStartAndStopTrackingData) {
  auto server = start();
  auto client = connect_client(*server, 1);
  auto stt = igtl::StartTrackingDataMessage::New();
  stt->SetDeviceName("Slicer");
  stt->SetResolution(0);
  stt->SetCoordinateName("Tracker");
  send_message(client, stt);
  Received r;
  ASSERT_TRUE(receive(client, r));
  EXPECT_EQ(r.type, "RTS_TDATA");
  server->publish(pose(2));
  ASSERT_TRUE(receive(client, r));
  expect_transform(r, pose(2));
  ASSERT_TRUE(receive(client, r));
  ASSERT_EQ(r.type, "TDATA");
  EXPECT_EQ(r.tdata_elements, 1);
  EXPECT_EQ(r.tdata_name, "HeadToTracker");
  EXPECT_NEAR(r.m[0][3], pose(2).t_mm.x(), 1e-5);

  auto stp = igtl::StopTrackingDataMessage::New();
  stp->SetDeviceName("Slicer");
  send_message(client, stp);
  ASSERT_TRUE(receive(client, r));
  EXPECT_EQ(r.type, "RTS_TDATA");
  server->publish(pose(3));
  server->publish(pose(4));
  for (int k = 3; k <= 4; ++k) {
    ASSERT_TRUE(receive(client, r));
    expect_transform(r, pose(k));  // TRANSFORM only: no TDATA after STP_TDATA
  }

  // Resolution: 100 ms between TDATA messages while poses come every ~10 ms.
  stt->SetResolution(100);
  send_message(client, stt);
  ASSERT_TRUE(receive(client, r));
  EXPECT_EQ(r.type, "RTS_TDATA");
  for (int k = 0; k < 30; ++k) {
    server->publish(pose(k));
    std::this_thread::sleep_for(10ms);
  }
  int transforms = 0, tdata = 0;
  client->SetReceiveTimeout(300);
  while (receive(client, r)) {
    transforms += r.type == "TRANSFORM";
    tdata += r.type == "TDATA";
  }
  EXPECT_EQ(transforms, 30);
  EXPECT_GE(tdata, 2);
  EXPECT_LE(tdata, 5);
}

TEST(Igtl, TrackingLossSendsStatusInsteadOfAStaleTransform) {
  auto server = start();
  auto client = connect_client(*server, 1);
  server->publish(pose(1));
  server->publish(pose(2, PoseStatus::lost));
  server->publish(pose(3, PoseStatus::lost));
  server->publish(pose(4));
  Received r;
  ASSERT_TRUE(receive(client, r));
  expect_transform(r, pose(1));
  ASSERT_TRUE(receive(client, r));
  EXPECT_EQ(r.type, "STATUS");
  EXPECT_EQ(r.device, "HeadToTracker");
  EXPECT_EQ(r.status_code, igtl::StatusMessage::STATUS_NOT_READY);
  ASSERT_TRUE(receive(client, r));  // one STATUS for the whole loss, then OK before the pose
  EXPECT_EQ(r.type, "STATUS");
  EXPECT_EQ(r.status_code, igtl::StatusMessage::STATUS_OK);
  ASSERT_TRUE(receive(client, r));
  expect_transform(r, pose(4));
}

}  // namespace
}  // namespace headtrack
