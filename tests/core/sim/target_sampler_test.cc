#include "core/sim/target_sampler.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "gtest/gtest.h"

namespace astroconv {
namespace {

// Kolmogorov-Smirnov distance of `u` from U(0, 1).
double KsDistance(std::vector<double> u) {
  std::sort(u.begin(), u.end());
  double d = 0.0;
  const double n = static_cast<double>(u.size());
  for (size_t i = 0; i < u.size(); ++i) {
    const double di = static_cast<double>(i);
    d = std::max({d, (di + 1) / n - u[i], u[i] - di / n});
  }
  return d;
}

class SamplerTest : public ::testing::Test {
 protected:
  FocalPlane plane_ = FocalPlane::SdssV487();
  ArmLengths arms_;
  CollisionModel collision_;
  PoseGrid grid_;
};

TEST_F(SamplerTest, TargetsAreReachableAndRadiusSquaredIsUniform) {
  SamplerOptions options;
  options.decollide = false;  // the paper's law, undistorted
  const TargetSampler sampler(plane_, arms_, collision_, grid_, options);
  std::vector<double> r2, angle;
  const double lo = arms_.min_reach_mm() * arms_.min_reach_mm();
  const double hi = arms_.max_reach_mm() * arms_.max_reach_mm();
  for (int run = 0; run < 20; ++run) {
    Rng rng(RunSeed(3, static_cast<std::uint64_t>(run)));
    auto a = sampler.Sample(rng);
    ASSERT_TRUE(a.ok()) << a.status();
    ASSERT_EQ(a->targets.size(), 487u);
    for (int i = 0; i < plane_.robot_count(); ++i) {
      const Vec2 d = a->targets[static_cast<size_t>(i)] - plane_.robot(i).base;
      ASSERT_TRUE(IsReachable(arms_, plane_.robot(i).base, a->targets[static_cast<size_t>(i)]));
      r2.push_back((Dot(d, d) - lo) / (hi - lo));
      angle.push_back((std::atan2(d.y, d.x) + std::numbers::pi) / (2 * std::numbers::pi));
    }
  }
  const double critical = 1.95 / std::sqrt(static_cast<double>(r2.size()));  // alpha = 0.001
  EXPECT_LT(KsDistance(r2), critical);
  EXPECT_LT(KsDistance(angle), critical);
  // And the test can fail: r (not r^2) uniform is far from it.
  std::vector<double> r;
  for (double v : r2)
    r.push_back((std::sqrt(lo + v * (hi - lo)) - std::sqrt(lo)) / (std::sqrt(hi) - std::sqrt(lo)));
  EXPECT_GT(KsDistance(r), critical);
}

TEST_F(SamplerTest, DecollidedTargetPosesDoNotCollide) {
  const TargetSampler sampler(plane_, arms_, collision_, grid_, SamplerOptions{});
  for (int run = 0; run < 5; ++run) {
    Rng rng(RunSeed(11, static_cast<std::uint64_t>(run)));
    auto a = sampler.Sample(rng);
    ASSERT_TRUE(a.ok());
    std::vector<Segment> beta;
    for (int i = 0; i < plane_.robot_count(); ++i) {
      auto pose = InverseKinematics(arms_, plane_.robot(i).base, a->targets[static_cast<size_t>(i)],
                                    a->parity[static_cast<size_t>(i)]);
      ASSERT_TRUE(pose.ok());
      beta.push_back(BetaArm(arms_, plane_.robot(i).base, grid_.ToPose(grid_.Round(*pose))));
    }
    for (auto [i, j] : plane_.RobotPairsWithin(collision_.RobotPairRangeMm(arms_))) {
      ASSERT_FALSE(
          collision_.RobotsCollide(beta[static_cast<size_t>(i)], beta[static_cast<size_t>(j)]))
          << i << " " << j;
    }
  }
}

TEST_F(SamplerTest, WithoutDecollisionSomeTargetPosesCollide) {
  SamplerOptions options;
  options.decollide = false;
  const TargetSampler sampler(plane_, arms_, collision_, grid_, options);
  Rng rng(5);
  auto a = sampler.Sample(rng);
  ASSERT_TRUE(a.ok());
  int collisions = 0;
  for (auto [i, j] : plane_.RobotPairsWithin(collision_.RobotPairRangeMm(arms_))) {
    auto pi = InverseKinematics(arms_, plane_.robot(i).base, a->targets[static_cast<size_t>(i)],
                                a->parity[static_cast<size_t>(i)]);
    auto pj = InverseKinematics(arms_, plane_.robot(j).base, a->targets[static_cast<size_t>(j)],
                                a->parity[static_cast<size_t>(j)]);
    collisions += collision_.RobotsCollide(BetaArm(arms_, plane_.robot(i).base, *pi),
                                           BetaArm(arms_, plane_.robot(j).base, *pj));
  }
  EXPECT_GT(collisions, 0);
}

TEST_F(SamplerTest, ScenariosSetParities) {
  SamplerOptions constrained;
  constrained.constrained_parity = Parity::kCounterClockwise;
  Rng rng(1);
  auto c = TargetSampler(plane_, arms_, collision_, grid_, constrained).Sample(rng);
  ASSERT_TRUE(c.ok());
  for (Parity p : c->parity) EXPECT_EQ(p, Parity::kCounterClockwise);
  SamplerOptions generalized;
  generalized.scenario = Scenario::kGeneralized;
  auto g = TargetSampler(plane_, arms_, collision_, grid_, generalized).Sample(rng);
  ASSERT_TRUE(g.ok());
  const long ones = std::count(g->parity.begin(), g->parity.end(), Parity::kCounterClockwise);
  EXPECT_GT(ones, 487 / 2 - 60);
  EXPECT_LT(ones, 487 / 2 + 60);
}

TEST_F(SamplerTest, SameSeedSameAssignment) {
  const TargetSampler sampler(plane_, arms_, collision_, grid_, SamplerOptions{});
  Rng r1(RunSeed(9, 4)), r2(RunSeed(9, 4)), r3(RunSeed(9, 5));
  auto a = sampler.Sample(r1), b = sampler.Sample(r2), c = sampler.Sample(r3);
  for (size_t i = 0; i < a->targets.size(); ++i) {
    EXPECT_EQ(a->targets[i].x, b->targets[i].x);
    EXPECT_EQ(a->targets[i].y, b->targets[i].y);
  }
  EXPECT_NE(a->targets[0].x, c->targets[0].x);
}

TEST_F(SamplerTest, FocalPlaneRadiusCutsTheAnnuli) {
  SamplerOptions options;
  options.r_max_mm = 250.0;  // inside the outer robots' reach (their bases are at up to 258 mm)
  const TargetSampler sampler(plane_, arms_, collision_, grid_, options);
  Rng rng(2);
  auto a = sampler.Sample(rng);
  ASSERT_TRUE(a.ok());
  for (const Vec2& t : a->targets) EXPECT_LE(Norm(t), 250.0 + 1e-9);
}

TEST_F(SamplerTest, ImpossibleLayoutIsReported) {
  SamplerOptions options;
  options.r_max_mm = 10.0;  // most robots cannot reach inside it
  options.max_draws_per_robot = 20;
  options.max_restarts = 1;
  const TargetSampler sampler(plane_, arms_, collision_, grid_, options);
  Rng rng(2);
  EXPECT_EQ(sampler.Sample(rng).status().code(), absl::StatusCode::kResourceExhausted);
}

TEST(Scenario, Parse) {
  EXPECT_EQ(*ParseScenario("generalized"), Scenario::kGeneralized);
  EXPECT_EQ(ParseScenario("general").status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace astroconv
