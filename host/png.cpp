#include "host/png.h"

#include <array>
#include <fstream>
#include <stdexcept>

namespace aerobatch {

namespace {

const std::array<uint32_t, 256>& crc_table() {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t n = 0; n < 256; ++n) {
      uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  return table;
}

void put_u32_be(std::vector<uint8_t>& out, uint32_t v) {
  out.push_back(uint8_t(v >> 24));
  out.push_back(uint8_t(v >> 16));
  out.push_back(uint8_t(v >> 8));
  out.push_back(uint8_t(v));
}

// length, type, data, CRC of type + data
void put_chunk(std::vector<uint8_t>& out, const char type[4], const std::vector<uint8_t>& data) {
  put_u32_be(out, uint32_t(data.size()));
  const size_t type_at = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data.begin(), data.end());
  put_u32_be(out, crc32_update(0, out.data() + type_at, 4 + data.size()));
}

}  // namespace

uint32_t crc32_update(uint32_t crc, const uint8_t* bytes, size_t n) {
  const std::array<uint32_t, 256>& t = crc_table();
  uint32_t c = crc ^ 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) c = t[(c ^ bytes[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

uint32_t adler32_update(uint32_t adler, const uint8_t* bytes, size_t n) {
  constexpr uint32_t kMod = 65521u;
  uint32_t a = adler & 0xFFFFu, b = adler >> 16;
  for (size_t i = 0; i < n; ++i) {
    a = (a + bytes[i]) % kMod;
    b = (b + a) % kMod;
  }
  return (b << 16) | a;
}

std::vector<uint8_t> encode_png(int32_t width, int32_t height, int channels,
                                const std::vector<uint8_t>& pixels) {
  if (width < 1 || height < 1 || (channels != 1 && channels != 3))
    throw std::invalid_argument("encode_png: width and height >= 1, channels 1 or 3");
  const size_t row_bytes = size_t(width) * size_t(channels);
  if (pixels.size() != row_bytes * size_t(height))
    throw std::invalid_argument("encode_png: pixels must hold height * width * channels bytes");

  // raw scanlines: filter type 0 (none) before each row
  std::vector<uint8_t> raw;
  raw.reserve((row_bytes + 1) * size_t(height));
  for (int32_t y = 0; y < height; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), pixels.begin() + ptrdiff_t(row_bytes * size_t(y)),
               pixels.begin() + ptrdiff_t(row_bytes * size_t(y + 1)));
  }

  // zlib: CMF 0x78 (deflate, 32 KiB window), FLG 0x01 (no dictionary, (CMF*256+FLG) % 31 == 0),
  // stored blocks of at most 65535 bytes (BFINAL on the last), Adler-32 of the raw bytes
  std::vector<uint8_t> z{0x78, 0x01};
  size_t at = 0;
  do {
    const size_t len = raw.size() - at < 65535 ? raw.size() - at : 65535;
    const bool final_block = at + len == raw.size();
    z.push_back(final_block ? 1 : 0);  // BFINAL, BTYPE 00 (stored), padded to the byte
    z.push_back(uint8_t(len));
    z.push_back(uint8_t(len >> 8));
    z.push_back(uint8_t(~len));
    z.push_back(uint8_t(~len >> 8));
    z.insert(z.end(), raw.begin() + ptrdiff_t(at), raw.begin() + ptrdiff_t(at + len));
    at += len;
  } while (at < raw.size());
  put_u32_be(z, adler32_update(1, raw.data(), raw.size()));

  std::vector<uint8_t> png{0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<uint8_t> ihdr;
  put_u32_be(ihdr, uint32_t(width));
  put_u32_be(ihdr, uint32_t(height));
  ihdr.push_back(8);                      // bit depth
  ihdr.push_back(channels == 3 ? 2 : 0);  // colour type: truecolour or greyscale
  ihdr.push_back(0);                      // compression: deflate
  ihdr.push_back(0);                      // filter method 0
  ihdr.push_back(0);                      // no interlace
  put_chunk(png, "IHDR", ihdr);
  put_chunk(png, "IDAT", z);
  put_chunk(png, "IEND", {});
  return png;
}

void write_png(const std::string& path, int32_t width, int32_t height, int channels,
               const std::vector<uint8_t>& pixels) {
  const std::vector<uint8_t> bytes = encode_png(width, height, channels, pixels);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (out) out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path);
}

}  // namespace aerobatch
