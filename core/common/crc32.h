#pragma once
// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), as zlib and PNG use: checksums of stored
// landmark blobs and map-bundle nodes.
#include <cstddef>
#include <cstdint>

namespace dub4 {

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

}  // namespace dub4
