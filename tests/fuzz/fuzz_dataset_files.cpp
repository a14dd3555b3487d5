// libFuzzer: the dataset readers for CSV tables and sensor.yaml (io/), which take files.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/csv.hpp"
#include "io/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("headtrack-fuzz-io-" + std::to_string(getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  const auto file = dir / "input";
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  (void)headtrack::csv::read(file);
  (void)headtrack::load_sensor_yaml(file, "cam0");
  (void)headtrack::load_pose_groundtruth_csv(file);
  (void)headtrack::load_named_points_csv(file);
  return 0;
}
