// core/sim/scene.h: one picture, two files that show the same things.
#include "core/sim/scene.h"

#include <string>

#include "gtest/gtest.h"

namespace astroconv {
namespace {

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(Scene, ColoursParseAndPrint) {
  auto c = ParseColour("#a50026");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->r, 0xa5);
  EXPECT_EQ(c->g, 0x00);
  EXPECT_EQ(c->b, 0x26);
  EXPECT_EQ(ColourHex(*c), "#a50026");
  for (const char* bad : {"a50026", "#a5002", "#a5002g", "#a500261"})
    EXPECT_EQ(ParseColour(bad).status().code(), absl::StatusCode::kInvalidArgument) << bad;
}

TEST(Scene, TheSvgHasEveryItemAndTheTextEscaped) {
  Scene s(200, 100, {255, 255, 255});
  s.Line(0, 0, 10, 10, 2, {1, 2, 3});
  s.Disc(50, 50, 4, {0, 128, 0});
  s.Ring(50, 50, 8, 1.5, {255, 0, 0});
  s.Rect(10, 10, 20, 30, {0, 0, 255});
  s.Text(100, 50, 12, "rate <0.5> & more", {0, 0, 0}, true);
  const std::string svg = s.Svg();
  EXPECT_EQ(Count(svg, "<line "), 1);
  EXPECT_EQ(Count(svg, "<circle "), 2);
  EXPECT_EQ(Count(svg, "<rect "), 2);  // the background and the rectangle
  EXPECT_NE(svg.find("stroke=\"#010203\""), std::string::npos);
  EXPECT_NE(svg.find(">rate &lt;0.5&gt; &amp; more</text>"), std::string::npos);
  EXPECT_NE(svg.find("text-anchor=\"middle\""), std::string::npos);
}

// The raster draws the same texts (stroke font): ink where the text is, none elsewhere, and as
// wide as StrokeTextWidth says.
TEST(Scene, TheRasterDrawsTheText) {
  Scene s(300, 60, {255, 255, 255});
  s.Text(10, 40, 18, "P(CONVERGE) 0.75", {0, 0, 0});
  const Image img = s.Raster();
  int ink = 0, xmin = 1000, xmax = -1, ymin = 1000, ymax = -1;
  for (int y = 0; y < img.height(); ++y) {
    for (int x = 0; x < img.width(); ++x) {
      if (img.at(x, y).r < 128) {
        ++ink;
        xmin = std::min(xmin, x);
        xmax = std::max(xmax, x);
        ymin = std::min(ymin, y);
        ymax = std::max(ymax, y);
      }
    }
  }
  EXPECT_GT(ink, 300);
  const double width = StrokeTextWidth("P(CONVERGE) 0.75", 18);
  EXPECT_NEAR(xmin, 10, 3);
  EXPECT_NEAR(xmax, 10 + width, 4);
  EXPECT_NEAR(ymin, 40 - 18, 3);  // capital height above the baseline
  EXPECT_NEAR(ymax, 40, 3);
  // Lower case is drawn as capitals; an unknown character as '?'.
  Scene a(100, 40, {255, 255, 255}), b(100, 40, {255, 255, 255});
  a.Text(5, 30, 18, "ab~", {0, 0, 0});
  b.Text(5, 30, 18, "AB?", {0, 0, 0});
  EXPECT_EQ(a.Raster().EncodePng(), b.Raster().EncodePng());
}

TEST(Scene, FilesByExtension) {
  Scene s(20, 20, {255, 255, 255});
  s.Disc(10, 10, 5, {0, 0, 0});
  const std::string dir = testing::TempDir();
  EXPECT_TRUE(s.WriteFile(dir + "/scene.svg").ok());
  EXPECT_TRUE(s.WriteFile(dir + "/scene.png").ok());
  EXPECT_EQ(s.WriteFile(dir + "/scene.jpg").code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace astroconv
