// libFuzzer: the native event datagram decoder (docs/protocol.md section 2), as-is and with the
// CRC recomputed so that mutations reach the checks behind it.
#include <cstdlib>
#include <vector>

#include "io/udp/crc32.hpp"
#include "io/udp/datagram.hpp"
#include "io/udp/wire.hpp"

namespace {

void check(std::span<const uint8_t> bytes) {
  using namespace headtrack;
  (void)udp::classify(bytes);
  auto event = udp::decode_event(bytes);
  if (!event) return;
  if (event->text.size() > udp::kEventTextSize) std::abort();
  const auto again = udp::decode_event(udp::encode_event(*event));
  if (!again || again->text != event->text || again->value != event->value) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  check(std::span<const uint8_t>(data, size));
  if (size >= 8) {
    std::vector<uint8_t> fixed(data, data + size);
    headtrack::wire::put_u32(fixed.data() + size - 4, headtrack::wire::crc32(fixed.data(), size - 4));
    check(fixed);
  }
  return 0;
}
