// Control command parser: strict, so that a typo never triggers a different action.
#include "daemon/control/control_command.hpp"

#include <cstdio>

namespace headtrack::daemon {
namespace {

std::string describe_byte(unsigned char byte, std::size_t offset) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "non-printable byte 0x%02x at offset %zu", byte, offset);
  return buf;
}

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t begin = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > begin) words.push_back(line.substr(begin, i - begin));
  }
  return words;
}

Result<ControlCommand> with_path(ControlVerb verb, std::string_view usage,
                                 const std::vector<std::string_view>& args, bool required) {
  if (args.empty() && required) {
    return make_error(std::string(verb_name(verb)) + ": missing argument; usage: " +
                      std::string(usage));
  }
  if (args.size() > 1) {
    return make_error(std::string(verb_name(verb)) + ": unexpected argument '" +
                      std::string(args[1]) + "'; usage: " + std::string(usage));
  }
  ControlCommand command{verb, std::nullopt};
  if (!args.empty()) {
    if (args[0].front() != '/') {
      return make_error(std::string(verb_name(verb)) + ": path '" + std::string(args[0]) +
                        "' must be absolute");
    }
    command.path = std::string(args[0]);
  }
  return command;
}

Result<ControlCommand> no_args(ControlVerb verb, const std::vector<std::string_view>& args) {
  if (!args.empty()) {
    return make_error(std::string(verb_name(verb)) + ": unexpected argument '" +
                      std::string(args[0]) + "'");
  }
  return ControlCommand{verb, std::nullopt};
}

}  // namespace

std::string_view verb_name(ControlVerb verb) {
  switch (verb) {
    case ControlVerb::status: return "status";
    case ControlVerb::stats: return "stats";
    case ControlVerb::reset_reference: return "reset-reference";
    case ControlVerb::db_save: return "db save";
    case ControlVerb::db_load: return "db load";
    case ControlVerb::record_start: return "record start";
    case ControlVerb::record_stop: return "record stop";
    case ControlVerb::ping: return "ping";
    case ControlVerb::help: return "help";
  }
  return "?";
}

std::vector<std::string> command_usage() {
  return {"status              state, rates, latency, cameras, recording",
          "stats               detailed pipeline counters",
          "reset-reference     make the current head pose the new reference",
          "db save FILE        save the landmark database (absolute path)",
          "db load FILE        load a landmark database (absolute path)",
          "record start [DIR]  record raw frames (absolute path; default from config)",
          "record stop         stop recording",
          "ping                liveness check",
          "help                this list"};
}

Result<ControlCommand> parse_command(std::string_view line) {
  if (line.size() > kMaxCommandBytes) return make_error("command too long");
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  for (std::size_t i = 0; i < line.size(); ++i) {
    const auto byte = static_cast<unsigned char>(line[i]);
    if (byte == '\t') continue;
    if (byte < 0x20 || byte > 0x7e) return make_error(describe_byte(byte, i));
  }
  auto words = split_words(line);
  if (words.empty()) return make_error("empty command; send 'help' for the list");
  const std::string_view verb = words[0];
  std::vector<std::string_view> args(words.begin() + 1, words.end());

  if (verb == "status") return no_args(ControlVerb::status, args);
  if (verb == "stats") return no_args(ControlVerb::stats, args);
  if (verb == "reset-reference") return no_args(ControlVerb::reset_reference, args);
  if (verb == "ping") return no_args(ControlVerb::ping, args);
  if (verb == "help") return no_args(ControlVerb::help, args);
  if (verb == "db" || verb == "record") {
    if (args.empty()) {
      return make_error(std::string(verb) + ": missing sub-command (" +
                        (verb == "db" ? "save FILE | load FILE" : "start [DIR] | stop") + ")");
    }
    const std::string_view sub = args[0];
    std::vector<std::string_view> rest(args.begin() + 1, args.end());
    if (verb == "db" && sub == "save") return with_path(ControlVerb::db_save, "db save FILE", rest, true);
    if (verb == "db" && sub == "load") return with_path(ControlVerb::db_load, "db load FILE", rest, true);
    if (verb == "record" && sub == "start") {
      return with_path(ControlVerb::record_start, "record start [DIR]", rest, false);
    }
    if (verb == "record" && sub == "stop") return no_args(ControlVerb::record_stop, rest);
    return make_error(std::string(verb) + ": unknown sub-command '" + std::string(sub) + "'");
  }
  return make_error("unknown command '" + std::string(verb) + "'; send 'help' for the list");
}

}  // namespace headtrack::daemon
