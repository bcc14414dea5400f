// A small RGB raster canvas with anti-aliased thick lines and discs, and a PNG encoder (zlib),
// for the pictures `astroconv render` draws. Coordinates are pixels, y pointing down.
#ifndef ASTROCONV_CORE_SIM_IMAGE_H_
#define ASTROCONV_CORE_SIM_IMAGE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace astroconv {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

class Image {
 public:
  Image(int width, int height, Rgb background);

  int width() const { return width_; }
  int height() const { return height_; }
  Rgb at(int x, int y) const {
    return pixels_[static_cast<size_t>(y) * static_cast<size_t>(width_) + static_cast<size_t>(x)];
  }

  // A line of the given width with round caps, blended over the image.
  void Line(double x0, double y0, double x1, double y1, double width, Rgb color);
  // A filled disc.
  void Disc(double cx, double cy, double radius, Rgb color);
  // A circle outline of the given line width.
  void Ring(double cx, double cy, double radius, double width, Rgb color);
  // A filled axis-aligned rectangle [x0, x1) x [y0, y1), edges anti-aliased by coverage.
  void FillRect(double x0, double y0, double x1, double y1, Rgb color);

  // PNG file bytes (8-bit RGB).
  std::string EncodePng() const;
  absl::Status WritePng(const std::string& path) const;

 private:
  void Blend(int x, int y, Rgb c, double coverage);

  int width_;
  int height_;
  std::vector<Rgb> pixels_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_SIM_IMAGE_H_
