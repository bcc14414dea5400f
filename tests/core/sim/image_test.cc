// core/sim/image.h: the PNG encoder.
#include "core/sim/image.h"

#include <zlib.h>

#include <cstdint>
#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace astroconv {
namespace {

std::uint32_t BigEndian(const std::string& s, size_t at) {
  return (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at])) << 24) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 1])) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 2])) << 8) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 3]));
}

// A PNG that a reader accepts: the signature, chunks with correct CRCs, an IHDR of the image's
// size (8-bit RGB), and IDAT data that inflates to the pixels, row by row.
TEST(Png, ChunksCrcsAndPixelsDecode) {
  Image img(5, 3, Rgb{10, 20, 30});
  img.Disc(2.5, 1.5, 1.0, Rgb{250, 0, 0});
  const std::string png = img.EncodePng();
  ASSERT_GE(png.size(), 8u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  size_t at = 8;
  std::string idat;
  std::vector<std::string> types;
  while (at + 12 <= png.size()) {
    const std::uint32_t length = BigEndian(png, at);
    const std::string type = png.substr(at + 4, 4);
    const std::string data = png.substr(at + 8, length);
    const std::uint32_t crc = BigEndian(png, at + 8 + length);
    uLong expect = crc32(0, reinterpret_cast<const Bytef*>(png.data() + at + 4), 4 + length);
    EXPECT_EQ(crc, expect) << type;
    types.push_back(type);
    if (type == "IHDR") {
      EXPECT_EQ(BigEndian(data, 0), 5u);
      EXPECT_EQ(BigEndian(data, 4), 3u);
      EXPECT_EQ(data[8], 8);  // bit depth
      EXPECT_EQ(data[9], 2);  // RGB
    }
    if (type == "IDAT") idat += data;
    at += 12 + length;
  }
  EXPECT_EQ(at, png.size());
  ASSERT_FALSE(types.empty());
  EXPECT_EQ(types.front(), "IHDR");
  EXPECT_EQ(types.back(), "IEND");
  std::vector<unsigned char> raw(3 * (1 + 5 * 3));
  uLongf raw_size = static_cast<uLongf>(raw.size());
  ASSERT_EQ(uncompress(raw.data(), &raw_size, reinterpret_cast<const Bytef*>(idat.data()),
                       static_cast<uLong>(idat.size())),
            Z_OK);
  ASSERT_EQ(raw_size, raw.size());
  for (int y = 0; y < 3; ++y) {
    const unsigned char* row = &raw[static_cast<size_t>(y) * 16];
    EXPECT_EQ(row[0], 0);  // filter: none
    for (int x = 0; x < 5; ++x) {
      const Rgb p = img.at(x, y);
      EXPECT_EQ(row[1 + 3 * x], p.r);
      EXPECT_EQ(row[2 + 3 * x], p.g);
      EXPECT_EQ(row[3 + 3 * x], p.b);
    }
  }
  EXPECT_EQ(img.at(0, 0).r, 10);
  EXPECT_GT(img.at(2, 1).r, 200);  // inside the disc
}

}  // namespace
}  // namespace astroconv
