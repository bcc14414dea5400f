// client/prediction_map.h: the map draws what the description says, from the server's answers.
#include "client/prediction_map.h"

#include <string>

#include "gtest/gtest.h"

namespace astroconv::client {
namespace {

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(MapStyle, TheBuiltInDescriptionParses) {
  auto s = ParseBuiltInMapStyle();
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->colour_scale, "P(converge)");
  ASSERT_GE(s->colour_stops.size(), 2u);
  EXPECT_EQ(s->colour_stops.front().first, 0.0);
  EXPECT_EQ(s->colour_stops.back().first, 1.0);
  // The scale's ends are its first and last stops; between two stops, linear.
  EXPECT_EQ(ColourHex(s->ScaleColour(0.0)), ColourHex(s->colour_stops.front().second));
  EXPECT_EQ(ColourHex(s->ScaleColour(1.5)), ColourHex(s->colour_stops.back().second));
}

TEST(MapStyle, BadDescriptionsNameTheProblem) {
  EXPECT_NE(ParseMapStyle("title = x\nno equals sign\n").status().message().find("line 2"),
            std::string::npos);
  EXPECT_NE(ParseMapStyle("title = x\n").status().message().find("'colour_scale' missing"),
            std::string::npos);
  auto good = ParseBuiltInMapStyle();
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(FillFields("{a} and {b}, {a}", {{"a", "1"}, {"b", "{a}"}}), "1 and {a}, 1");
}

TEST(PredictionMap, DrawsTargetsRingsBasesFiducialsTitleAndLegend) {
  v1::ModelInfo info;
  info.set_layout("hex-3");
  info.set_robots(3);
  info.set_max_reach_mm(22.4);
  for (int i = 0; i < 3; ++i) {
    v1::RobotBase* b = info.add_bases();
    b->set_robot_id(i);
    b->set_x_mm(22.4 * i);
  }
  v1::FiducialPoint* f = info.add_fiducials();
  f->set_name("F0");
  f->set_x_mm(-22.4);
  v1::PredictResponse r;
  r.set_label("cand");
  r.set_predicted_convergence_rate(0.5);
  r.set_predicted_converging(1);
  r.set_robots_total(2);
  r.mutable_bundle()->set_bundle_id("abc123");
  for (int i = 0; i < 3; ++i) {
    v1::RobotPrediction* p = r.add_robots();
    p->set_robot_id(i);
    p->set_x_mm(22.4 * i + 10);
    p->set_y_mm(5);
    p->set_probability(i == 0 ? 0.9 : 0.2);
    p->set_converges(i == 0);
    p->set_offline(i == 2);
  }
  const MapStyle& st = BuiltInMapStyle();
  const Scene map = PredictionMap(info, r, st, 800);
  const std::string svg = map.Svg();
  EXPECT_NE(svg.find(">cand: predicted rate 0.500 (1 of 2 robots converge), bundle abc123</text>"),
            std::string::npos);
  EXPECT_NE(svg.find(">P(converge)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">predicted not to converge (1)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">offline robot (1)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">fiducial</text>"), std::string::npos);
  EXPECT_NE(svg.find(">robot base</text>"), std::string::npos);
  // Each moving target in its probability's colour; the stuck one ringed; the offline one a
  // square in the offline colour.
  EXPECT_EQ(Count(svg, "fill=\"" + ColourHex(st.ScaleColour(0.9)) + "\""), 1);
  EXPECT_GE(Count(svg, "fill=\"" + ColourHex(st.ScaleColour(0.2)) + "\""), 1);
  EXPECT_EQ(Count(svg, "fill=\"none\" stroke=\"" + ColourHex(st.stuck_colour) + "\""), 2);
  EXPECT_EQ(Count(svg, "<rect") - 1 - 100, 2);  // background, colour bar; offline + legend
  EXPECT_EQ(Count(svg, "stroke=\"" + ColourHex(st.fiducial_colour) + "\""), 4);  // 2 crosses
  // The PNG is the same scene.
  const Image img = map.Raster();
  EXPECT_EQ(img.width(), 800);
  int offline_pixels = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x)
      offline_pixels += ColourHex(img.at(x, y)) == ColourHex(st.offline_colour);
  EXPECT_GT(offline_pixels, 20);
}

}  // namespace
}  // namespace astroconv::client
