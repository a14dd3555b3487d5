// parse_command: table of accepted and refused request lines.
#include <gtest/gtest.h>

#include "daemon/control/control_command.hpp"

using headtrack::daemon::ControlCommand;
using headtrack::daemon::ControlVerb;
using headtrack::daemon::parse_command;

namespace {

struct Accepted {
  std::string line;
  ControlCommand expected;
};

TEST(ParseCommand, AcceptsEveryCommand) {
  const std::vector<Accepted> table = {
      {"status", {ControlVerb::status, std::nullopt}},
      {"stats", {ControlVerb::stats, std::nullopt}},
      {"reset-reference", {ControlVerb::reset_reference, std::nullopt}},
      {"db save /var/lib/headtrack/a.db", {ControlVerb::db_save, "/var/lib/headtrack/a.db"}},
      {"db load /tmp/b.db", {ControlVerb::db_load, "/tmp/b.db"}},
      {"record start", {ControlVerb::record_start, std::nullopt}},
      {"record start /data/rec", {ControlVerb::record_start, "/data/rec"}},
      {"record stop", {ControlVerb::record_stop, std::nullopt}},
      {"ping", {ControlVerb::ping, std::nullopt}},
      {"help", {ControlVerb::help, std::nullopt}},
      {"  status  ", {ControlVerb::status, std::nullopt}},  // surrounding blanks
      {"status\r", {ControlVerb::status, std::nullopt}},    // CRLF clients
      {"db\tsave\t/x.db", {ControlVerb::db_save, "/x.db"}},
  };
  for (const auto& row : table) {
    auto parsed = parse_command(row.line);
    ASSERT_TRUE(parsed.ok()) << row.line << ": " << parsed.error().message;
    EXPECT_EQ(parsed.value(), row.expected) << row.line;
  }
}

struct Refused {
  std::string line;
  std::string message_part;
};

TEST(ParseCommand, RefusesWithAReason) {
  const std::vector<Refused> table = {
      {"", "empty command"},
      {"   ", "empty command"},
      {"statu", "unknown command 'statu'"},
      {"STATUS", "unknown command"},
      {"status now", "unexpected argument 'now'"},
      {"ping pong", "unexpected argument 'pong'"},
      {"reset-reference 1", "unexpected argument"},
      {"db", "missing sub-command"},
      {"db save", "db save: missing argument"},
      {"db load", "db load: missing argument"},
      {"db drop /x", "unknown sub-command 'drop'"},
      {"db save /a /b", "unexpected argument '/b'"},
      {"db save relative.db", "must be absolute"},
      {"record", "missing sub-command"},
      {"record start rel/dir", "must be absolute"},
      {"record start /a /b", "unexpected argument"},
      {"record stop now", "unexpected argument 'now'"},
      {std::string("status\0", 7), "non-printable byte 0x00 at offset 6"},
      {"db save /a\x1b[2J", "non-printable byte 0x1b"},
      {"db save /caf\xc3\xa9", "non-printable byte 0xc3"},
      {"status\x7f", "non-printable byte 0x7f"},
      {"status\r\r", "non-printable byte 0x0d"},
      {std::string(4097, 'a'), "command too long"},
  };
  for (const auto& row : table) {
    auto parsed = parse_command(row.line);
    ASSERT_FALSE(parsed.ok()) << "accepted: " << row.line;
    EXPECT_NE(parsed.error().message.find(row.message_part), std::string::npos)
        << "line '" << row.line << "' gave '" << parsed.error().message << "'";
  }
}

TEST(ParseCommand, LongestAllowedLineIsParsed) {
  const std::string path = "/" + std::string(4096 - 9, 'p');  // "db save " + path == 4096 bytes
  auto parsed = parse_command("db save " + path);
  ASSERT_TRUE(parsed.ok()) << parsed.error().message;
  EXPECT_EQ(parsed->path, path);
}

}  // namespace
