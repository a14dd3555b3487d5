// Static checks of the shipped systemd/udev files: the traps of REFERENCE §6 stay closed.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace {

const std::string kSource = HEADTRACK_SOURCE_DIR;

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// section -> key -> every value assigned (comments and blank lines skipped).
using Unit = std::map<std::string, std::multimap<std::string, std::string>>;

Unit parse_unit(const std::string& path) {
  Unit unit;
  std::string section;
  for (const auto& line : lines_of(path)) {
    if (line.empty() || line[0] == '#' || line[0] == ';') continue;
    if (line.front() == '[') {
      section = line.substr(1, line.find(']') - 1);
      continue;
    }
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    unit[section].emplace(line.substr(0, eq), line.substr(eq + 1));
  }
  return unit;
}

std::vector<std::string> values(const Unit& unit, const std::string& section, const std::string& key) {
  std::vector<std::string> out;
  auto s = unit.find(section);
  if (s == unit.end()) return out;
  auto [b, e] = s->second.equal_range(key);
  for (auto it = b; it != e; ++it) out.push_back(it->second);
  return out;
}

std::string one(const Unit& unit, const std::string& section, const std::string& key) {
  auto v = values(unit, section, key);
  return v.size() == 1 ? v[0] : "<" + std::to_string(v.size()) + " values>";
}

TEST(UdevRules, NoWorldAccessAndBothDeviceKinds) {
  const auto lines = lines_of(kSource + "/systemd/60-headtrack.rules");
  ASSERT_FALSE(lines.empty());
  const std::regex mode(R"(MODE\s*[:]?=\s*"([0-7]{3,4})\")");
  int modes = 0;
  bool u3v = false;
  bool gpio = false;
  for (const auto& line : lines) {
    if (line.empty() || line[0] == '#') continue;
    for (std::sregex_iterator it(line.begin(), line.end(), mode), end; it != end; ++it) {
      const std::string digits = (*it)[1];
      const int others = digits.back() - '0';
      EXPECT_EQ(others & 2, 0) << "world-writable: " << line;
      EXPECT_EQ(others, 0) << "world-accessible: " << line;
      ++modes;
    }
    EXPECT_EQ(line.find("uaccess"), std::string::npos) << "desktop-session access: " << line;
    if (line.find("*:ef05??:*") != std::string::npos && line.find("MODE=") != std::string::npos) u3v = true;
    if (line.find("gpiochip*") != std::string::npos && line.find("MODE=") != std::string::npos) gpio = true;
  }
  EXPECT_GE(modes, 2);
  EXPECT_TRUE(u3v) << "USB3 Vision (interface class EF/05) rule missing";
  EXPECT_TRUE(gpio) << "gpiochip rule missing";
}

class UnitFile : public ::testing::Test {
 protected:
  void SetUp() override {
    unit_ = parse_unit(HEADTRACK_UNIT_FILE);
    ASSERT_TRUE(unit_.count("Service")) << "no [Service] in " << HEADTRACK_UNIT_FILE;
  }
  Unit unit_;
};

TEST_F(UnitFile, NotifyWatchdogRestart) {
  EXPECT_EQ(one(unit_, "Service", "Type"), "notify");
  EXPECT_EQ(one(unit_, "Service", "WatchdogSec"), "10s");
  EXPECT_EQ(one(unit_, "Service", "Restart"), "on-failure");
  EXPECT_EQ(one(unit_, "Service", "RestartSec"), "1s");
  EXPECT_EQ(one(unit_, "Service", "RestartPreventExitStatus"), "78");
  EXPECT_EQ(one(unit_, "Service", "ExecReload"), "/bin/kill -HUP $MAINPID");
  // In [Unit] since systemd 230; in [Service] they are ignored with only a warning.
  EXPECT_EQ(values(unit_, "Unit", "StartLimitBurst").size(), 1u);
  EXPECT_EQ(values(unit_, "Unit", "StartLimitIntervalSec").size(), 1u);
  EXPECT_TRUE(values(unit_, "Service", "StartLimitBurst").empty());
  EXPECT_NE(one(unit_, "Service", "ExecStart").find("--config "), std::string::npos);
}

TEST_F(UnitFile, RealTimeStaysPossible) {
  for (const auto& filter : values(unit_, "Service", "SystemCallFilter")) {
    EXPECT_EQ(filter.find("@resources"), std::string::npos)
        << "~@resources blocks sched_setscheduler/setrlimit: " << filter;
    EXPECT_EQ(filter.find("@memlock"), std::string::npos) << "mlockall is needed: " << filter;
  }
  const auto filters = values(unit_, "Service", "SystemCallFilter");
  EXPECT_NE(std::find(filters.begin(), filters.end(), "@system-service"), filters.end());
  EXPECT_NE(std::find(filters.begin(), filters.end(), "~@privileged"), filters.end());
  EXPECT_TRUE(values(unit_, "Service", "CPUSchedulingPolicy").empty());
  EXPECT_EQ(one(unit_, "Service", "LimitRTPRIO"), "90");
  EXPECT_EQ(one(unit_, "Service", "LimitMEMLOCK"), "infinity");
  EXPECT_FALSE(values(unit_, "Service", "LimitRTTIME").empty());
  EXPECT_EQ(one(unit_, "Service", "RestrictRealtime"), "no");
}

TEST_F(UnitFile, DevicesAndSocketsReachable) {
  EXPECT_TRUE(values(unit_, "Service", "PrivateDevices").empty()) << "hides the cameras";
  EXPECT_EQ(one(unit_, "Service", "DevicePolicy"), "closed");
  const auto allow = values(unit_, "Service", "DeviceAllow");
  for (const char* device : {"char-gpiochip rw", "char-video4linux rw", "char-usb_device rw"}) {
    EXPECT_NE(std::find(allow.begin(), allow.end(), device), allow.end()) << device;
  }
  std::istringstream families(one(unit_, "Service", "RestrictAddressFamilies"));
  std::vector<std::string> list{std::istream_iterator<std::string>(families), {}};
  for (const char* family : {"AF_UNIX", "AF_INET", "AF_INET6", "AF_NETLINK", "AF_PACKET"}) {
    EXPECT_NE(std::find(list.begin(), list.end(), family), list.end()) << family;
  }
  EXPECT_EQ(one(unit_, "Service", "SupplementaryGroups"), "video plugdev");
}

TEST_F(UnitFile, Hardened) {
  EXPECT_EQ(one(unit_, "Service", "User"), "headtrack");
  EXPECT_EQ(one(unit_, "Service", "NoNewPrivileges"), "yes");
  EXPECT_EQ(one(unit_, "Service", "ProtectSystem"), "strict");
  EXPECT_EQ(one(unit_, "Service", "PrivateTmp"), "yes");
  EXPECT_EQ(one(unit_, "Service", "UMask"), "0027");
  EXPECT_EQ(one(unit_, "Service", "CapabilityBoundingSet"), "");
  EXPECT_EQ(one(unit_, "Service", "RuntimeDirectory"), "headtrack");
  EXPECT_EQ(one(unit_, "Service", "RuntimeDirectoryMode"), "0750");
  EXPECT_EQ(one(unit_, "Service", "StateDirectory"), "headtrack");
}

TEST(TmpfilesAndSysusers, PrivateDirectoriesAndUser) {
  int dirs = 0;
  for (const auto& line : lines_of(kSource + "/systemd/headtrack.tmpfiles")) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string type, path, mode, user, group;
    fields >> type >> path >> mode >> user >> group;
    EXPECT_EQ(type, "d") << line;
    EXPECT_EQ(mode.back(), '0') << "world-accessible: " << line;
    EXPECT_EQ(user, "headtrack") << line;
    ++dirs;
  }
  EXPECT_EQ(dirs, 2);
  bool user = false;
  for (const auto& line : lines_of(kSource + "/systemd/headtrack.sysusers")) {
    if (line.rfind("u headtrack ", 0) == 0) user = true;
  }
  EXPECT_TRUE(user);
}

}  // namespace
