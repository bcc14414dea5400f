// A picture described once and drawn twice: a list of shapes and texts in pixel coordinates (y
// down) that renders to an SVG document or to a raster Image (PNG), so that the two files of the
// same picture show the same things. Texts in the raster use a small built-in stroke font
// (capitals, digits, punctuation; lower case drawn as capitals).
#ifndef ASTROCONV_CORE_SIM_SCENE_H_
#define ASTROCONV_CORE_SIM_SCENE_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/sim/image.h"

namespace astroconv {

// "#rrggbb". Error: INVALID_ARGUMENT.
absl::StatusOr<Rgb> ParseColour(std::string_view text);
std::string ColourHex(Rgb c);

struct SceneItem {
  enum class Kind { kLine, kDisc, kRing, kRect, kText };
  Kind kind = Kind::kLine;
  double x0 = 0, y0 = 0;  // line start; disc, ring centre; rect top-left; text anchor (baseline)
  double x1 = 0, y1 = 0;  // line end; rect bottom-right
  double size = 1;        // line and ring width; disc and ring radius in r; text height
  double r = 0;
  Rgb colour;
  std::string text;
  bool centred = false;  // text anchored at its middle (else at its start)
};

class Scene {
 public:
  Scene(int width, int height, Rgb background)
      : width_(width), height_(height), background_(background) {}

  void Line(double x0, double y0, double x1, double y1, double width, Rgb c);
  void Disc(double cx, double cy, double radius, Rgb c);
  void Ring(double cx, double cy, double radius, double width, Rgb c);
  void Rect(double x0, double y0, double x1, double y1, Rgb c);
  // `height`: of a capital letter, in pixels; y is the baseline.
  void Text(double x, double y, double height, std::string text, Rgb c, bool centred = false);

  int width() const { return width_; }
  int height() const { return height_; }
  const std::vector<SceneItem>& items() const { return items_; }

  std::string Svg() const;
  Image Raster() const;
  // .svg or .png by the extension. Error: INVALID_ARGUMENT for another, or the file system's.
  absl::Status WriteFile(const std::string& path) const;

 private:
  int width_, height_;
  Rgb background_;
  std::vector<SceneItem> items_;
};

// The stroke font's advance of `text` at capital height `height` (pixels): what Raster draws.
double StrokeTextWidth(std::string_view text, double height);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_SIM_SCENE_H_
