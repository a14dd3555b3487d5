// libFuzzer: the control socket's request parser (daemon/control), fed any bytes.
#include <cstdint>
#include <string_view>

#include "daemon/control/control_command.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  (void)headtrack::daemon::parse_command(line);
  return 0;
}
