// Builders for small on-disk datasets and files used by the io tests.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "io/dataset.hpp"
#include "tests/common/test_data.hpp"

namespace headtrack::test {

inline void write_file(const std::filesystem::path& file, const std::string& text) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
  ASSERT_TRUE(out.good()) << file;
}

inline std::string read_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

constexpr int kW = 16, kH = 12;

// EuRoC-style sensor.yaml (with the OpenCV directive and trailing comments) for a 16x12 camera.
// Line numbers: T_BS at 7, cols 8, rows 9 (EuRoC's order), data 10..13,
// rate_hz 16, resolution 17, camera_model 18, intrinsics 19, distortion_model 20, coefficients 21.
inline std::string sensor_yaml_text(double tx = 0.0) {
  return "%YAML:1.0\n"
         "# General sensor definitions.\n"
         "sensor_type: camera\n"
         "comment: test camera\n"
         "\n"
         "# Sensor extrinsics wrt. the body-frame.\n"
         "T_BS:\n"
         "  cols: 4\n"
         "  rows: 4\n"
         "  data: [1.0, 0.0, 0.0, " +
         std::to_string(tx) +
         ",\n"
         "         0.0, 1.0, 0.0, 0.0,\n"
         "         0.0, 0.0, 1.0, 0.0,\n"
         "         0.0, 0.0, 0.0, 1.0]\n"
         "\n"
         "# Camera specific definitions.\n"
         "rate_hz: 20\n"
         "resolution: [16, 12]\n"
         "camera_model: pinhole\n"
         "intrinsics: [20.0, 21.0, 7.5, 5.5] #fu, fv, cu, cv\n"
         "distortion_model: radial-tangential\n"
         "distortion_coefficients: [-0.1, 0.01, 0.001, -0.002]\n";
}

// text with the first occurrence of from replaced by to (the test fails if from is absent).
inline std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

inline cv::Mat test_image(int seed, int w = kW, int h = kH) {
  cv::Mat m(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x)
      m.at<unsigned char>(y, x) = static_cast<unsigned char>(seed * 7 + x * 13 + y * 5);
  }
  return m;
}

// A hand-written dataset: cams cameras, images at the given per-camera timestamps.
inline void write_dataset(const std::filesystem::path& dir,
                          const std::vector<std::vector<int64_t>>& stamps) {
  for (size_t c = 0; c < stamps.size(); ++c) {
    const auto cam = dir / ("cam" + std::to_string(c));
    write_file(cam / "sensor.yaml", sensor_yaml_text(0.1 * static_cast<double>(c)));
    std::string csv = "#timestamp [ns],filename\n";
    std::filesystem::create_directories(cam / "data");
    int seed = 0;
    for (int64_t t : stamps[c]) {
      csv += std::to_string(t) + "," + std::to_string(t) + ".png\n";
      cv::imwrite((cam / "data" / (std::to_string(t) + ".png")).string(), test_image(seed++));
    }
    write_file(cam / "data.csv", csv);
  }
}

// Two cameras, three synchronous frames at 50 ms.
inline std::filesystem::path good_dataset(const std::string& name) {
  const auto dir = temp_dir(name);
  write_dataset(dir, {{1000000000, 1050000000, 1100000000}, {1000000000, 1050000000, 1100000000}});
  return dir;
}

}  // namespace headtrack::test
