// CRC-32 as in IEEE 802.3 / zlib / PNG (reflected polynomial 0xEDB88320, initial value and final
// XOR 0xFFFFFFFF): crc32("123456789") = 0xCBF43926. Every language's standard library has it
// (Python zlib.crc32, Java CRC32), which is why the datagrams use it.
#pragma once

#include <cstddef>
#include <cstdint>

namespace headtrack::wire {

uint32_t crc32(const uint8_t* data, size_t size);

}  // namespace headtrack::wire
