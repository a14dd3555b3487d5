// A typed, self-documenting configuration schema bound to C++ struct members (STYLE habit 9).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "pipeline/core/result.hpp"

namespace headtrack {

// Registers every key of a configuration with a pointer to the member that holds it. The members
// start at their defaults; load_file()/apply_override() overwrite them after validation.
class ConfigSchema {
 public:
  void add(const std::string& key, double* value, double min, double max, std::string unit,
           std::string doc);
  void add(const std::string& key, int* value, int min, int max, std::string unit, std::string doc);
  void add(const std::string& key, bool* value, std::string doc);
  // choices empty = any string; else the value must be one of them.
  void add(const std::string& key, std::string* value, std::vector<std::string> choices,
           std::string doc);
  // A list of numbers, each in [min, max]; size_min/size_max bound the length.
  void add(const std::string& key, std::vector<double>* value, double min, double max,
           size_t size_min, size_t size_max, std::string unit, std::string doc);
  // A list of strings (e.g. UDP destinations); size_min/size_max bound the length.
  void add(const std::string& key, std::vector<std::string>* value, size_t size_min,
           size_t size_max, std::string doc);

  // Parses a YAML file; every leaf must be a known key ("section.key").
  Result<void> load_file(const std::filesystem::path& file);
  Result<void> load_string(const std::string& yaml, const std::string& source_name);
  // "section.key=value" as given to --set; value parsed as YAML.
  Result<void> apply_override(const std::string& assignment);

  // The whole configuration as commented YAML (current values), for docs and --print-config.
  std::string to_yaml() const;
  // Markdown table: key, type, default/current, range, unit, description.
  std::string to_markdown() const;

  bool has(const std::string& key) const;
  // Every key with its current value as YAML text, in registration order (for reload diffs).
  std::vector<std::pair<std::string, std::string>> values() const;

 private:
  using Target = std::variant<double*, int*, bool*, std::string*, std::vector<double>*,
                              std::vector<std::string>*>;
  struct Entry {
    std::string key;
    Target target;
    double min = 0, max = 0;
    size_t size_min = 0, size_max = 0;
    std::vector<std::string> choices;
    std::string unit, doc;
  };
  const Entry* find(const std::string& key) const;
  Result<void> load_node(const void* yaml_node, const std::string& prefix, const std::string& source);
  Result<void> assign(const Entry& e, const void* yaml_node, const std::string& where);

  std::vector<Entry> entries_;
};

}  // namespace headtrack
