// Status formatting: tolerant of missing fields, one fact per line, fixed label column.
#include "daemon/ctl/status_format.hpp"

#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

namespace headtrack::ctl {
namespace {

using nlohmann::json;
constexpr const char* kNa = "n/a";

const json* field(const json& object, const char* key) {
  if (!object.is_object()) return nullptr;
  auto it = object.find(key);
  if (it == object.end() || it->is_null()) return nullptr;
  return &*it;
}

std::optional<double> number(const json& object, const char* key) {
  const json* value = field(object, key);
  if (value == nullptr || !value->is_number()) return std::nullopt;
  return value->get<double>();
}

std::optional<std::string> text(const json& object, const char* key) {
  const json* value = field(object, key);
  if (value == nullptr) return std::nullopt;
  if (value->is_string()) return value->get<std::string>();
  if (value->is_number() || value->is_boolean()) return value->dump();
  return std::nullopt;
}

std::string fixed(std::optional<double> value, int decimals, const char* unit = "") {
  if (!value) return kNa;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f%s", decimals, *value, unit);
  return buf;
}

std::string count(std::optional<double> value) { return fixed(value, 0); }

std::string duration(std::optional<double> seconds) {
  if (!seconds || *seconds < 0) return kNa;
  const auto total = static_cast<long long>(*seconds);
  char buf[64];
  if (total < 60) {
    std::snprintf(buf, sizeof buf, "%lld s", total);
  } else if (total < 3600) {
    std::snprintf(buf, sizeof buf, "%lld min %02lld s", total / 60, total % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%lld h %02lld min", total / 3600, (total / 60) % 60);
  }
  return buf;
}

void line(std::ostringstream& out, const std::string& label, const std::string& value) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%-12s", label.c_str());
  out << buf << value << '\n';
}

void flatten(const json& value, const std::string& prefix, std::ostringstream& out) {
  if (value.is_object()) {
    for (const auto& [key, child] : value.items()) {
      if (prefix.empty() && key == "ok") continue;
      flatten(child, prefix.empty() ? key : prefix + "." + key, out);
    }
  } else if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i) {
      flatten(value[i], prefix + "[" + std::to_string(i) + "]", out);
    }
  } else {
    const std::string shown = value.is_string() ? value.get<std::string>() : value.dump();
    char buf[64];
    std::snprintf(buf, sizeof buf, "%-40s ", prefix.c_str());
    out << buf << shown << '\n';
  }
}

}  // namespace

std::string format_bytes(double bytes) {
  static const char* const units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  int unit = 0;
  while (bytes >= 1024.0 && unit < 4) {
    bytes /= 1024.0;
    ++unit;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, unit == 0 ? "%.0f %s" : "%.1f %s", bytes, units[unit]);
  return buf;
}

std::string format_status(const json& status) {
  std::ostringstream out;
  line(out, "state", text(status, "state").value_or(kNa));
  line(out, "uptime", duration(number(status, "uptime_s")));
  line(out, "fps", fixed(number(status, "fps"), 1));
  line(out, "tracked", fixed(number(status, "tracked_percent"), 1, " %"));

  const json* latency = field(status, "latency_ms");
  const json empty = json::object();
  const json& lat = latency != nullptr ? *latency : empty;
  line(out, "latency", "p50 " + fixed(number(lat, "p50"), 1, " ms") + "   p99 " +
                           fixed(number(lat, "p99"), 1, " ms"));

  std::string frames = "in " + count(number(status, "frames_in")) + "   poses out " +
                       count(number(status, "poses_out"));
  if (const json* dropped = field(status, "dropped"); dropped != nullptr && dropped->is_object()) {
    double total = 0;
    std::string parts;
    for (const auto& [stage, n] : dropped->items()) {
      if (!n.is_number()) continue;
      total += n.get<double>();
      if (n.get<double>() > 0) parts += (parts.empty() ? "" : ", ") + stage + " " + n.dump();
    }
    frames += "   dropped " + count(total);
    if (!parts.empty()) frames += " (" + parts + ")";
  }
  line(out, "frames", frames);

  const json* cameras = field(status, "cameras");
  if (cameras != nullptr && cameras->is_array()) {
    line(out, "cameras", std::to_string(cameras->size()));
    for (const json& camera : *cameras) {
      std::string row = fixed(number(camera, "fps"), 1, " fps");
      const auto errors = number(camera, "errors");
      row += "   " + count(errors) + (errors && *errors == 1 ? " error" : " errors");
      if (auto state = text(camera, "state")) row += "   " + *state;
      line(out, "  " + text(camera, "name").value_or("?"), row);
    }
  } else {
    line(out, "cameras", kNa);
  }

  line(out, "reference", text(status, "reference_id").value_or(kNa) + "   database " +
                             count(number(status, "database_size")) + " landmarks");

  const json* recording = field(status, "recording");
  if (recording != nullptr && recording->is_object()) {
    const json* active = field(*recording, "active");
    if (active != nullptr && active->is_boolean() && active->get<bool>()) {
      const auto bytes = number(*recording, "bytes");
      line(out, "recording", "on   " + text(*recording, "dir").value_or(kNa) + " (" +
                                 count(number(*recording, "frames")) + " frames, " +
                                 count(number(*recording, "dropped")) + " dropped, " +
                                 (bytes ? format_bytes(*bytes) : std::string(kNa)) + ")");
    } else {
      line(out, "recording", "off");
    }
  } else {
    line(out, "recording", kNa);
  }
  const auto last_error = text(status, "last_error");
  line(out, "last error", last_error && !last_error->empty() ? *last_error : "none");
  return out.str();
}

std::string format_stats(const json& stats) {
  std::ostringstream out;
  flatten(stats, "", out);
  return out.str();
}

}  // namespace headtrack::ctl
