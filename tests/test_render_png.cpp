// The minimal PNG writer (host/png.h): known-answer CRC-32 and Adler-32, and files decoded here
// with an independent reader: signature, chunk order, every chunk's CRC (a bitwise CRC, not the
// writer's table), the IHDR fields, the zlib header, stored deflate blocks (LEN / NLEN, BFINAL
// only on the last), the Adler-32 trailer, and the pixels back byte for byte, for images that fit
// one stored block and images that need several.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "host/png.h"

namespace aerobatch {
namespace {

uint32_t bitwise_crc32(const uint8_t* p, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

uint32_t be32(const uint8_t* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | p[3];
}

struct Decoded {
  uint32_t width = 0, height = 0;
  int bit_depth = 0, colour_type = 0;
  std::vector<uint8_t> raw;  // the inflated scanlines, filter bytes included
  int blocks = 0;
};

// Fails the test (and returns what it has) on any malformed part.
Decoded decode(const std::vector<uint8_t>& png) {
  Decoded d;
  const uint8_t signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  EXPECT_TRUE(png.size() > 8 && std::equal(signature, signature + 8, png.begin()));
  size_t at = 8;
  std::vector<std::string> order;
  std::vector<uint8_t> idat;
  while (at + 12 <= png.size()) {
    const uint32_t len = be32(&png[at]);
    const std::string type(png.begin() + ptrdiff_t(at + 4), png.begin() + ptrdiff_t(at + 8));
    EXPECT_LE(at + 12 + len, png.size());
    const uint32_t crc = be32(&png[at + 8 + len]);
    EXPECT_EQ(crc, bitwise_crc32(&png[at + 4], 4 + len)) << type;
    const uint8_t* data = &png[at + 8];
    if (type == "IHDR") {
      EXPECT_EQ(len, 13u);
      d.width = be32(data);
      d.height = be32(data + 4);
      d.bit_depth = data[8];
      d.colour_type = data[9];
      EXPECT_EQ(data[10], 0);  // deflate
      EXPECT_EQ(data[11], 0);  // filter method 0
      EXPECT_EQ(data[12], 0);  // not interlaced
    }
    if (type == "IDAT") idat.insert(idat.end(), data, data + len);
    order.push_back(type);
    at += 12 + len;
  }
  EXPECT_EQ(at, png.size()) << "trailing bytes";
  EXPECT_EQ(order, (std::vector<std::string>{"IHDR", "IDAT", "IEND"}));
  // zlib: header, stored blocks, Adler-32
  EXPECT_GE(idat.size(), 6u);
  if (idat.size() < 6) return d;
  EXPECT_EQ(idat[0] & 0x0F, 8);  // deflate
  EXPECT_EQ((idat[0] * 256 + idat[1]) % 31, 0);
  EXPECT_EQ(idat[1] & 0x20, 0);  // no preset dictionary
  size_t p = 2;
  bool final_block = false;
  while (!final_block && p + 5 <= idat.size()) {
    const uint8_t header = idat[p];
    final_block = header & 1;
    EXPECT_EQ((header >> 1) & 3, 0) << "not a stored block";
    const uint32_t len = idat[p + 1] | (uint32_t(idat[p + 2]) << 8);
    const uint32_t nlen = idat[p + 3] | (uint32_t(idat[p + 4]) << 8);
    EXPECT_EQ(len ^ 0xFFFFu, nlen);
    EXPECT_LE(p + 5 + len, idat.size());
    d.raw.insert(d.raw.end(), idat.begin() + ptrdiff_t(p + 5),
                 idat.begin() + ptrdiff_t(p + 5 + len));
    p += 5 + len;
    ++d.blocks;
  }
  EXPECT_TRUE(final_block);
  EXPECT_EQ(p + 4, idat.size());
  // Adler-32, computed here from its definition
  uint32_t a = 1, b = 0;
  for (uint8_t byte : d.raw) {
    a = (a + byte) % 65521u;
    b = (b + a) % 65521u;
  }
  if (p + 4 <= idat.size()) {
    EXPECT_EQ(be32(&idat[p]), (b << 16) | a);
  }
  return d;
}

TEST(RenderPng, ChecksumsKnownAnswers) {
  const std::string digits = "123456789", wiki = "Wikipedia";
  const auto bytes = [](const std::string& s) {
    return reinterpret_cast<const uint8_t*>(s.data());
  };
  EXPECT_EQ(crc32_update(0, bytes(digits), digits.size()), 0xCBF43926u);
  EXPECT_EQ(adler32_update(1, bytes(wiki), wiki.size()), 0x11E60398u);
  // continuing a checksum equals taking it in one go
  EXPECT_EQ(crc32_update(crc32_update(0, bytes(digits), 4), bytes(digits) + 4, 5), 0xCBF43926u);
  EXPECT_EQ(adler32_update(adler32_update(1, bytes(wiki), 3), bytes(wiki) + 3, 6), 0x11E60398u);
}

TEST(RenderPng, DecodesBackToThePixels) {
  std::mt19937 rng(5);
  struct Case {
    int w, h, channels;
  };
  // 1x1, one block; 300x100 RGB (90300 raw bytes: two blocks); 256x256 grey (65792: two blocks,
  // the first exactly full)
  for (const Case c : {Case{1, 1, 3}, Case{7, 3, 1}, Case{300, 100, 3}, Case{256, 256, 1}}) {
    std::vector<uint8_t> pixels(size_t(c.w) * c.h * c.channels);
    for (auto& p : pixels) p = uint8_t(rng());
    const Decoded d = decode(encode_png(c.w, c.h, c.channels, pixels));
    EXPECT_EQ(d.width, uint32_t(c.w));
    EXPECT_EQ(d.height, uint32_t(c.h));
    EXPECT_EQ(d.bit_depth, 8);
    EXPECT_EQ(d.colour_type, c.channels == 3 ? 2 : 0);
    const size_t row = size_t(c.w) * c.channels;
    ASSERT_EQ(d.raw.size(), (row + 1) * size_t(c.h));
    EXPECT_EQ(d.blocks, int((d.raw.size() + 65534) / 65535));
    for (int y = 0; y < c.h; ++y) {
      EXPECT_EQ(d.raw[size_t(y) * (row + 1)], 0) << "filter byte of row " << y;
      EXPECT_TRUE(std::equal(pixels.begin() + ptrdiff_t(row * y),
                             pixels.begin() + ptrdiff_t(row * (y + 1)),
                             d.raw.begin() + ptrdiff_t(size_t(y) * (row + 1) + 1)))
          << "row " << y;
    }
  }
}

TEST(RenderPng, WritesTheFileAndRefusesBadInput) {
  const std::string path = ::testing::TempDir() + "/aerobatch_render_png_test.png";
  const std::vector<uint8_t> pixels(4 * 2 * 3, 200);
  write_png(path, 4, 2, 3, pixels);
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  EXPECT_EQ(bytes, encode_png(4, 2, 3, pixels));
  std::remove(path.c_str());
  EXPECT_THROW(encode_png(0, 2, 3, pixels), std::invalid_argument);
  EXPECT_THROW(encode_png(4, 2, 2, pixels), std::invalid_argument);
  EXPECT_THROW(encode_png(4, 3, 3, pixels), std::invalid_argument);
  EXPECT_THROW(write_png(::testing::TempDir() + "/no/such/folder/x.png", 4, 2, 3, pixels),
               std::runtime_error);
}

}  // namespace
}  // namespace aerobatch
