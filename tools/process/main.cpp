// headtrack-process: run the pose engine over a recorded or rendered dataset, write the pose CSV.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <unistd.h>

#include "daemon/app/headtrack_config.hpp"
#include "io/dataset.hpp"
#include "tools/process/offline_runner.hpp"

int main(int argc, char** argv) {
  using namespace headtrack;
  CLI::App app{"headtrack-process: markerless head pose from a dataset (ASL/EuRoC layout)"};
  std::string dataset_dir, out, config_file, db_in, db_out;
  std::vector<std::string> overrides;
  int64_t max_frames = -1, start = 0;
  bool print_config = false, quiet = false, markdown = false, print_poses = false;
  app.add_option("--dataset", dataset_dir, "dataset folder (camN/ or mav0/camN/)");
  app.add_option("--out", out, "pose CSV to write (docs/pose-csv.md)");
  app.add_option("--config", config_file, "YAML configuration (config/headtrackd.yaml schema)");
  app.add_option("--set", overrides, "override one key: section.key=value (repeatable)");
  app.add_option("--db-in", db_in, "landmark database to start from");
  app.add_option("--db-out", db_out, "write the landmark database at the end");
  app.add_option("--max-frames", max_frames, "process at most N frame sets");
  app.add_option("--start", start, "first frame set to process");
  app.add_flag("--print-config", print_config, "print the configuration (with defaults) and exit");
  app.add_flag("--print-config-markdown", markdown, "print the configuration keys as a Markdown table");
  app.add_flag("--quiet", quiet, "no progress bar");
  app.add_flag("--print-poses", print_poses, "print every pose as it is computed (pose CSV rows)");
  CLI11_PARSE(app, argc, argv);

  // The daemon's schema: one configuration file serves both (only the engine sections matter
  // here; the others are validated and ignored).
  auto loaded = load_config(config_file, overrides);
  if (!loaded) {
    std::cerr << "headtrack-process: " << loaded.error().message << "\n";
    return 78;  // EX_CONFIG
  }
  if (print_config || markdown) {
    std::cout << (markdown ? loaded->schema->to_markdown() : loaded->schema->to_yaml());
    return 0;
  }
  const EngineConfig config = loaded->config->engine;
  if (dataset_dir.empty()) {
    std::cerr << "headtrack-process: --dataset is required\n" << app.help();
    return 64;
  }
  auto dataset = load_dataset(dataset_dir);
  if (!dataset) {
    std::cerr << "headtrack-process: " << dataset.error().message << "\n";
    return 1;
  }
  for (const auto& w : dataset->warnings) std::cerr << "headtrack-process: warning: " << w << "\n";

  OfflineOptions opt;
  opt.poses_out = out;
  opt.db_in = db_in;
  opt.db_out = db_out;
  opt.max_frames = max_frames;
  opt.start_frame = start;
  const bool tty = isatty(STDERR_FILENO) && !quiet;
  size_t tracked = 0;
  opt.on_frame = [&](size_t i, size_t total, const FrameResult& r) {
    if (r.record.status != PoseStatus::lost) ++tracked;
    if (print_poses) {
      if (i == 0) std::printf("%s\n", kPoseCsvHeader);
      std::printf("%s\n", format_pose_row(r.record).c_str());
      std::fflush(stdout);
      return;
    }
    if (!tty) return;
    const int width = 40;
    const int filled = static_cast<int>(double(i + 1) / double(total) * width);
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu  tracked %5.1f %%  db %d  ", filled,
                 "========================================", width - filled, "", i + 1, total,
                 100.0 * double(tracked) / double(i + 1), r.database_size);
    if (i + 1 == total) std::fprintf(stderr, "\n");
  };
  auto summary = run_offline(*dataset, config, opt);
  if (!summary) {
    std::cerr << "headtrack-process: " << summary.error().message << "\n";
    return 1;
  }
  for (const auto& w : summary->warnings) std::cerr << "headtrack-process: warning: " << w << "\n";
  std::cout << format_summary(*summary);
  return 0;
}
