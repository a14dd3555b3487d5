// Small CSV tokenizer and number parsing shared by the dataset and pose CSV readers.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/result.hpp"

namespace headtrack::csv {

struct Row {
  int line = 0;                     // 1-based line number in the file
  std::vector<std::string> fields;  // trimmed of spaces and tabs
};

struct Table {
  std::filesystem::path file;
  // Fields of the first '#' comment line before any data row ('#' removed), e.g. EuRoC's
  // "#timestamp [ns],filename"; empty when there is none.
  std::vector<std::string> comment_header;
  std::vector<Row> rows;  // non-blank, non-comment lines
};

// Reads a whole CSV file. Tolerates CRLF, a UTF-8 BOM, blank lines, '#' comment lines and spaces
// around fields. Quoting is not supported (no field of our formats contains a comma).
Result<Table> read(const std::filesystem::path& file);

std::vector<std::string> split(std::string_view line);

// Strict parses of a whole field (no trailing characters); doubles may be non-finite here.
bool parse_int64(std::string_view s, int64_t& out);
bool parse_double(std::string_view s, double& out);

// Shortest decimal text that reads back as exactly v (at most 17 significant digits).
std::string format_double(double v);

// "<file>:<line>: field '<field>': <what>", the message format of every CSV error.
Error field_error(const std::filesystem::path& file, int line, std::string_view field,
                  std::string_view what);

// Parses fields[index] of a row, naming the field in errors; doubles must be finite.
Result<int64_t> get_int64(const std::filesystem::path& file, const Row& row, size_t index,
                          std::string_view field);
Result<double> get_double(const std::filesystem::path& file, const Row& row, size_t index,
                          std::string_view field);

// Column name for error messages: the header's own name when it has one, else the fallback.
std::string column_name(const Table& table, size_t index, std::string_view fallback);

}  // namespace headtrack::csv
