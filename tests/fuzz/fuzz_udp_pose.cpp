// libFuzzer: the native pose datagram decoder (docs/protocol.md section 1) takes any bytes
// without crashing, and what it accepts re-encodes into a datagram it accepts again. Each input
// is also decoded with its CRC recomputed, so mutations reach the checks behind the CRC.
#include <cstdlib>
#include <vector>

#include "io/udp/crc32.hpp"
#include "io/udp/datagram.hpp"
#include "io/udp/wire.hpp"

namespace {

void check(std::span<const uint8_t> bytes) {
  using namespace headtrack;
  auto pose = udp::decode_pose(bytes);
  if (!pose) return;
  const auto again = udp::decode_pose(udp::encode_pose(*pose));
  if (!again || again->sequence != pose->sequence || again->t_mm != pose->t_mm) std::abort();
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
