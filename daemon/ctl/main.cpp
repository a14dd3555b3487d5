// headtrackctl: ask a running headtrackd for its status or give it a command.
#include <sysexits.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "daemon/control/control_command.hpp"
#include "daemon/ctl/control_client.hpp"
#include "daemon/ctl/status_format.hpp"

namespace {

using headtrack::ctl::RequestFailure;

// The daemon's working directory is "/", not ours: send absolute paths (the protocol requires it).
std::string absolute_path(const std::string& path) {
  std::error_code ec;
  auto absolute = std::filesystem::absolute(path, ec);
  return ec ? path : absolute.lexically_normal().string();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"headtrackctl: control a running headtrackd (head-motion tracker)"};
  app.require_subcommand(1);
  std::string socket_path = headtrack::ctl::default_socket_path().string();
  int timeout_ms = 5000;
  app.add_option("--socket", socket_path,
                 "control socket (default $HEADTRACK_CONTROL_SOCKET or /run/headtrack/control.sock)");
  app.add_option("--timeout", timeout_ms, "reply timeout in ms")->check(CLI::Range(1, 600000));

  bool json_out = false;
  auto* status = app.add_subcommand("status", "tracking state, rates, latency, cameras, recording");
  status->add_flag("--json", json_out, "print the daemon's JSON reply");
  auto* stats = app.add_subcommand("stats", "detailed pipeline counters");
  stats->add_flag("--json", json_out, "print the daemon's JSON reply");
  auto* reset = app.add_subcommand("reset-reference", "make the current head pose the reference");
  auto* ping = app.add_subcommand("ping", "check that the daemon answers");

  std::string file;
  auto* db = app.add_subcommand("db", "landmark database");
  db->require_subcommand(1);
  auto* db_save = db->add_subcommand("save", "save the landmark database to FILE");
  db_save->add_option("FILE", file, "database file")->required();
  auto* db_load = db->add_subcommand("load", "load the landmark database from FILE");
  db_load->add_option("FILE", file, "database file")->required();

  std::string dir;
  auto* record = app.add_subcommand("record", "raw frame recording");
  record->require_subcommand(1);
  auto* record_start = record->add_subcommand("start", "start recording (into DIR if given)");
  record_start->add_option("DIR", dir, "recording directory (default from the daemon's config)");
  auto* record_stop = record->add_subcommand("stop", "stop recording");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return EX_USAGE;
  }

  std::string line;
  if (status->parsed()) line = "status";
  if (stats->parsed()) line = "stats";
  if (reset->parsed()) line = "reset-reference";
  if (ping->parsed()) line = "ping";
  if (db_save->parsed()) line = "db save " + absolute_path(file);
  if (db_load->parsed()) line = "db load " + absolute_path(file);
  if (record_start->parsed()) line = dir.empty() ? "record start" : "record start " + absolute_path(dir);
  if (record_stop->parsed()) line = "record stop";
  // Catch what the daemon would refuse (spaces in a path, control bytes) with a clearer message.
  if (auto parsed = headtrack::daemon::parse_command(line); !parsed) {
    std::cerr << "headtrackctl: " << parsed.error().message << '\n';
    return EX_USAGE;
  }

  const auto started = std::chrono::steady_clock::now();
  auto outcome = headtrack::ctl::request(socket_path, line, std::chrono::milliseconds(timeout_ms));
  switch (outcome.failure) {
    case RequestFailure::none: break;
    case RequestFailure::not_running:
      std::cerr << "headtrackctl: " << outcome.message << '\n';
      return EX_UNAVAILABLE;
    case RequestFailure::no_permission:
      std::cerr << "headtrackctl: " << outcome.message << '\n';
      return EX_NOPERM;
    case RequestFailure::io:
      std::cerr << "headtrackctl: " << outcome.message << '\n';
      return EX_UNAVAILABLE;
  }
  const auto& reply = outcome.reply;
  if (!reply["ok"].get<bool>()) {
    const auto error = reply.contains("error") && reply["error"].is_string()
                           ? reply["error"].get<std::string>()
                           : std::string("(no error message)");
    std::cerr << "headtrackctl: headtrackd refused '" << line << "': " << error << '\n';
    return 1;
  }
  if (json_out) {
    std::cout << reply.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
  } else if (status->parsed()) {
    std::cout << headtrack::ctl::format_status(reply);
  } else if (ping->parsed()) {
    const auto ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started);
    std::printf("pong from %s in %.1f ms\n", socket_path.c_str(), ms.count());
  } else {
    std::cout << "ok\n" << headtrack::ctl::format_stats(reply);
  }
  return 0;
}
