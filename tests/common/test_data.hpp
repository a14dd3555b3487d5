// Data for tests: third-party data (HEADTRACK_SHARED_DATA overrides the configured default),
// temporary folders and sequences rendered by headtrack-sim.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>

namespace headtrack::test {

inline std::filesystem::path shared_data_dir() {
  if (const char* env = std::getenv("HEADTRACK_SHARED_DATA")) return env;
  return HEADTRACK_SHARED_DATA_DIR;
}

// Skips the calling test (reported as skipped, never passed) when the data folder is missing.
#define HEADTRACK_REQUIRE_SHARED(subdir)                                               \
  do {                                                                                 \
    if (!std::filesystem::exists(::headtrack::test::shared_data_dir() / (subdir)))     \
      GTEST_SKIP() << "shared data not found: " << (::headtrack::test::shared_data_dir() / (subdir)); \
  } while (0)

inline std::filesystem::path temp_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() /
             ("headtrack-test-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// Renders a sequence with headtrack-sim into temp_dir(name)/data, its output in
// temp_dir(name)/sim.log, and returns the data folder. A failed render is a test failure that
// names the command; the caller's load_dataset() then fails too.
inline std::filesystem::path render_sim(const std::string& name, const std::string& sim_args) {
  const auto dir = temp_dir(name);
  const std::string cmd = std::string(HEADTRACK_BINARY_DIR) + "/bin/headtrack-sim " + sim_args + " --out " +
                          (dir / "data").string() + " > " + (dir / "sim.log").string() + " 2>&1";
  if (std::system(cmd.c_str()) != 0) ADD_FAILURE() << "render failed: " << cmd;
  return dir / "data";
}

}  // namespace headtrack::test
