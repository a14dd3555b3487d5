// Cheap structural PNG check (signature, IHDR size, trailing IEND) without decoding pixels.
#pragma once

#include <filesystem>

#include "pipeline/core/result.hpp"

namespace headtrack {

// Errors name the file: not a PNG, truncated (no IEND at the end), or size other than expected
// (a dimension <= 0 is not checked).
Result<void> check_png_file(const std::filesystem::path& file, int expected_width,
                            int expected_height);

}  // namespace headtrack
