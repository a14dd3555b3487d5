// Locating third-party data for tests: HEADTRACK_SHARED_DATA overrides the configured default.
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

}  // namespace headtrack::test
