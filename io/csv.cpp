// CSV tokenizer: line-based, because every format we read is one record per line.
#include "io/csv.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace headtrack::csv {
namespace {

std::string_view trim(std::string_view s) {
  const auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

}  // namespace

std::vector<std::string> split(std::string_view line) {
  std::vector<std::string> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    const size_t end = comma == std::string_view::npos ? line.size() : comma;
    fields.emplace_back(trim(line.substr(start, end - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return fields;
}

Result<Table> read(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    return make_error(file.string() + ": file not found (or not a regular file)");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) return make_error(file.string() + ": cannot open for reading");
  Table table;
  table.file = file;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::string_view view(line);
    // A UTF-8 byte-order mark from spreadsheet exports would otherwise corrupt the first field.
    if (number == 1 && view.substr(0, 3) == "\xEF\xBB\xBF") view.remove_prefix(3);
    view = trim(view);
    if (view.empty()) continue;
    if (view.front() == '#') {
      if (table.rows.empty() && table.comment_header.empty()) {
        table.comment_header = split(view.substr(1));
      }
      continue;
    }
    table.rows.push_back(Row{number, split(view)});
  }
  if (in.bad()) return make_error(file.string() + ": read error");
  return table;
}

bool parse_int64(std::string_view s, int64_t& out) {
  if (s.empty()) return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

bool parse_double(std::string_view s, double& out) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);  // from_chars rejects an explicit plus sign
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

std::string format_double(double v) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, ptr) : std::string("nan");
}

Error field_error(const std::filesystem::path& file, int line, std::string_view field,
                  std::string_view what) {
  std::ostringstream os;
  os << file.string() << ':' << line << ": field '" << field << "': " << what;
  return make_error(os.str());
}

Result<int64_t> get_int64(const std::filesystem::path& file, const Row& row, size_t index,
                          std::string_view field) {
  const std::string& s = row.fields.at(index);
  int64_t v = 0;
  if (!parse_int64(s, v)) {
    return field_error(file, row.line, field, "'" + s + "' is not an integer");
  }
  return v;
}

Result<double> get_double(const std::filesystem::path& file, const Row& row, size_t index,
                          std::string_view field) {
  const std::string& s = row.fields.at(index);
  double v = 0;
  if (!parse_double(s, v)) return field_error(file, row.line, field, "'" + s + "' is not a number");
  if (!std::isfinite(v)) return field_error(file, row.line, field, "'" + s + "' is not finite");
  return v;
}

std::string column_name(const Table& table, size_t index, std::string_view fallback) {
  if (index < table.comment_header.size() && !table.comment_header[index].empty()) {
    return table.comment_header[index];
  }
  return std::string(fallback);
}

}  // namespace headtrack::csv
