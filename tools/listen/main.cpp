// headtrack-listen: prints the poses a headtrackd output publishes, writes them as pose CSV and
// ends with a summary (rate, latency, gaps, bad input). docs/protocol.md describes the formats.
#include <CLI/CLI.hpp>

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <optional>

#include "io/pose_csv.hpp"
#include "io/pose_log/pose_log_output.hpp"
#include "tools/listen/listen_report.hpp"
#include "tools/listen/pose_source.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

int main(int argc, char** argv) {
  using namespace headtrack;
  CLI::App app{"Print the poses published by headtrackd (docs/protocol.md)"};
  std::string udp, shm, igtl, csv;
  bool json = false;
  uint64_t count = 0;
  double timeout_s = 0;
  auto* o_udp = app.add_option("--udp", udp, "PORT or ADDRESS:PORT (multicast group joins it)");
  auto* o_shm = app.add_option("--shm", shm, "shared-memory object name, e.g. /headtrack");
  auto* o_igtl = app.add_option("--igtl", igtl, "HOST:PORT of an OpenIGTLink server");
  o_udp->excludes(o_shm)->excludes(o_igtl);
  o_shm->excludes(o_igtl);
  app.add_option("--csv", csv, "also write the poses to this pose CSV file");
  app.add_flag("--json", json, "one JSON object per pose and line");
  app.add_option("--count", count, "stop after this many poses")->check(CLI::PositiveNumber);
  app.add_option("--timeout", timeout_s, "stop after this many seconds without a pose")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  if (udp.empty() && shm.empty() && igtl.empty()) {
    std::cerr << "headtrack-listen: one of --udp, --shm, --igtl is required\n";
    return 1;
  }

  auto source = !udp.empty() ? open_udp_source(udp) : !shm.empty() ? open_shm_source(shm) : open_igtl_source(igtl);
  if (!source) {
    std::cerr << "headtrack-listen: " << source.error().message << "\n";
    return 2;
  }
  std::optional<PoseCsvWriter> writer;
  if (!csv.empty()) {
    auto w = PoseCsvWriter::open(csv);
    if (!w) {
      std::cerr << "headtrack-listen: --csv: " << w.error().message << "\n";
      return 2;
    }
    writer.emplace(std::move(*w));
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;  // no SA_RESTART: poll() returns EINTR and the loop sees g_stop
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const bool tty = ::isatty(STDOUT_FILENO) == 1 && !json;
  std::cerr << "headtrack-listen: listening on " << (*source)->describe() << "\n";
  listen::ListenStats stats;
  int rc = 0;
  auto last_pose = std::chrono::steady_clock::now();
  auto last_draw = std::chrono::steady_clock::time_point{};
  uint64_t csv_errors = 0;
  while (!g_stop && (count == 0 || stats.poses() < count)) {
    // Short waits only so that --timeout and signals are noticed; the wait itself is poll().
    auto got = (*source)->next(std::chrono::milliseconds(200));
    if (!got) {
      std::cerr << "\nheadtrack-listen: " << got.error().message << "\n";
      rc = 2;
      break;
    }
    const auto now = std::chrono::steady_clock::now();
    if (!got->has_value()) {
      if (timeout_s > 0 && now - last_pose >= std::chrono::duration<double>(timeout_s)) {
        std::cerr << (tty ? "\n" : "") << "headtrack-listen: no pose for " << timeout_s << " s\n";
        if (stats.poses() == 0) rc = 3;
        break;
      }
      continue;
    }
    last_pose = now;
    const ReceivedPose& r = **got;
    stats.add(r);
    if (writer && !writer->write(to_pose_record(r.pose))) ++csv_errors;
    if (json) {
      std::cout << listen::format_json(r) << '\n' << std::flush;
    } else if (tty) {
      // A refreshing status line, redrawn at most 20 times a second.
      if (now - last_draw >= std::chrono::milliseconds(50)) {
        std::cout << '\r' << listen::format_text(r) << "\033[K" << std::flush;
        last_draw = now;
      }
    } else {
      std::cout << listen::format_text(r) << '\n' << std::flush;
    }
  }
  if (tty) std::cout << '\n';
  if (writer) writer->flush();
  std::cerr << stats.summary((*source)->counters());
  if (csv_errors) std::cerr << "csv_rows_rejected " << csv_errors << "\n";
  return rc;
}
