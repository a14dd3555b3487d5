// libFuzzer: the OpenIGTLink server's incoming-message reader, fed in random chunk sizes.
#include <cstdint>

#include "io/igtl/igtl_wire.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace headtrack::igtl_wire;
  if (size < 1) return 0;
  const size_t chunk = 1 + data[0] % 97;  // first byte picks the fragmentation
  Reader reader;
  Message msg;
  const uint8_t* p = data + 1;
  const uint8_t* end = data + size;
  while (p < end) {
    const uint8_t* stop = p + chunk < end ? p + chunk : end;
    for (;;) {
      const auto step = reader.next(p, stop, msg);
      if (step == Reader::Step::fatal) return 0;
      if (step == Reader::Step::need_more) break;
    }
  }
  return 0;
}
