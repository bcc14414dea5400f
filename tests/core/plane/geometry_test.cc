#include "core/plane/geometry.h"

#include <cmath>

#include "core/base/random.h"
#include "gtest/gtest.h"

namespace astroconv {
namespace {

// Distance by dense sampling of both segments: slow, obviously right, accurate to ~1e-4.
double BruteForceDistance(const Segment& s, const Segment& t) {
  double best = 1e300;
  constexpr int kN = 400;
  for (int i = 0; i <= kN; ++i) {
    const Vec2 p = s.a + (static_cast<double>(i) / kN) * (s.b - s.a);
    best = std::min(best, std::sqrt(PointSegmentDistanceSq(p, t)));
  }
  for (int i = 0; i <= kN; ++i) {
    const Vec2 p = t.a + (static_cast<double>(i) / kN) * (t.b - t.a);
    best = std::min(best, std::sqrt(PointSegmentDistanceSq(p, s)));
  }
  return best;
}

TEST(PointSegmentDistance, HandComputed) {
  const Segment s{{0, 0}, {10, 0}};
  EXPECT_DOUBLE_EQ(PointSegmentDistanceSq({5, 3}, s), 9.0);    // above the middle
  EXPECT_DOUBLE_EQ(PointSegmentDistanceSq({-3, 4}, s), 25.0);  // beyond an end
  EXPECT_DOUBLE_EQ(PointSegmentDistanceSq({13, -4}, s), 25.0);
  EXPECT_DOUBLE_EQ(PointSegmentDistanceSq({7, 0}, s), 0.0);
  EXPECT_DOUBLE_EQ(PointSegmentDistanceSq({1, 1}, Segment{{0, 0}, {0, 0}}), 2.0);  // degenerate
}

TEST(SegmentDistance, HandComputed) {
  // Parallel, offset by 3.
  EXPECT_NEAR(SegmentDistance({{0, 0}, {10, 0}}, {{2, 3}, {8, 3}}), 3.0, 1e-12);
  // Collinear, gap of 2.
  EXPECT_NEAR(SegmentDistance({{0, 0}, {10, 0}}, {{12, 0}, {20, 0}}), 2.0, 1e-12);
  // Collinear overlap.
  EXPECT_NEAR(SegmentDistance({{0, 0}, {10, 0}}, {{5, 0}, {20, 0}}), 0.0, 1e-12);
  // Crossing.
  EXPECT_NEAR(SegmentDistance({{0, 0}, {10, 10}}, {{0, 10}, {10, 0}}), 0.0, 1e-12);
  // T shape: end of one 1.5 away from the middle of the other.
  EXPECT_NEAR(SegmentDistance({{0, 0}, {10, 0}}, {{5, 1.5}, {5, 9}}), 1.5, 1e-12);
  // Skew, closest points at two ends: (10,0) to (13,4) is 5.
  EXPECT_NEAR(SegmentDistance({{0, 0}, {10, 0}}, {{13, 4}, {20, 12}}), 5.0, 1e-12);
  // Symmetric in its arguments.
  const Segment a{{1, 2}, {7, -3}}, b{{4, 4}, {9, 1}};
  EXPECT_DOUBLE_EQ(SegmentDistanceSq(a, b), SegmentDistanceSq(b, a));
}

TEST(SegmentDistance, MatchesBruteForceOnRandomSegments) {
  Rng rng(42);
  for (int k = 0; k < 2000; ++k) {
    auto point = [&] { return Vec2{rng.Uniform(-20, 20), rng.Uniform(-20, 20)}; };
    const Segment s{point(), point()};
    const Segment t{point(), point()};
    const double exact = SegmentDistance(s, t);
    const double brute = BruteForceDistance(s, t);
    // Sampling can only overestimate, by at most half a sample spacing (40*sqrt2/400/2).
    ASSERT_LE(exact, brute + 1e-9) << k;
    ASSERT_GE(exact, brute - 0.08) << k;
  }
}

TEST(SegmentDistance, NearlyParallelSegments) {
  const Segment s{{0, 0}, {15, 0}};
  const Segment t{{1, 2.0}, {16, 2.0 + 1e-12}};
  EXPECT_NEAR(SegmentDistance(s, t), 2.0, 1e-9);
}

}  // namespace
}  // namespace astroconv
