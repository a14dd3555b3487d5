// headtrackctl's human rendering of status/stats replies.
#include <gtest/gtest.h>

#include "daemon/ctl/status_format.hpp"

using headtrack::ctl::format_bytes;
using headtrack::ctl::format_stats;
using headtrack::ctl::format_status;

namespace {

const nlohmann::json kFull = nlohmann::json::parse(R"({
  "ok": true, "state": "tracking", "uptime_s": 3725, "fps": 29.84, "tracked_percent": 98.71,
  "latency_ms": {"p50": 12.34, "p99": 24.06}, "frames_in": 111000, "poses_out": 110950,
  "dropped": {"capture": 0, "detect": 50},
  "cameras": [{"name": "cam0", "fps": 30.0, "errors": 0, "state": "ok"},
              {"name": "cam1", "fps": 29.9, "errors": 1}],
  "reference_id": 3, "database_size": 12345,
  "recording": {"active": true, "dir": "/var/lib/headtrack/rec-1", "frames": 1234,
                "dropped": 0, "bytes": 1288490189},
  "last_error": null})");

TEST(StatusFormat, FullStatusIsAlignedAndComplete) {
  const std::string out = format_status(kFull);
  EXPECT_EQ(out,
            "state       tracking\n"
            "uptime      1 h 02 min\n"
            "fps         29.8\n"
            "tracked     98.7 %\n"
            "latency     p50 12.3 ms   p99 24.1 ms\n"
            "frames      in 111000   poses out 110950   dropped 50 (detect 50)\n"
            "cameras     2\n"
            "  cam0      30.0 fps   0 errors   ok\n"
            "  cam1      29.9 fps   1 error\n"
            "reference   3   database 12345 landmarks\n"
            "recording   on   /var/lib/headtrack/rec-1 (1234 frames, 0 dropped, 1.2 GiB)\n"
            "last error  none\n");
}

TEST(StatusFormat, MissingAndMistypedFieldsPrintNa) {
  const auto status = nlohmann::json::parse(
      R"({"ok":true,"state":"starting","fps":"fast","latency_ms":7,"cameras":{},
          "recording":{"active":false},"last_error":"camera cam1 lost at 10:02:03"})");
  const std::string out = format_status(status);
  EXPECT_NE(out.find("state       starting\n"), std::string::npos) << out;
  EXPECT_NE(out.find("fps         n/a\n"), std::string::npos) << out;
  EXPECT_NE(out.find("latency     p50 n/a   p99 n/a\n"), std::string::npos) << out;
  EXPECT_NE(out.find("cameras     n/a\n"), std::string::npos) << out;
  EXPECT_NE(out.find("recording   off\n"), std::string::npos) << out;
  EXPECT_NE(out.find("last error  camera cam1 lost at 10:02:03\n"), std::string::npos) << out;
  EXPECT_NE(format_status(nlohmann::json::array()).find("state       n/a"), std::string::npos);
}

TEST(StatusFormat, StatsAreFlattenedInKeyOrder) {
  const auto stats = nlohmann::json::parse(
      R"({"ok":true,"frames":{"in":10,"out":9},"stages":[{"name":"detect","ms":1.5}]})");
  const std::string out = format_stats(stats);
  EXPECT_EQ(out,
            "frames.in                                10\n"
            "frames.out                               9\n"
            "stages[0].ms                             1.5\n"
            "stages[0].name                           detect\n");
}

TEST(StatusFormat, Bytes) {
  EXPECT_EQ(format_bytes(512), "512 B");
  EXPECT_EQ(format_bytes(1536), "1.5 KiB");
  EXPECT_EQ(format_bytes(3.0 * 1024 * 1024 * 1024 * 1024), "3.0 TiB");
}

}  // namespace
