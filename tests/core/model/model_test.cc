// core/model: features, calibration, hyperparameter tables and the model bundle format.
#include <libsvm/svm.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "absl/strings/str_format.h"
#include "core/base/random.h"
#include "core/learn/bundle_builder.h"
#include "core/learn/cross_validation.h"
#include "core/learn/knn.h"
#include "core/learn/metrics.h"
#include "core/learn/svm_training.h"
#include "core/learn/trainer.h"
#include "core/model/calibration.h"
#include "core/model/features.h"
#include "core/model/libsvm_export.h"
#include "core/model/model_bundle.h"
#include "core/model/pooled_rows.h"
#include "gtest/gtest.h"
#include "tests/synthetic_dataset.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

TEST(FeatureBuilder, LayoutOrderAndDimensions) {
  const FocalPlane plane = FocalPlane::SdssV487();
  const FeatureBuilder cons(plane, false), gen(plane, true);
  EXPECT_EQ(cons.Neighbourhood(0), (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(cons.Dimension(0), 14);
  EXPECT_EQ(gen.Dimension(0), 21);
  std::vector<Vec2> targets(487);
  std::vector<Parity> parity(487, Parity::kClockwise);
  for (int i = 0; i < 487; ++i)
    targets[static_cast<size_t>(i)] = {static_cast<double>(i), -static_cast<double>(i)};
  parity[3] = Parity::kCounterClockwise;
  std::vector<double> f(21);
  gen.Raw(0, targets.data(), parity.data(), f.data());
  // [x0, y0, p0, x1, y1, p1, ...]
  EXPECT_EQ(f[0], 0.0);
  EXPECT_EQ(f[3], 1.0);
  EXPECT_EQ(f[4], -1.0);
  EXPECT_EQ(f[5], 0.0);
  EXPECT_EQ(f[11], 1.0);  // robot 3's parity
}

TEST(FeatureBuilder, MinMaxScalingAndParityEncoding) {
  const FocalPlane plane = *FocalPlane::Hexagonal(2);
  const FeatureBuilder gen(plane, true, ParityEncoding{-0.5, 0.5});
  ASSERT_EQ(gen.Dimension(0), 6);
  const std::vector<double> rows = {0, 10, 0, 5, 5, 1, 4, 20, 1, 5, 7, 0, 2, 15, 1, 5, 9, 1};
  const FeatureScaling s = gen.FitScaling(0, rows);
  std::vector<double> x = {4, 15, 1, 5, 9, 0};
  gen.Scale(0, s, x.data());
  EXPECT_DOUBLE_EQ(x[0], 1.0);  // max -> 1
  EXPECT_DOUBLE_EQ(x[1], 0.0);  // middle -> 0
  EXPECT_DOUBLE_EQ(x[2], 0.5);  // parity 1 -> +0.5
  EXPECT_DOUBLE_EQ(x[3], 0.0);  // constant feature -> 0
  EXPECT_DOUBLE_EQ(x[4], 1.0);
  EXPECT_DOUBLE_EQ(x[5], -0.5);  // parity 0 -> -0.5
  std::vector<double> y = {0, 10, 0, 5, 5, 1};
  gen.Scale(0, s, y.data());
  EXPECT_DOUBLE_EQ(y[0], -1.0);
  EXPECT_DOUBLE_EQ(y[1], -1.0);
}

FeatureOptions Clearance(double clip_mm = 1.0) {
  FeatureOptions o;
  o.set = FeatureSet::kClearance;
  o.clearance_clip_mm = clip_mm;
  return o;
}

// The optional clearance features: one per neighbour, the clearance of the two beta arms at
// their target poses (distance - 2 * 2 mm buffer), clipped to [0, clip].
TEST(FeatureBuilder, ClearanceFeatures) {
  const FocalPlane plane = *FocalPlane::Hexagonal(2);  // bases (0, 0) and (22.4, 0)
  const FeatureBuilder cons(plane, false, ParityEncoding{}, Clearance(5.0));
  ASSERT_EQ(cons.Dimension(0), 2 * 2 + 1);
  const ArmLengths arms;
  // Robot 0 at alpha 0, beta 90: beta arm (7.4, 0)-(7.4, 15). Robot 1 at alpha 180, beta 90:
  // beta arm (15, 0)-(15, -15). Closest points (7.4, 0) and (15, 0): 7.6 mm, clearance 3.6 mm.
  std::vector<Vec2> t = {ForwardKinematics(arms, {0, 0}, {0, 90}),
                         ForwardKinematics(arms, {22.4, 0}, {180, 90})};
  std::vector<Parity> p(2, Parity::kClockwise);
  std::vector<double> f(5);
  cons.Raw(0, t.data(), p.data(), f.data());
  EXPECT_DOUBLE_EQ(f[0], t[0].x);
  EXPECT_DOUBLE_EQ(f[3], t[1].y);
  EXPECT_NEAR(f[4], 3.6, 1e-9);
  // Robot 1 at alpha 180, beta 20 crosses x = 7.4 within 2.8 mm of robot 0's arm: clamped to 0.
  t[1] = ForwardKinematics(arms, {22.4, 0}, {180, 20});
  cons.Raw(0, t.data(), p.data(), f.data());
  EXPECT_EQ(f[4], 0.0);
  // An unreachable target (only a query can have one) counts as clear.
  t[1] = {60.0, 0.0};
  cons.Raw(0, t.data(), p.data(), f.data());
  EXPECT_EQ(f[4], 5.0);
  // The default clip is the simulator's repulsion range, 1 mm.
  const FeatureBuilder clipped(plane, false, ParityEncoding{}, Clearance());
  t[1] = ForwardKinematics(arms, {22.4, 0}, {180, 90});
  clipped.Raw(0, t.data(), p.data(), f.data());
  EXPECT_EQ(f[4], 1.0);
  EXPECT_EQ(ParseFeatureSet("clearance").value(), FeatureSet::kClearance);
  EXPECT_EQ(ParseFeatureSet("paper").value(), FeatureSet::kPaper);
  EXPECT_EQ(ParseFeatureSet("poses").status().code(), absl::StatusCode::kInvalidArgument);
}

// A target for every robot, uniform in angle and radius within the reach.
std::vector<Vec2> ReachableTargets(const FocalPlane& plane, Rng& rng) {
  std::vector<Vec2> t(static_cast<size_t>(plane.robot_count()));
  for (int i = 0; i < plane.robot_count(); ++i) {
    const double r = rng.Uniform(7.7, 22.3), th = rng.Uniform(0.0, 6.283185307179586);
    t[static_cast<size_t>(i)] = plane.robot(i).base + Vec2{r * std::cos(th), r * std::sin(th)};
  }
  return t;
}

// With parity, the clearance features follow the parity-coded block and are scaled as
// coordinates, even where their index is 2 mod 3.
// The approach feature by hand (issue 14 §2): robot 0 at the origin goes from folded to
// stretched along +x (beta 180 -> 0, alpha 0), its tip sweeping a half circle of radius 15 about
// (7.4, 0) through (7.4, 15); robot 1, folded at (7.4, 30), stays: its arm lies on y = 30 from
// x -0.2 to 14.8. Closest on the way at beta 90 (15 mm apart, clearance 11); at the end 30 apart.
TEST(FeatureBuilder, ApproachFeatureIsTheClosestOnTheFreePaths) {
  auto plane = FocalPlane::FromBases("two", {{0, 0}, {7.4, 30}});
  ASSERT_TRUE(plane.ok());
  FeatureOptions o;
  o.set = FeatureSet::kApproach;
  o.clearance_clip_mm = 30.0;
  const FeatureBuilder approach(*plane, false, ParityEncoding{}, o);
  o.set = FeatureSet::kClearance;
  const FeatureBuilder clearance(*plane, false, ParityEncoding{}, o);
  const Vec2 targets[2] = {{22.4 - 1e-9, 0.0}, {-0.2, 30.0}};
  const Parity parity[2] = {Parity::kClockwise, Parity::kClockwise};
  // (The target 1e-9 mm inside the reach puts alpha 7e-4 degrees off 0: 1e-4 mm.)
  EXPECT_NEAR(approach.PairFeature(0, 1, targets, parity), 11.0, 1e-3);
  EXPECT_NEAR(clearance.PairFeature(0, 1, targets, parity), 26.0, 1e-3);
  // Both folded: no path, the approach is the folded poses' clearance (7.4 apart less 4).
  auto side = FocalPlane::FromBases("side", {{0, 0}, {22.4, 0}});
  const FeatureBuilder near(*side, false, ParityEncoding{}, [] {
    FeatureOptions f;
    f.set = FeatureSet::kApproach;
    f.clearance_clip_mm = 20.0;
    return f;
  }());
  const Vec2 folded[2] = {{-7.6, 0.0}, {14.8, 0.0}};
  EXPECT_NEAR(near.PairFeature(0, 1, folded, parity), 3.4, 1e-6);
  // The path ends at the targets: never farther than the target poses' clearance; clipped below
  // at kApproachFloorMm and above at the clip.
  const FocalPlane hex = *FocalPlane::Hexagonal(19);
  FeatureOptions d;
  d.set = FeatureSet::kApproach;
  const FeatureBuilder a19(hex, false, ParityEncoding{}, d);
  d.set = FeatureSet::kClearance;
  const FeatureBuilder c19(hex, false, ParityEncoding{}, d);
  Rng rng(3);
  for (int k = 0; k < 200; ++k) {
    const std::vector<Vec2> t = ReachableTargets(hex, rng);
    std::vector<Parity> p(19, Parity::kClockwise);
    for (int j : hex.robot(0).neighbours) {
      const double ap = a19.PairFeature(0, j, t.data(), p.data());
      EXPECT_LE(ap, c19.PairFeature(0, j, t.data(), p.data()) + 1e-12);
      EXPECT_GE(ap, kApproachFloorMm);
      EXPECT_LE(ap, 1.0);
    }
  }
  EXPECT_EQ(FeatureSetName(FeatureSet::kApproach), "approach");
  EXPECT_EQ(ParseFeatureSet("approach").value(), FeatureSet::kApproach);
  EXPECT_EQ(a19.Dimension(0), 2 * 7 + 6);
}

// The approach feature computes only the samples that can fall to the clip: the same bits as the
// minimum over every sample, clamped, for random targets of both parities and several clips; a
// path's Travel bounds how far every point of its arm really moves between samples, and its
// boxes hold their samples' arms.
TEST(FeatureBuilder, ApproachSkipsOnlySamplesAboveTheClip) {
  const FocalPlane hex = *FocalPlane::Hexagonal(19);
  Rng rng(11);
  long computed_pairs = 0;
  for (double clip : {0.25, 1.0, 2.0, 6.0}) {
    FeatureOptions o;
    o.set = FeatureSet::kApproach;
    o.clearance_clip_mm = clip;
    const FeatureBuilder fb(hex, true, ParityEncoding{}, o);
    for (int run = 0; run < 60; ++run) {
      const std::vector<Vec2> t = ReachableTargets(hex, rng);
      std::vector<Parity> p(19);
      for (auto& q : p)
        q = rng.Uniform(0.0, 1.0) < 0.5 ? Parity::kClockwise : Parity::kCounterClockwise;
      std::vector<FeatureBuilder::FreePath> paths;
      for (int i = 0; i < 19; ++i) {
        paths.push_back(fb.ApproachPath(i, t[static_cast<size_t>(i)], p[static_cast<size_t>(i)]));
        const auto& path = paths.back();
        ASSERT_GT(path.samples(), 0);
        for (int k = 0; k < path.samples(); ++k) {
          const auto& box = path.BoxOf(k / FeatureBuilder::FreePath::kBoxSamples);
          for (Vec2 e : {path.At(k).a, path.At(k).b}) {
            ASSERT_TRUE(e.x >= box.lo_x && e.x <= box.hi_x && e.y >= box.lo_y && e.y <= box.hi_y)
                << i << " " << k;
          }
        }
        for (int k = 0; k + 1 < path.samples(); ++k) {
          const Segment s0 = path.At(k), s1 = path.At(k + 1);
          // Both ends and the middle of the arm (its points move along arcs: a chord is shorter).
          for (double u : {0.0, 0.5, 1.0}) {
            const Vec2 a = s0.a + u * (s0.b - s0.a), b = s1.a + u * (s1.b - s1.a);
            ASSERT_LE(Norm(b - a), path.Travel(k + 1) - path.Travel(k)) << i << " " << k;
          }
        }
      }
      for (int i = 0; i < 19; ++i) {
        for (int j : hex.robot(i).neighbours) {
          if (j < i) continue;
          const auto& a = paths[static_cast<size_t>(i)];
          const auto& b = paths[static_cast<size_t>(j)];
          double brute = std::numeric_limits<double>::infinity();
          for (int k = 0; k < std::max(a.samples(), b.samples()); ++k) {
            brute = std::min(brute, o.collision.RobotClearance(a.At(std::min(k, a.samples() - 1)),
                                                               b.At(std::min(k, b.samples() - 1))));
          }
          brute = std::clamp(brute, kApproachFloorMm, clip);
          ASSERT_EQ(fb.ClippedApproach(a, b), brute) << clip << " " << i << " " << j;
          ++computed_pairs;
        }
      }
    }
  }
  EXPECT_GT(computed_pairs, 4 * 60 * 40);
}

// The ring feature by hand (issue 14 §2, the second ring): three robots in a row, 22.4 mm apart.
// Robot 0's model sees, for its neighbour 1, the closest 1 comes to its other neighbour, 2;
// robots 1 and 2 folded: arms on y = 0 over [14.8, 29.8] and [37.2, 52.2], 7.4 mm apart,
// clearance 3.4 mm whatever robot 0 does. Robot 1's neighbours have no other neighbour: the clip.
TEST(FeatureBuilder, RingFeatureIsTheNeighboursClosestApproachToOthers) {
  auto plane = FocalPlane::FromBases("row", {{0, 0}, {22.4, 0}, {44.8, 0}});
  ASSERT_TRUE(plane.ok());
  ASSERT_EQ(plane->robot(0).neighbours, std::vector<int>{1});
  ASSERT_EQ(plane->robot(1).neighbours, (std::vector<int>{0, 2}));
  FeatureOptions o;
  o.set = FeatureSet::kRing;
  o.clearance_clip_mm = 20.0;
  const FeatureBuilder ring(*plane, false, ParityEncoding{}, o);
  EXPECT_EQ(ring.Dimension(0), 2 * 2 + 1 + 1);
  EXPECT_EQ(ring.Dimension(1), 2 * 3 + 2 + 2);
  const ArmLengths arms;
  std::vector<Vec2> t = {ForwardKinematics(arms, {0, 0}, {0, 90}), {14.8, 0.0}, {37.2, 0.0}};
  const std::vector<Parity> p(3, Parity::kClockwise);
  std::vector<double> f(10);
  ring.Raw(0, t.data(), p.data(), f.data());
  EXPECT_NEAR(f[5], 3.4, 1e-6);
  EXPECT_DOUBLE_EQ(f[4], ring.PairFeature(0, 1, t.data(), p.data()));
  // Robot 0 moving elsewhere does not change it; robot 2 stretching toward robot 1 (alpha 180,
  // beta 0: its arm ends over [22.4, 44.8] on y = 0) runs into 1's folded arm: the floor.
  t[0] = ForwardKinematics(arms, {0, 0}, {90, 120});
  ring.Raw(0, t.data(), p.data(), f.data());
  EXPECT_NEAR(f[5], 3.4, 1e-6);
  t[2] = {22.4 + 1e-9, 0.0};
  ring.Raw(0, t.data(), p.data(), f.data());
  EXPECT_EQ(f[5], ring.PairFeature(1, 2, t.data(), p.data()));
  EXPECT_LT(f[5], 0.0);
  EXPECT_EQ(ring.Reads(0), (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(FeatureBuilder(*plane, false, ParityEncoding{}, {}).Reads(0), (std::vector<int>{0, 1}));
  ring.Raw(1, t.data(), p.data(), f.data());
  EXPECT_EQ(f[8], 20.0);  // robot 0 has no neighbour but 1
  EXPECT_EQ(f[9], 20.0);  // nor has robot 2
  // On a hexagon of 19: each ring value is the minimum of the neighbour's other pairs, within
  // [kApproachFloorMm, clip], and the set's first features are the approach set's.
  const FocalPlane hex = *FocalPlane::Hexagonal(19);
  FeatureOptions d;
  d.set = FeatureSet::kRing;
  const FeatureBuilder r19(hex, false, ParityEncoding{}, d);
  d.set = FeatureSet::kApproach;
  const FeatureBuilder a19(hex, false, ParityEncoding{}, d);
  Rng rng(5);
  for (int k = 0; k < 50; ++k) {
    const std::vector<Vec2> q = ReachableTargets(hex, rng);
    std::vector<Parity> qp(19, Parity::kClockwise);
    for (int i : {0, 3, 11}) {
      std::vector<double> fr(static_cast<size_t>(r19.Dimension(i)));
      std::vector<double> fa(static_cast<size_t>(a19.Dimension(i)));
      r19.Raw(i, q.data(), qp.data(), fr.data());
      a19.Raw(i, q.data(), qp.data(), fa.data());
      ASSERT_EQ(fr.size(), fa.size() + hex.robot(i).neighbours.size());
      for (size_t x = 0; x < fa.size(); ++x) EXPECT_EQ(fr[x], fa[x]);
      for (size_t j = 0; j < hex.robot(i).neighbours.size(); ++j) {
        const int n = hex.robot(i).neighbours[j];
        double want = 1.0;
        for (int m : hex.robot(n).neighbours)
          if (m != i)
            want = std::min(want,
                            a19.PairFeature(std::min(n, m), std::max(n, m), q.data(), qp.data()));
        EXPECT_EQ(fr[fa.size() + j], want);
        EXPECT_GE(want, kApproachFloorMm);
      }
    }
  }
  EXPECT_EQ(FeatureSetName(FeatureSet::kRing), "ring");
  EXPECT_EQ(ParseFeatureSet("ring").value(), FeatureSet::kRing);
}

// The stacked set's one feature is the pooled MLP's logit of the robot's all-robot pooled row,
// clipped to [-8, 8]. Checked with MLPs whose logits are known by hand: a constant (its output
// bias, every hidden unit 0), and ReLU(w dx_0) through one hidden unit, dx_0 the robot's target
// offset from its base along x over the arm reach (the row's first column).
TEST(FeatureBuilder, StackedFeatureIsThePooledMlpsClippedLogit) {
  const FocalPlane plane = *FocalPlane::Hexagonal(19);
  const int dim = PooledNeighbourhoods::RowDimension(false, FeatureSet::kApproach, PoolScope::kAll);
  auto options_of = [&](std::vector<float> params) {
    auto stack = std::make_shared<StackedMlp>();
    stack->mlp.sizes = {dim, 2, 1};
    stack->mlp.params = std::move(params);
    FeatureOptions o;
    o.set = FeatureSet::kStacked;
    o.clearance_clip_mm = 2.0;
    o.stack = std::move(stack);
    return o;
  };
  // Layer 1: W (dim x 2) then b (2); layer 2: W (2 x 1) then b (1).
  const size_t n = Mlp::ParamCount({dim, 2, 1});
  ASSERT_EQ(n, static_cast<size_t>(dim * 2 + 2 + 2 + 1));
  std::vector<Vec2> targets;
  for (const RobotSite& r : plane.robots()) targets.push_back(r.base + Vec2{3.0, -1.5});
  targets[4] = plane.robot(4).base + Vec2{-9.0, 2.0};
  const std::vector<Parity> parity(targets.size(), Parity::kCounterClockwise);
  const double reach = ArmLengths{}.alpha_mm + ArmLengths{}.beta_mm;
  for (const float bias : {3.5f, 20.0f, -20.0f}) {
    std::vector<float> p(n, 0.0f);
    p.back() = bias;
    const FeatureBuilder fb(plane, false, ParityEncoding{}, options_of(p));
    ASSERT_TRUE(fb.CheckStacked().ok()) << fb.CheckStacked();
    for (int i = 0; i < plane.robot_count(); ++i) {
      ASSERT_EQ(fb.Dimension(i), 1);
      double x = 0.0;
      fb.Raw(i, targets.data(), parity.data(), &x);
      EXPECT_EQ(x, std::clamp(static_cast<double>(bias), -8.0, 8.0)) << "robot " << i;
    }
  }
  std::vector<float> p(n, 0.0f);
  p[0] = 4.0f;                                 // W1[0][0]: input dx_0 into hidden unit 0
  p[static_cast<size_t>(dim * 2 + 2)] = 1.0f;  // W2[0]: hidden unit 0 to the logit
  const FeatureBuilder fb(plane, false, ParityEncoding{}, options_of(p));
  const PooledNeighbourhoods& rows = *fb.pooled_rows();
  ASSERT_EQ(rows.robots().size(), 19u);  // every robot of a lattice is pooled
  for (int i : {0, 4, 7}) {
    double x = 0.0;
    fb.Raw(i, targets.data(), parity.data(), &x);
    // Robots 0 and 7 moved +3 mm: 4 x 3 / 22.4, well above 0; robot 4 moved -9 mm: the ReLU's 0.
    EXPECT_EQ(x > 0.5, i != 4) << "robot " << i;
    const float dx =
        static_cast<float>((targets[static_cast<size_t>(i)].x - plane.robot(i).base.x) / reach);
    EXPECT_FLOAT_EQ(static_cast<float>(x), std::max(0.0f, 4.0f * dx)) << "robot " << i;
    // It reads what the pooled row reads: the robot and its neighbours.
    EXPECT_EQ(fb.Reads(i), rows.Reads(static_cast<size_t>(fb.StackedSlot(i))));
  }
  // Errors: no MLP, and one whose inputs are not the rows'.
  FeatureOptions none = options_of(p);
  none.stack = nullptr;
  EXPECT_EQ(FeatureBuilder(plane, false, ParityEncoding{}, none).CheckStacked().code(),
            absl::StatusCode::kFailedPrecondition);
  FeatureOptions narrow = options_of(std::vector<float>(Mlp::ParamCount({dim - 1, 2, 1})));
  std::const_pointer_cast<StackedMlp>(narrow.stack)->mlp.sizes = {dim - 1, 2, 1};
  const absl::Status s = FeatureBuilder(plane, false, ParityEncoding{}, narrow).CheckStacked();
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("inputs"), std::string::npos) << s;
  // A paper set's builder has no stacked parts.
  const FeatureBuilder paper(plane, false);
  EXPECT_EQ(paper.pooled_rows(), nullptr);
  EXPECT_EQ(paper.StackedSlot(0), -1);
  EXPECT_TRUE(paper.CheckStacked().ok());
  EXPECT_EQ(FeatureSetName(FeatureSet::kStacked), "stacked");
  EXPECT_EQ(ParseFeatureSet("stacked").value(), FeatureSet::kStacked);
}

TEST(FeatureBuilder, ClearanceFeaturesAreScaledAfterParities) {
  const FocalPlane plane = *FocalPlane::Hexagonal(3);
  const FeatureBuilder gen(plane, true, ParityEncoding{}, Clearance());
  ASSERT_EQ(gen.Neighbourhood(0).size(), 3u);
  ASSERT_EQ(gen.Dimension(0), 3 * 3 + 2);
  std::vector<double> rows(2 * 11, 0.0);
  rows[10] = 0.0, rows[11 + 10] = 1.0;  // the second clearance, index 10 (10 % 3 == 1)
  rows[9] = 0.2, rows[11 + 9] = 0.6;    // the first, index 9
  const FeatureScaling s = gen.FitScaling(0, rows);
  EXPECT_EQ(s.min[9], 0.2);
  EXPECT_EQ(s.max[9], 0.6);
  EXPECT_EQ(s.max[10], 1.0);
  EXPECT_EQ(s.max[8], 0.0);  // robot 2's parity: not scaled
  std::vector<double> x(rows.begin(), rows.begin() + 11);
  x[8] = 1.0;
  x[9] = 0.4;
  gen.Scale(0, s, x.data());
  EXPECT_DOUBLE_EQ(x[8], 0.5);  // parity 1 -> +0.5
  EXPECT_NEAR(x[9], 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(x[10], -1.0);
}

TEST(Calibration, RecoversALogisticLaw) {
  Rng rng(3);
  std::vector<double> f;
  std::vector<std::uint8_t> y;
  for (int k = 0; k < 20000; ++k) {
    const double d = rng.Uniform(-3, 3);
    const double p = 1.0 / (1.0 + std::exp(-2.0 * d + 0.5));  // a = -2, b = 0.5
    f.push_back(d);
    y.push_back(rng.Uniform() < p ? 1 : 0);
  }
  const PlattSigmoid s = FitPlatt(f, y);
  EXPECT_NEAR(s.a, -2.0, 0.1);
  EXPECT_NEAR(s.b, 0.5, 0.1);
  EXPECT_NEAR(s.Probability(0.25), 0.5, 0.03);
  EXPECT_GT(s.Probability(1e6), 0.999);  // no overflow
  EXPECT_LT(s.Probability(-1e6), 0.001);
  const PlattSigmoid one_class = FitPlatt({0.1, 0.2}, {1, 1});
  EXPECT_GT(one_class.Probability(0.0), 0.5);
}

class BundleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("bundle");
    plane_ = *FocalPlane::Hexagonal(19);
    data_ = std::make_unique<Dataset>(
        SyntheticDataset(plane_, 120, Scenario::kGeneralized, [&](const Assignment& a, int i) {
          return a.targets[static_cast<size_t>(i)].y > plane_.robot(i).base.y ||
                 a.parity[static_cast<size_t>(i)] == Parity::kClockwise;
        }));
    const FeatureBuilder features(plane_, true);
    std::vector<int> train, calib;
    for (int r = 0; r < 120; ++r) (r % 5 == 0 ? calib : train).push_back(r);
    std::vector<RobotModel> models;
    for (int i = 0; i < 19; ++i)
      models.push_back(*TrainRobot(*data_, features, i, Hyper{0.8, 1.2, 0}, train, calib));
    BundleInfo info;
    info.layout = "hex-19";
    info.scenario = Scenario::kGeneralized;
    info.hyper = HyperTable({{6, {0.8, 1.2, 0}}});
    info.training_checksum = data_->OutcomeChecksum();
    info.command = "bundle_test";
    bundle_ = std::make_unique<ModelBundle>(*BuildBundle(info, *data_, std::move(models)));
    path_ = dir_ + "/b.bundle";
    ASSERT_TRUE(bundle_->Save(path_).ok());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string dir_, path_;
  FocalPlane plane_ = FocalPlane::SdssV487();
  std::unique_ptr<Dataset> data_;
  std::unique_ptr<ModelBundle> bundle_;
};

TEST_F(BundleTest, RoundTripGivesIdenticalDecisionValues) {
  auto loaded = ModelBundle::Load(path_);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->robots(), 19);
  EXPECT_EQ(loaded->info().command, "bundle_test");
  EXPECT_EQ(loaded->info().scenario, Scenario::kGeneralized);
  EXPECT_EQ(loaded->support_vectors(), bundle_->support_vectors());
  Rng rng(5);
  for (int q = 0; q < 50; ++q) {
    const int run = static_cast<int>(rng.Below(120));
    const RunRecord r = data_->Run(run);
    for (int i = 0; i < 19; ++i) {
      EXPECT_EQ(loaded->Decision(i, r.targets.data(), r.parity.data()),
                bundle_->Decision(i, r.targets.data(), r.parity.data()));
    }
    EXPECT_EQ(loaded->model(3).platt.a, bundle_->model(3).platt.a);
  }
}

TEST_F(BundleTest, ClearanceFeaturesRoundTrip) {
  const FeatureOptions options = Clearance(0.75);
  const FeatureBuilder features(plane_, true, ParityEncoding{}, options);
  std::vector<int> train, calib;
  for (int r = 0; r < 120; ++r) (r % 5 == 0 ? calib : train).push_back(r);
  std::vector<RobotModel> models;
  for (int i = 0; i < 19; ++i)
    models.push_back(*TrainRobot(*data_, features, i, Hyper{0.8, 1.2, 0}, train, calib));
  BundleInfo info = bundle_->info();
  info.features = options;
  const ModelBundle built = *BuildBundle(info, *data_, std::move(models));
  ASSERT_TRUE(built.Save(dir_ + "/c.bundle").ok());
  auto loaded = ModelBundle::Load(dir_ + "/c.bundle");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->info().features.set, FeatureSet::kClearance);
  EXPECT_EQ(loaded->info().features.clearance_clip_mm, 0.75);
  EXPECT_EQ(loaded->model(0).svm.dimension, features.Dimension(0));
  for (int run : {0, 7, 33}) {
    const RunRecord r = data_->Run(run);
    for (int i = 0; i < 19; ++i) {
      EXPECT_EQ(loaded->Decision(i, r.targets.data(), r.parity.data()),
                built.Decision(i, r.targets.data(), r.parity.data()));
    }
  }
}

// Formats 4 and 5 (shard versions 2 and 3): a distilled bundle's teachers, C and tube, and a
// ridge student's fit, survive saving, in the bundle and in a model shard.
TEST_F(BundleTest, DistillationFieldsRoundTrip) {
  BundleInfo info = bundle_->info();
  EXPECT_TRUE(info.teachers.empty());
  EXPECT_EQ(info.teacher_fit, "");
  info.teachers = {"a7fcd9ad6bf0128d", "afcc4b0b8e4d01d6"};
  info.teacher_c = 4.0;
  info.teacher_epsilon = 0.1;
  info.teacher_fit = "ridge";
  info.teacher_fit_runs = 1234;
  info.teacher_fit_checksum = "0123456789abcdef";
  info.teacher_lambda = 2e-5;
  std::vector<RobotModel> models;
  for (int i = 0; i < 19; ++i) models.push_back(bundle_->model(i));
  auto distilled = BuildBundle(info, *data_, models);
  ASSERT_TRUE(distilled.ok()) << distilled.status();
  const std::string path = dir_ + "/d.bundle";
  ASSERT_TRUE(distilled->Save(path).ok());
  auto loaded = ModelBundle::Load(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->info().teachers, info.teachers);
  EXPECT_EQ(loaded->info().teacher_c, 4.0);
  EXPECT_EQ(loaded->info().teacher_epsilon, 0.1);
  EXPECT_EQ(loaded->info().teacher_fit, "ridge");
  EXPECT_EQ(loaded->info().teacher_fit_runs, 1234);
  EXPECT_EQ(loaded->info().teacher_fit_checksum, "0123456789abcdef");
  EXPECT_EQ(loaded->info().teacher_lambda, 2e-5);
  ModelShard shard;
  shard.info = info;
  shard.robots = 19;
  shard.first_robot = 0;
  shard.dataset_runs = data_->runs();
  shard.models = models;
  const std::string shard_path = dir_ + "/d.models";
  ASSERT_TRUE(SaveModelShard(shard, shard_path).ok());
  auto back = LoadModelShard(shard_path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->info.teachers, info.teachers);
  EXPECT_EQ(back->info.teacher_c, 4.0);
  EXPECT_EQ(back->info.teacher_epsilon, 0.1);
  EXPECT_EQ(back->info.teacher_fit, "ridge");
  EXPECT_EQ(back->info.teacher_fit_runs, 1234);
  EXPECT_EQ(back->info.teacher_lambda, 2e-5);
}

// Format 3: a bundle keeps its layout's SDSS-V names and fiducials, finds robots by positioner
// id, and refuses names that do not fit its robots.
TEST_F(BundleTest, NamesAndFiducialsRoundTrip) {
  auto plain = ModelBundle::Load(path_);
  ASSERT_TRUE(plain.ok()) << plain.status();
  // A bundle of a set older builds know is written in the format they read (5, not 6).
  EXPECT_EQ(plain->format_version(), 5u);
  EXPECT_EQ(bundle_->format_version(), 5u);
  EXPECT_FALSE(plain->names().named());
  EXPECT_EQ(plain->RobotOfPositioner(1004), -1);

  LayoutNames names;
  for (int i = 0; i < 19; ++i) {
    names.positioner_ids.push_back(1000 + 7 * i);
    names.hole_ids.push_back(absl::StrFormat("R-%d", i));
  }
  names.fiducials.push_back({0, {80.0, 1.5}, "F0"});
  names.fiducials.push_back({1, {-80.0, 2.5}, ""});
  SupportVectorRuns runs;
  runs.bases = data_->header().bases;
  runs.target = [this](int run, int robot) { return data_->target(run, robot); };
  runs.parity = [this](int run, int robot) { return data_->parity(run, robot); };
  std::vector<RobotModel> models;
  for (int i = 0; i < 19; ++i) {
    RobotModel m = plain->model(i);
    for (int& row : m.svm.sv_rows) row = plain->run_source(row);
    models.push_back(std::move(m));
  }
  auto named = ModelBundle::Build(plain->info(), runs, models, names);
  ASSERT_TRUE(named.ok()) << named.status();
  ASSERT_TRUE(named->Save(dir_ + "/n.bundle").ok());
  auto loaded = ModelBundle::Load(dir_ + "/n.bundle");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->names().positioner_ids, names.positioner_ids);
  EXPECT_EQ(loaded->names().hole_ids, names.hole_ids);
  ASSERT_EQ(loaded->names().fiducials.size(), 2u);
  EXPECT_EQ(loaded->names().fiducials[1].position.x, -80.0);
  EXPECT_EQ(loaded->names().fiducials[0].name, "F0");
  EXPECT_EQ(loaded->RobotOfPositioner(1000 + 7 * 5), 5);
  EXPECT_EQ(loaded->RobotOfPositioner(1001), -1);
  auto layout = loaded->Layout();
  ASSERT_TRUE(layout.ok()) << layout.status();
  EXPECT_EQ(layout->robot(5).positioner_id, 1035);
  EXPECT_EQ(layout->robot(5).hole_id, "R-5");
  EXPECT_EQ(layout->fiducials().size(), 2u);
  const RunRecord r = data_->Run(3);
  for (int i = 0; i < 19; ++i) {
    EXPECT_EQ(loaded->Decision(i, r.targets.data(), r.parity.data()),
              plain->Decision(i, r.targets.data(), r.parity.data()));
  }

  // BuildBundle checks a naming focal plane against the dataset.
  const FocalPlane other = FocalPlane::SdssV487();
  auto wrong = BuildBundle(plain->info(), *data_, models, &other);
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(wrong.status().message().find("has 487 robots and 0 fiducials; the dataset 19"),
            std::string::npos)
      << wrong.status();

  LayoutNames twice = names;
  twice.positioner_ids[3] = twice.positioner_ids[2];
  auto bad = ModelBundle::Build(plain->info(), runs, models, twice);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("positioner id 1014 appears twice"), std::string::npos)
      << bad.status();
  LayoutNames some = names;
  some.positioner_ids.pop_back();
  some.hole_ids.pop_back();
  bad = ModelBundle::Build(plain->info(), runs, models, some);
  EXPECT_NE(bad.status().message().find("positioner ids for 18 of 19 robots"), std::string::npos)
      << bad.status();
}

TEST_F(BundleTest, DecisionValuesEqualLibsvms) {
  const std::string model_path = dir_ + "/r4.model";
  ASSERT_TRUE(WriteLibsvmModel(*bundle_, 4, model_path).ok());
  svm_model* m = svm_load_model(model_path.c_str());  // a test, not a serving thread
  ASSERT_NE(m, nullptr);
  const RobotModel& rm = bundle_->model(4);
  const size_t d = static_cast<size_t>(rm.svm.dimension);
  const std::vector<double> sv = bundle_->SupportVectorFeatures(4);
  Rng rng(8);
  for (int q = 0; q < 10000; ++q) {
    std::vector<double> x(d);
    std::vector<svm_node> nodes(d + 1);
    for (size_t j = 0; j < d; ++j) {
      x[j] = rng.Uniform(-1.2, 1.2);
      nodes[j] = {static_cast<int>(j + 1), x[j]};
    }
    nodes[d] = {-1, 0};
    double libsvm_value = 0;
    svm_predict_values(m, nodes.data(), &libsvm_value);
    const double ours = DecisionValue(rm.svm, sv.data(), x.data());
    ASSERT_NEAR(ours, libsvm_value, 1e-9 * std::max(1.0, std::abs(libsvm_value))) << q;
  }
  svm_free_and_destroy_model(&m);
}

TEST_F(BundleTest, CorruptBundleIsRefused) {
  std::string bytes;
  {
    std::ifstream in(path_, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  bytes[bytes.size() / 2] ^= 0x10;
  const std::string bad = dir_ + "/bad.bundle";
  std::ofstream(bad, std::ios::binary) << bytes;
  auto b = ModelBundle::Load(bad);
  EXPECT_EQ(b.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(b.status().message().find("checksum mismatch"), std::string::npos) << b.status();
}

TEST_F(BundleTest, TruncatedBundleIsRefused) {
  std::filesystem::resize_file(path_, std::filesystem::file_size(path_) - 100);
  auto b = ModelBundle::Load(path_);
  EXPECT_EQ(b.status().code(), absl::StatusCode::kDataLoss) << b.status();
}

TEST_F(BundleTest, OtherFilesAreRefused) {
  const std::string text = dir_ + "/x.bundle";
  std::ofstream(text) << "hello, this is not a bundle at all";
  auto b = ModelBundle::Load(text);
  EXPECT_EQ(b.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(b.status().message().find("bad magic"), std::string::npos);
  EXPECT_EQ(ModelBundle::Load(dir_ + "/none").status().code(), absl::StatusCode::kNotFound);
}

TEST(HyperTable, NearestTypeAndFiles) {
  const HyperTable paper = HyperTable::PaperCaseI(Scenario::kConstrained);
  EXPECT_DOUBLE_EQ(paper.For(6).omega1, 0.277);
  EXPECT_DOUBLE_EQ(paper.For(3).sigma, 1.47);
  const HyperTable sparse({{2, {0.1, 1, 0}}, {6, {0.6, 2, 0}}});
  EXPECT_DOUBLE_EQ(sparse.For(5).omega1, 0.6);
  EXPECT_DOUBLE_EQ(sparse.For(4).omega1, 0.1);  // tie: the smaller type
  const std::string dir = testing::TempDir("hyper");
  ASSERT_TRUE(HyperTable({{4, {0.3, 1.1, 21}}}).WriteCsv(dir + "/h.csv").ok());
  auto back = HyperTable::ReadCsv(dir + "/h.csv");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->For(4).knn_k, 21);
  std::ofstream(dir + "/bad.csv") << "neighbourhood_type,omega1,sigma\n6,-1,2\n";
  auto bad = HyperTable::ReadCsv(dir + "/bad.csv");
  EXPECT_NE(bad.status().message().find("bad.csv:2"), std::string::npos) << bad.status();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace astroconv
