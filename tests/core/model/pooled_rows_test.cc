// core/model/pooled_rows: the interior robots and their direction order, the pooled rows on
// constructed geometry (all robots' missing neighbours, the second ring), and each run's rows
// equal to the rows computed one at a time.
#include "core/model/pooled_rows.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "gtest/gtest.h"

namespace astroconv {
namespace {

FeatureOptions ApproachOptions(double clip) {
  FeatureOptions o;
  o.set = FeatureSet::kApproach;
  o.clearance_clip_mm = clip;
  return o;
}

double DirectionDeg(const FocalPlane& plane, int from, int to) {
  const Vec2 d = plane.robot(to).base - plane.robot(from).base;
  return std::atan2(d.y, d.x) * 180.0 / std::numbers::pi;
}

TEST(PooledNeighbourhoods, InteriorRobotsAndTheirDirectionOrder) {
  // 37 robots: the centre and three rings. Six neighbours: rings 0-2; each with six: rings 0-1.
  const FocalPlane plane = *FocalPlane::Hexagonal(37);
  const FeatureBuilder features(plane, false, {}, ApproachOptions(2.0));
  const PooledNeighbourhoods pool(plane, features);
  ASSERT_EQ(pool.robots().size(), 7u);
  EXPECT_EQ(pool.dimension(), 7 * 2 + 6);
  for (size_t k = 0; k < pool.robots().size(); ++k) {
    const std::vector<int>& o = pool.Ordered(k);
    ASSERT_EQ(o.size(), 7u);
    EXPECT_EQ(o[0], pool.robots()[k]);
    EXPECT_LE(Norm(plane.robot(o[0]).base), 22.4 * 1.01);  // the centre or the first ring
    // Counter-clockwise, 60 degrees apart, the same first direction for every robot.
    const double first = DirectionDeg(plane, o[0], o[1]);
    EXPECT_NEAR(first, DirectionDeg(plane, pool.Ordered(0)[0], pool.Ordered(0)[1]), 1e-6);
    for (size_t j = 1; j < 7; ++j) {
      double step = DirectionDeg(plane, o[0], o[j]) - first - 60.0 * static_cast<double>(j - 1);
      step = std::remainder(step, 360.0);
      EXPECT_NEAR(step, 0.0, 1e-6) << "robot " << o[0] << " slot " << j;
    }
  }
  // The SDSS-V lattice: 337 interior robots of 487 (docs/RESULTS.md's probe).
  const FocalPlane sdss = *FocalPlane::Hexagonal(487);
  const FeatureBuilder sdss_features(sdss, false, {}, ApproachOptions(2.0));
  EXPECT_EQ(PooledNeighbourhoods(sdss, sdss_features).robots().size(), 337u);
  // Seven robots: the centre has six neighbours, each of them three: none is interior.
  const FocalPlane seven = *FocalPlane::Hexagonal(7);
  const FeatureBuilder seven_features(seven, false, {}, ApproachOptions(2.0));
  EXPECT_TRUE(PooledNeighbourhoods(seven, seven_features).robots().empty());
}

TEST(PooledNeighbourhoods, RowsOnConstructedGeometry) {
  const FocalPlane plane = *FocalPlane::Hexagonal(37);
  const FeatureBuilder features(plane, true, {}, ApproachOptions(2.0));  // with parity
  const PooledNeighbourhoods pool(plane, features);
  ASSERT_EQ(pool.dimension(), 7 * 3 + 6);
  // Every robot's target 11.2 mm to the right of its base and 6.72 mm down; alternate parities.
  std::vector<Vec2> targets;
  std::vector<Parity> parity;
  for (int i = 0; i < plane.robot_count(); ++i) {
    targets.push_back(plane.robot(i).base + Vec2{11.2, -6.72});
    parity.push_back(i % 2 ? Parity::kCounterClockwise : Parity::kClockwise);
  }
  std::vector<double> all(pool.robots().size() * static_cast<size_t>(pool.dimension()));
  pool.RunRows(targets.data(), parity.data(), all.data());
  for (size_t k = 0; k < pool.robots().size(); ++k) {
    std::vector<double> row(static_cast<size_t>(pool.dimension()));
    pool.Row(k, targets.data(), parity.data(), row.data());
    const std::vector<int>& o = pool.Ordered(k);
    for (size_t j = 0; j < 7; ++j) {
      EXPECT_DOUBLE_EQ(row[3 * j], 0.5);               // 11.2 / (7.4 + 15)
      EXPECT_DOUBLE_EQ(row[3 * j + 1], -6.72 / 22.4);  // -0.3
      EXPECT_DOUBLE_EQ(row[3 * j + 2], o[j] % 2 ? 0.5 : -0.5);
    }
    for (size_t j = 1; j < 7; ++j) {
      const int lo = std::min(o[0], o[j]), hi = std::max(o[0], o[j]);
      const double a = features.PairFeature(lo, hi, targets.data(), parity.data());
      EXPECT_GE(a, kApproachFloorMm);
      EXPECT_LE(a, 2.0);
      // [-4, 2] mm onto [-1, 1].
      EXPECT_DOUBLE_EQ(row[21 + j - 1], (a + 4.0) / 3.0 - 1.0);
    }
    for (size_t f = 0; f < row.size(); ++f)
      EXPECT_EQ(row[f], all[k * row.size() + f]) << "robot " << o[0] << " feature " << f;
  }
}

TEST(PooledNeighbourhoods, AllRobotsMarkTheirMissingNeighbours) {
  const FocalPlane plane = *FocalPlane::Hexagonal(37);
  const FeatureBuilder features(plane, false, {}, ApproachOptions(2.0));
  const PooledNeighbourhoods interior(plane, features);
  const PooledNeighbourhoods pool(plane, features, PoolScope::kAll);
  ASSERT_EQ(pool.robots().size(), 37u);
  EXPECT_EQ(pool.scope(), PoolScope::kAll);
  const size_t d = 7 * 2 + 6 + 12;
  ASSERT_EQ(pool.dimension(), static_cast<int>(d));
  std::vector<Vec2> targets;
  std::vector<Parity> parity(37, Parity::kClockwise);
  for (int i = 0; i < plane.robot_count(); ++i)
    targets.push_back(plane.robot(i).base + Vec2{3.0 * (i % 3), -2.0 * (i % 5)});
  std::vector<double> all(37 * d);
  pool.RunRows(targets.data(), parity.data(), all.data());
  std::vector<double> inner(interior.robots().size() * 20);
  interior.RunRows(targets.data(), parity.data(), inner.data());
  int missing = 0;
  for (size_t k = 0; k < 37; ++k) {
    const int i = pool.robots()[k];
    EXPECT_EQ(i, static_cast<int>(k));
    const std::vector<int>& o = pool.Ordered(k);
    const double* row = &all[k * d];
    std::vector<double> one(d);
    pool.Row(k, targets.data(), parity.data(), one.data());
    for (size_t f = 0; f < d; ++f) EXPECT_EQ(one[f], row[f]) << "robot " << i << " feature " << f;
    int present = 0;
    for (size_t j = 1; j < 7; ++j) {
      const bool there = o[j] >= 0;
      present += there ? 1 : 0;
      EXPECT_EQ(row[20 + j - 1], there ? 1.0 : 0.0);
      if (!there) {
        ++missing;
        EXPECT_EQ(row[2 * j], 0.0);
        EXPECT_EQ(row[2 * j + 1], 0.0);
        EXPECT_EQ(row[14 + j - 1], 1.0);  // the clip's approach, mapped
        EXPECT_EQ(row[26 + j - 1], 0.0);
      } else {
        EXPECT_DOUBLE_EQ(row[26 + j - 1],
                         static_cast<double>(features.Neighbourhood(o[j]).size() - 1) / 6.0);
      }
    }
    EXPECT_EQ(present + 1, static_cast<int>(features.Neighbourhood(i).size())) << "robot " << i;
    // An interior robot's row begins with its interior row.
    for (size_t m = 0; m < interior.robots().size(); ++m) {
      if (interior.robots()[m] != i) continue;
      EXPECT_EQ(interior.Ordered(m), o);
      for (size_t f = 0; f < 20; ++f) EXPECT_EQ(row[f], inner[m * 20 + f]);
      for (size_t f = 20; f < 26; ++f) EXPECT_EQ(row[f], 1.0);
    }
  }
  // The outer ring's 18 robots miss 3 or 2 neighbours: 6 x 3 + 12 x 2.
  EXPECT_EQ(missing, 42);
}

TEST(PooledNeighbourhoods, RingRowsAddEachNeighboursClosestApproachToItsOthers) {
  const FocalPlane plane = *FocalPlane::Hexagonal(37);
  FeatureOptions o = ApproachOptions(1.0);
  o.set = FeatureSet::kRing;
  const FeatureBuilder features(plane, false, {}, o);
  const PooledNeighbourhoods pool(plane, features);
  ASSERT_EQ(pool.dimension(), 7 * 2 + 12);
  // Targets that cross: each robot reaches 14 mm along a direction that turns with its id.
  std::vector<Vec2> targets;
  std::vector<Parity> parity(static_cast<size_t>(plane.robot_count()), Parity::kClockwise);
  for (int i = 0; i < plane.robot_count(); ++i) {
    const double a = 0.7 * i;
    targets.push_back(plane.robot(i).base + Vec2{14.0 * std::cos(a), 14.0 * std::sin(a)});
  }
  std::vector<double> all(pool.robots().size() * static_cast<size_t>(pool.dimension()));
  pool.RunRows(targets.data(), parity.data(), all.data());
  int below_clip = 0;
  for (size_t k = 0; k < pool.robots().size(); ++k) {
    std::vector<double> row(static_cast<size_t>(pool.dimension()));
    pool.Row(k, targets.data(), parity.data(), row.data());
    const std::vector<int>& ord = pool.Ordered(k);
    for (size_t j = 1; j < 7; ++j) {
      const double ring = features.RingFeature(ord[j], ord[0], targets.data(), parity.data());
      EXPECT_DOUBLE_EQ(row[20 + j - 1], 2.0 * (ring + 4.0) / 5.0 - 1.0) << "slot " << j;
      below_clip += ring < 1.0 ? 1 : 0;
    }
    for (size_t f = 0; f < row.size(); ++f) EXPECT_EQ(row[f], all[k * row.size() + f]);
  }
  EXPECT_GT(below_clip, 0);  // the geometry exercises the minimum, not only the clip
}

}  // namespace
}  // namespace astroconv
