// ConfigSchema: YAML parsing and validation against the registered keys.
#include "config/config_schema.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace headtrack {
namespace {

std::string where_of(const std::string& source, const YAML::Node& node) {
  const auto mark = node.Mark();
  if (mark.line < 0) return source;
  return source + ":" + std::to_string(mark.line + 1);
}

std::string format_double(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string range_text(double min, double max) {
  // Appended piece by piece: "[" + std::string&& trips GCC 12's -Wrestrict false positive at -O3.
  std::string text = "[";
  text += format_double(min);
  text += ", ";
  text += format_double(max);
  text += "]";
  return text;
}

Result<double> parse_number(const YAML::Node& n, const std::string& key, const std::string& where) {
  if (!n.IsScalar()) return make_error(where + ": " + key + ": expected a number");
  const std::string s = n.Scalar();
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end == s.c_str() || *end != '\0' || !std::isfinite(v))
    return make_error(where + ": " + key + ": '" + s + "' is not a finite number");
  return v;
}

}  // namespace

void ConfigSchema::add(const std::string& key, double* value, double min, double max,
                       std::string unit, std::string doc) {
  entries_.push_back({key, value, min, max, 0, 0, {}, std::move(unit), std::move(doc)});
}
void ConfigSchema::add(const std::string& key, int* value, int min, int max, std::string unit,
                       std::string doc) {
  entries_.push_back({key, value, double(min), double(max), 0, 0, {}, std::move(unit),
                      std::move(doc)});
}
void ConfigSchema::add(const std::string& key, bool* value, std::string doc) {
  entries_.push_back({key, value, 0, 0, 0, 0, {}, "", std::move(doc)});
}
void ConfigSchema::add(const std::string& key, std::string* value,
                       std::vector<std::string> choices, std::string doc) {
  entries_.push_back({key, value, 0, 0, 0, 0, std::move(choices), "", std::move(doc)});
}
void ConfigSchema::add(const std::string& key, std::vector<double>* value, double min, double max,
                       size_t size_min, size_t size_max, std::string unit, std::string doc) {
  entries_.push_back({key, value, min, max, size_min, size_max, {}, std::move(unit),
                      std::move(doc)});
}

void ConfigSchema::add(const std::string& key, std::vector<std::string>* value, size_t size_min,
                       size_t size_max, std::string doc) {
  entries_.push_back({key, value, 0, 0, size_min, size_max, {}, {}, std::move(doc)});
}

const ConfigSchema::Entry* ConfigSchema::find(const std::string& key) const {
  for (const auto& e : entries_)
    if (e.key == key) return &e;
  return nullptr;
}

bool ConfigSchema::has(const std::string& key) const { return find(key) != nullptr; }

Result<void> ConfigSchema::assign(const Entry& e, const void* node_ptr, const std::string& where) {
  const YAML::Node& n = *static_cast<const YAML::Node*>(node_ptr);
  const std::string& key = e.key;
  if (auto* d = std::get_if<double*>(&e.target)) {
    auto v = parse_number(n, key, where);
    if (!v) return v.error();
    if (*v < e.min || *v > e.max)
      return make_error(where + ": " + key + " = " + format_double(*v) + " is out of range " +
                        range_text(e.min, e.max));
    **d = *v;
  } else if (auto* i = std::get_if<int*>(&e.target)) {
    auto v = parse_number(n, key, where);
    if (!v) return v.error();
    if (std::floor(*v) != *v) return make_error(where + ": " + key + ": expected an integer");
    if (*v < e.min || *v > e.max)
      return make_error(where + ": " + key + " = " + format_double(*v) + " is out of range " +
                        range_text(e.min, e.max));
    **i = static_cast<int>(*v);
  } else if (auto* b = std::get_if<bool*>(&e.target)) {
    if (!n.IsScalar()) return make_error(where + ": " + key + ": expected true or false");
    const std::string s = n.Scalar();
    if (s == "true" || s == "yes" || s == "on") {
      **b = true;
    } else if (s == "false" || s == "no" || s == "off") {
      **b = false;
    } else {
      return make_error(where + ": " + key + ": '" + s + "' is not true or false");
    }
  } else if (auto* s = std::get_if<std::string*>(&e.target)) {
    if (!n.IsScalar() && !n.IsNull()) return make_error(where + ": " + key + ": expected a string");
    const std::string v = n.IsNull() ? std::string() : n.Scalar();
    if (!e.choices.empty()) {
      bool found = false;
      std::string list;
      for (const auto& c : e.choices) {
        found |= (c == v);
        list += (list.empty() ? "" : ", ") + c;
      }
      if (!found)
        return make_error(where + ": " + key + ": '" + v + "' is not one of: " + list);
    }
    **s = v;
  } else if (auto* l = std::get_if<std::vector<double>*>(&e.target)) {
    if (!n.IsSequence()) return make_error(where + ": " + key + ": expected a list [a, b, ...]");
    if (n.size() < e.size_min || n.size() > e.size_max)
      return make_error(where + ": " + key + ": expected " +
                        (e.size_min == e.size_max ? std::to_string(e.size_min)
                                                  : std::to_string(e.size_min) + " to " +
                                                        std::to_string(e.size_max)) +
                        " values, got " + std::to_string(n.size()));
    std::vector<double> out;
    for (size_t k = 0; k < n.size(); ++k) {
      auto v = parse_number(n[k], key + "[" + std::to_string(k) + "]", where);
      if (!v) return v.error();
      if (*v < e.min || *v > e.max)
        return make_error(where + ": " + key + "[" + std::to_string(k) + "] = " +
                          format_double(*v) + " is out of range " + range_text(e.min, e.max));
      out.push_back(*v);
    }
    **l = std::move(out);
  } else if (auto* sl = std::get_if<std::vector<std::string>*>(&e.target)) {
    if (!n.IsSequence()) return make_error(where + ": " + key + ": expected a list [\"a\", ...]");
    if (n.size() < e.size_min || n.size() > e.size_max)
      return make_error(where + ": " + key + ": expected " + std::to_string(e.size_min) + " to " +
                        std::to_string(e.size_max) + " entries, got " + std::to_string(n.size()));
    std::vector<std::string> out;
    for (size_t k = 0; k < n.size(); ++k) {
      if (!n[k].IsScalar())
        return make_error(where + ": " + key + "[" + std::to_string(k) + "]: expected a string");
      out.push_back(n[k].Scalar());
    }
    **sl = std::move(out);
  }
  return {};
}

Result<void> ConfigSchema::load_node(const void* node_ptr, const std::string& prefix,
                                     const std::string& source) {
  const YAML::Node& node = *static_cast<const YAML::Node*>(node_ptr);
  if (node.IsNull()) return {};
  if (!node.IsMap())
    return make_error(where_of(source, node) + ": " + (prefix.empty() ? "top level" : prefix) +
                      ": expected a mapping of keys");
  for (const auto& kv : node) {
    const std::string name = kv.first.as<std::string>();
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const std::string where = where_of(source, kv.first);
    if (const Entry* e = find(key)) {
      if (auto r = assign(*e, &kv.second, where); !r) return r;
      continue;
    }
    // A section: some registered key starts with "key."
    bool is_section = false;
    for (const auto& e : entries_) is_section |= e.key.rfind(key + ".", 0) == 0;
    if (!is_section) return make_error(where + ": unknown key '" + key + "'");
    if (auto r = load_node(&kv.second, key, source); !r) return r;
  }
  return {};
}

Result<void> ConfigSchema::load_string(const std::string& yaml, const std::string& source_name) {
  try {
    const YAML::Node root = YAML::Load(yaml);
    return load_node(&root, "", source_name);
  } catch (const YAML::Exception& e) {
    return make_error(source_name + ":" + std::to_string(e.mark.line + 1) +
                      ": invalid YAML: " + e.msg);
  }
}

Result<void> ConfigSchema::load_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return make_error(file.string() + ": cannot open configuration file");
  std::stringstream ss;
  ss << in.rdbuf();
  return load_string(ss.str(), file.string());
}

Result<void> ConfigSchema::apply_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    return make_error("--set " + assignment + ": expected section.key=value");
  const std::string key = assignment.substr(0, eq);
  const Entry* e = find(key);
  if (!e) return make_error("--set: unknown key '" + key + "'");
  try {
    const YAML::Node value = YAML::Load(assignment.substr(eq + 1));
    return assign(*e, &value, "--set");
  } catch (const YAML::Exception& ex) {
    return make_error("--set " + key + ": invalid value: " + ex.msg);
  }
}

namespace {
std::string in_quotes(const std::string& s) { return "\"" + s + "\""; }

std::string value_text(const std::variant<double*, int*, bool*, std::string*, std::vector<double>*,
                                          std::vector<std::string>*>& t) {
  if (auto* d = std::get_if<double*>(&t)) return format_double(**d);
  if (auto* i = std::get_if<int*>(&t)) return std::to_string(**i);
  if (auto* b = std::get_if<bool*>(&t)) return **b ? "true" : "false";
  if (auto* s = std::get_if<std::string*>(&t)) return in_quotes(**s);
  if (auto* sl = std::get_if<std::vector<std::string>*>(&t)) {
    std::string out = "[";
    for (size_t k = 0; k < (*sl)->size(); ++k) out += (k ? ", " : "") + in_quotes((**sl)[k]);
    return out + "]";
  }
  const auto& l = *std::get<std::vector<double>*>(t);
  std::string out = "[";
  for (size_t k = 0; k < l.size(); ++k) out += (k ? ", " : "") + format_double(l[k]);
  return out + "]";
}
}  // namespace

std::vector<std::pair<std::string, std::string>> ConfigSchema::values() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& e : entries_) out.emplace_back(e.key, value_text(e.target));
  return out;
}

std::string ConfigSchema::to_yaml() const {
  std::ostringstream out;
  std::string section;
  for (const auto& e : entries_) {
    const auto dot = e.key.rfind('.');
    const std::string sec = dot == std::string::npos ? "" : e.key.substr(0, dot);
    const std::string leaf = dot == std::string::npos ? e.key : e.key.substr(dot + 1);
    if (sec != section) {
      // Only one level of sections is used by our schemas ("section.key").
      out << (section.empty() ? "" : "\n") << sec << ":\n";
      section = sec;
    }
    const std::string indent = sec.empty() ? "" : "  ";
    out << indent << "# " << e.doc;
    if (!e.unit.empty()) out << " [" << e.unit << "]";
    if (std::holds_alternative<double*>(e.target) || std::holds_alternative<int*>(e.target) ||
        std::holds_alternative<std::vector<double>*>(e.target))
      out << " range " << range_text(e.min, e.max);
    if (!e.choices.empty()) {
      out << " one of:";
      for (const auto& c : e.choices) out << " " << c;
    }
    out << "\n" << indent << leaf << ": " << value_text(e.target) << "\n";
  }
  return out.str();
}

std::string ConfigSchema::to_markdown() const {
  std::ostringstream out;
  out << "| key | default | range / choices | unit | meaning |\n|---|---|---|---|---|\n";
  for (const auto& e : entries_) {
    std::string range;
    if (std::holds_alternative<double*>(e.target) || std::holds_alternative<int*>(e.target) ||
        std::holds_alternative<std::vector<double>*>(e.target))
      range = range_text(e.min, e.max);
    for (const auto& c : e.choices) range += (range.empty() ? "" : ", ") + c;
    out << "| `" << e.key << "` | `" << value_text(e.target) << "` | " << range << " | " << e.unit
        << " | " << e.doc << " |\n";
  }
  return out.str();
}

}  // namespace headtrack
