// A minimal PNG writer: 8-bit RGB or greyscale, no filtering, the zlib stream made of stored
// (uncompressed) deflate blocks. Bigger files than a compressing encoder, but no dependency and
// a few dozen lines that are easy to check (tests/test_render_png.cpp decodes them).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace aerobatch {

// CRC-32 as PNG and zlib's crc32 define it (reflected polynomial 0xEDB88320), of `bytes`
// continued from `crc` (0 to start).
uint32_t crc32_update(uint32_t crc, const uint8_t* bytes, size_t n);
// Adler-32 as zlib defines it, of `bytes` continued from `adler` (1 to start).
uint32_t adler32_update(uint32_t adler, const uint8_t* bytes, size_t n);

// The PNG file's bytes. pixels: height rows of width * channels bytes, top row first; channels 1
// (greyscale) or 3 (RGB). Throws std::invalid_argument for a bad size or channel count.
std::vector<uint8_t> encode_png(int32_t width, int32_t height, int channels,
                                const std::vector<uint8_t>& pixels);

// Writes encode_png(...) to exactly `path` (the caller picks temporary names; see AtomicFileSet).
// Throws std::runtime_error naming the path on I/O failure.
void write_png(const std::string& path, int32_t width, int32_t height, int channels,
               const std::vector<uint8_t>& pixels);

}  // namespace aerobatch
