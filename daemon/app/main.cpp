// headtrackd: the markerless head-tracking service (issue 4). Usage:
//   headtrackd --config /etc/headtrack/headtrackd.yaml [--set section.key=value ...]
#include <signal.h>
#include <spdlog/async.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "daemon/app/daemon.hpp"

namespace {

// journald when systemd started us (it sets JOURNAL_STREAM when stderr is the journal, and
// INVOCATION_ID for every service); else stderr. The systemd sink loses messages silently
// without journald (REFERENCE.md §6), so it is never used by guess outside a service.
std::shared_ptr<spdlog::logger> make_logger(const std::string& target, const std::string& level) {
  const bool journal = target == "journal" ||
                       (target == "auto" && std::getenv("JOURNAL_STREAM") && std::getenv("INVOCATION_ID"));
  // Asynchronous with overrun-oldest: a log call never blocks a pipeline thread.
  spdlog::init_thread_pool(8192, 1);
  spdlog::sink_ptr sink;
  if (journal)
    sink = std::make_shared<spdlog::sinks::systemd_sink_mt>("headtrackd");
  else
    sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  auto log = std::make_shared<spdlog::async_logger>("headtrackd", sink, spdlog::thread_pool(),
                                                    spdlog::async_overflow_policy::overrun_oldest);
  log->set_pattern(journal ? "%v" : "%Y-%m-%d %H:%M:%S.%e headtrackd %^%l%$: %v");
  log->set_level(spdlog::level::from_str(level));
  log->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(log);
  return log;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace headtrack;
  // Block the signals the main loop reads through signalfd before any thread exists, so every
  // thread inherits the mask and only the main loop sees them.
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  signal(SIGPIPE, SIG_IGN);  // a vanished TCP/Unix client must not kill the daemon

  CLI::App app{"headtrackd: markerless head-motion tracking service"};
  DaemonOptions options;
  std::string config_file;
  bool print_config = false, markdown = false, check = false;
  app.add_option("--config", config_file, "YAML configuration (config/headtrackd.yaml documents every key)");
  app.add_option("--set", options.overrides, "override one key: section.key=value (repeatable)");
  app.add_flag("--print-config", print_config, "print the configuration (defaults + file + --set) and exit");
  app.add_flag("--print-config-markdown", markdown, "print every configuration key as a Markdown table");
  app.add_flag("--check", check, "validate the configuration and exit (0 valid, 78 invalid)");
  app.set_version_flag("--version", "headtrackd 0.1.0");
  CLI11_PARSE(app, argc, argv);
  options.config_file = config_file;

  auto config = load_config(options.config_file, options.overrides);
  if (!config) {
    std::cerr << "headtrackd: configuration error: " << config.error().message << "\n";
    return kExitConfig;
  }
  if (print_config || markdown) {
    std::cout << (markdown ? config->schema->to_markdown() : config->schema->to_yaml());
    return 0;
  }
  if (check) {
    std::cout << "headtrackd: configuration valid\n";
    return 0;
  }
  auto log = make_logger(config->config->daemon.log_target, config->config->daemon.log_level);
  int rc = 0;
  {
    Daemon daemon(options, std::move(*config), log);
    rc = daemon.run();
  }
  log->flush();
  spdlog::shutdown();
  return rc;
}
