#include "core/sim/image.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "absl/strings/str_format.h"
#include "core/plane/geometry.h"

namespace astroconv {
namespace {

void PutU32(std::string& out, std::uint32_t v) {
  out += static_cast<char>((v >> 24) & 0xff);
  out += static_cast<char>((v >> 16) & 0xff);
  out += static_cast<char>((v >> 8) & 0xff);
  out += static_cast<char>(v & 0xff);
}

void Chunk(std::string& out, const char type[4], const std::string& data) {
  PutU32(out, static_cast<std::uint32_t>(data.size()));
  std::string body(type, 4);
  body += data;
  out += body;
  const uLong crc =
      crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()));
  PutU32(out, static_cast<std::uint32_t>(crc));
}

}  // namespace

Image::Image(int width, int height, Rgb background)
    : width_(width),
      height_(height),
      pixels_(static_cast<size_t>(width) * static_cast<size_t>(height), background) {}

void Image::Blend(int x, int y, Rgb c, double coverage) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_ || coverage <= 0.0) return;
  coverage = std::min(coverage, 1.0);
  Rgb& p = pixels_[static_cast<size_t>(y) * static_cast<size_t>(width_) + static_cast<size_t>(x)];
  auto mix = [coverage](std::uint8_t a, std::uint8_t b) {
    return static_cast<std::uint8_t>(std::lround(a + (b - a) * coverage));
  };
  p = {mix(p.r, c.r), mix(p.g, c.g), mix(p.b, c.b)};
}

void Image::Line(double x0, double y0, double x1, double y1, double width, Rgb color) {
  const double h = width / 2.0;
  const int xmin = static_cast<int>(std::floor(std::min(x0, x1) - h - 1));
  const int xmax = static_cast<int>(std::ceil(std::max(x0, x1) + h + 1));
  const int ymin = static_cast<int>(std::floor(std::min(y0, y1) - h - 1));
  const int ymax = static_cast<int>(std::ceil(std::max(y0, y1) + h + 1));
  const Segment s{{x0, y0}, {x1, y1}};
  for (int y = std::max(0, ymin); y <= std::min(height_ - 1, ymax); ++y) {
    for (int x = std::max(0, xmin); x <= std::min(width_ - 1, xmax); ++x) {
      const double d = std::sqrt(PointSegmentDistanceSq({x + 0.5, y + 0.5}, s));
      Blend(x, y, color, h + 0.5 - d);  // one pixel of anti-aliasing at the edge
    }
  }
}

void Image::Disc(double cx, double cy, double radius, Rgb color) {
  Line(cx, cy, cx, cy, 2.0 * radius, color);
}

void Image::Ring(double cx, double cy, double radius, double width, Rgb color) {
  const int r = static_cast<int>(std::ceil(radius + width + 1));
  for (int y = std::max(0, static_cast<int>(cy) - r);
       y <= std::min(height_ - 1, static_cast<int>(cy) + r); ++y) {
    for (int x = std::max(0, static_cast<int>(cx) - r);
         x <= std::min(width_ - 1, static_cast<int>(cx) + r); ++x) {
      const double d = std::abs(std::hypot(x + 0.5 - cx, y + 0.5 - cy) - radius);
      Blend(x, y, color, width / 2.0 + 0.5 - d);
    }
  }
}

void Image::FillRect(double x0, double y0, double x1, double y1, Rgb color) {
  if (x1 < x0) std::swap(x0, x1);
  if (y1 < y0) std::swap(y0, y1);
  for (int y = std::max(0, static_cast<int>(std::floor(y0)));
       y <= std::min(height_ - 1, static_cast<int>(std::ceil(y1))); ++y) {
    const double cy = std::min<double>(y + 1, y1) - std::max<double>(y, y0);
    for (int x = std::max(0, static_cast<int>(std::floor(x0)));
         x <= std::min(width_ - 1, static_cast<int>(std::ceil(x1))); ++x) {
      const double cx = std::min<double>(x + 1, x1) - std::max<double>(x, x0);
      if (cx > 0 && cy > 0) Blend(x, y, color, cx * cy);
    }
  }
}

std::string Image::EncodePng() const {
  std::string raw;
  raw.reserve(static_cast<size_t>(height_) * (1 + 3 * static_cast<size_t>(width_)));
  for (int y = 0; y < height_; ++y) {
    raw += '\0';  // filter type: none
    for (int x = 0; x < width_; ++x) {
      const Rgb p = at(x, y);
      raw += static_cast<char>(p.r);
      raw += static_cast<char>(p.g);
      raw += static_cast<char>(p.b);
    }
  }
  uLongf size = compressBound(static_cast<uLong>(raw.size()));
  std::string z(size, '\0');
  compress2(reinterpret_cast<Bytef*>(z.data()), &size, reinterpret_cast<const Bytef*>(raw.data()),
            static_cast<uLong>(raw.size()), 6);
  z.resize(size);
  std::string out("\x89PNG\r\n\x1a\n", 8);
  std::string ihdr;
  PutU32(ihdr, static_cast<std::uint32_t>(width_));
  PutU32(ihdr, static_cast<std::uint32_t>(height_));
  ihdr += '\x08';  // bit depth
  ihdr += '\x02';  // colour type: RGB
  ihdr += '\0';    // compression
  ihdr += '\0';    // filter
  ihdr += '\0';    // no interlace
  Chunk(out, "IHDR", ihdr);
  Chunk(out, "IDAT", z);
  Chunk(out, "IEND", "");
  return out;
}

absl::Status Image::WritePng(const std::string& path) const {
  std::ofstream f(path, std::ios::binary);
  if (!f) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
  const std::string png = EncodePng();
  f.write(png.data(), static_cast<std::streamsize>(png.size()));
  if (!f) return absl::DataLossError(absl::StrFormat("%s: write failed", path));
  return absl::OkStatus();
}

}  // namespace astroconv
