// libFuzzer: the configuration schema's YAML loader and --set parser, with one key of every type.
#include <cstdint>
#include <string>

#include "config/config_schema.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace headtrack;
  double d = 1;
  int i = 2;
  bool b = false;
  std::string s = "a", c = "x";
  std::vector<double> l{0, 0, 0, 0};
  std::vector<std::string> sl{"h:1"};
  ConfigSchema schema;
  schema.add("sec.d", &d, -10, 10, "mm", "a double");
  schema.add("sec.i", &i, 0, 100, "", "an int");
  schema.add("sec.b", &b, "a bool");
  schema.add("sec.s", &s, {}, "a string");
  schema.add("other.c", &c, {"x", "y"}, "a choice");
  schema.add("other.l", &l, -5, 5, 4, 8, "px", "a list");
  schema.add("other.sl", &sl, 0, 4, "a string list");
  const std::string text(reinterpret_cast<const char*>(data), size);
  (void)schema.load_string(text, "fuzz.yaml");
  (void)schema.apply_override(text);
  (void)schema.to_yaml();
  return 0;
}
