// Image decoding with file-naming errors; PNG structure is checked first because OpenCV returns a
// silently partial image (or an empty Mat with only a stderr warning) for a truncated PNG.
#include <algorithm>
#include <array>
#include <cstdint>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "io/dataset.hpp"
#include "io/png_check.hpp"

namespace headtrack {
namespace {

constexpr std::array<unsigned char, 8> kPngSignature = {0x89, 'P',  'N',  'G',
                                                        '\r', '\n', 0x1A, '\n'};
// The last 12 bytes of every complete PNG: IEND chunk (length 0, type, CRC).
constexpr std::array<unsigned char, 12> kPngIend = {0,   0,   0,    0,    'I',  'E',
                                                    'N', 'D', 0xAE, 0x42, 0x60, 0x82};

bool has_prefix(const std::vector<unsigned char>& bytes, const unsigned char* p, size_t n) {
  return bytes.size() >= n && std::equal(p, p + n, bytes.begin());
}

uint32_t read_be32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

Result<std::vector<unsigned char>> read_bytes(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    return make_error(file.string() + ": image file not found");
  }
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) return make_error(file.string() + ": cannot open image for reading");
  const std::streamoff size = in.tellg();
  if (size < 0) return make_error(file.string() + ": read error");
  std::vector<unsigned char> bytes(static_cast<size_t>(size));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(bytes.data()), size);
  if (!in) return make_error(file.string() + ": read error");
  if (bytes.empty()) return make_error(file.string() + ": image file is empty (0 bytes)");
  return bytes;
}

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

Result<void> check_size(const std::filesystem::path& file, int w, int h, int expected_w,
                        int expected_h) {
  if ((expected_w > 0 && w != expected_w) || (expected_h > 0 && h != expected_h)) {
    return make_error(file.string() + ": image is " + size_text(w, h) + ", expected " +
                      size_text(expected_w, expected_h) + " (the camera's resolution)");
  }
  return {};
}

// Structural PNG check on bytes already in memory: signature, IHDR and the trailing IEND chunk.
// Fills width/height from IHDR.
Result<void> check_png_bytes(const std::filesystem::path& file,
                             const std::vector<unsigned char>& bytes, int& width, int& height) {
  if (bytes.size() < 33) {  // signature + IHDR chunk
    return make_error(file.string() + ": truncated PNG (" + std::to_string(bytes.size()) +
                      " bytes, shorter than a PNG header)");
  }
  static constexpr unsigned char kIhdr[] = {'I', 'H', 'D', 'R'};
  if (!std::equal(kIhdr, kIhdr + 4, bytes.begin() + 12)) {
    return make_error(file.string() + ": corrupt PNG (first chunk is not IHDR)");
  }
  width = static_cast<int>(read_be32(bytes.data() + 16));
  height = static_cast<int>(read_be32(bytes.data() + 20));
  if (bytes.size() < 45 || !std::equal(kPngIend.begin(), kPngIend.end(), bytes.end() - 12)) {
    return make_error(file.string() + ": truncated PNG (" + std::to_string(bytes.size()) +
                      " bytes, no IEND chunk at the end)");
  }
  return {};
}

}  // namespace

Result<void> check_png_file(const std::filesystem::path& file, int expected_width,
                            int expected_height) {
  // Reads only the head and the tail, so that checking a long sequence stays cheap.
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) return make_error(file.string() + ": cannot open image for reading");
  const std::streamoff size = in.tellg();
  if (size < 0) return make_error(file.string() + ": read error");
  std::vector<unsigned char> bytes;
  if (size < 45) {
    bytes.resize(static_cast<size_t>(size));
    in.seekg(0);
    in.read(reinterpret_cast<char*>(bytes.data()), size);
    if (!in) return make_error(file.string() + ": read error");
  } else {
    std::array<char, 33> head{};
    std::array<char, 12> tail{};
    in.seekg(0);
    in.read(head.data(), head.size());
    in.seekg(size - static_cast<std::streamoff>(tail.size()));
    in.read(tail.data(), tail.size());
    if (!in) return make_error(file.string() + ": read error");
    bytes.assign(head.begin(), head.end());
    bytes.insert(bytes.end(), tail.begin(), tail.end());  // 45 bytes: head then IEND tail
  }
  if (!has_prefix(bytes, kPngSignature.data(), kPngSignature.size())) {
    return make_error(file.string() + ": not a PNG file (bad signature)");
  }
  int w = 0, h = 0;
  if (auto r = check_png_bytes(file, bytes, w, h); !r) return r;
  return check_size(file, w, h, expected_width, expected_height);
}

Result<cv::Mat> load_image(const std::filesystem::path& file, int expected_width,
                           int expected_height) {
  auto bytes = read_bytes(file);
  if (!bytes) return bytes.error();
  if (has_prefix(*bytes, kPngSignature.data(), kPngSignature.size())) {
    int w = 0, h = 0;
    if (auto r = check_png_bytes(file, *bytes, w, h); !r) return r.error();
  }
  // Decoding from the bytes already read (rather than cv::imread) avoids a second file read.
  cv::Mat image;
  try {
    image = cv::imdecode(*bytes, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    return make_error(file.string() + ": cannot decode image: " + e.what());
  }
  if (image.empty()) {
    return make_error(file.string() +
                      ": cannot decode image (not a supported image format, or corrupt)");
  }
  if (image.type() != CV_8UC1) {
    return make_error(file.string() + ": decoded image is not 8-bit grayscale");
  }
  if (auto r = check_size(file, image.cols, image.rows, expected_width, expected_height); !r) {
    return r.error();
  }
  return image;
}

}  // namespace headtrack
