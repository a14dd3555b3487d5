// libFuzzer: RTMOCO scanner->tracker (and tracker->scanner) packet decoders in both byte orders.
#include <cstdlib>

#include "io/rtmoco/rtmoco_packet.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace headtrack::rtmoco;
  const std::span<const uint8_t> bytes(data, size);
  for (ByteOrder order : {ByteOrder::little, ByteOrder::big}) {
    auto s = decode_scanner_packet(bytes, order);
    if (s) {
      const auto again = encode_scanner_packet(*s, order);
      if (!std::equal(again.begin(), again.end(), data)) std::abort();  // lossless by design
    }
    (void)decode_tracker_packet(bytes, order);
  }
  return 0;
}
