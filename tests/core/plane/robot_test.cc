#include "core/plane/robot.h"

#include <cmath>
#include <numbers>

#include "core/base/random.h"
#include "gtest/gtest.h"

namespace astroconv {
namespace {

TEST(Robot, FoldedPoseGeometry) {
  const ArmLengths arms;
  const Segment beta = BetaArm(arms, {0, 0}, kFoldedPose);
  EXPECT_NEAR(beta.a.x, 7.4, 1e-12);
  EXPECT_NEAR(beta.a.y, 0.0, 1e-12);
  EXPECT_NEAR(beta.b.x, -7.6, 1e-12);
  EXPECT_NEAR(beta.b.y, 0.0, 1e-9);
}

TEST(Robot, ForwardKinematicsIsEquationOne) {
  const ArmLengths arms;
  const Vec2 base{100, -50};
  const Pose pose{30.0, 45.0};
  const double t = 30.0 * std::numbers::pi / 180, p = 45.0 * std::numbers::pi / 180;
  const Vec2 q = ForwardKinematics(arms, base, pose);
  EXPECT_NEAR(q.x, 100 + 7.4 * std::cos(t) + 15 * std::cos(t + p), 1e-12);
  EXPECT_NEAR(q.y, -50 + 7.4 * std::sin(t) + 15 * std::sin(t + p), 1e-12);
}

TEST(Robot, InverseOfForwardForRandomReachablePointsBothParities) {
  const ArmLengths arms;
  Rng rng(7);
  const Vec2 base{22.4, 19.4};
  for (int k = 0; k < 20000; ++k) {
    const double r = std::sqrt(rng.Uniform(arms.min_reach_mm() * arms.min_reach_mm(),
                                           arms.max_reach_mm() * arms.max_reach_mm()));
    const double th = rng.Uniform(-std::numbers::pi, std::numbers::pi);
    const Vec2 target = base + Vec2{r * std::cos(th), r * std::sin(th)};
    for (Parity parity : {Parity::kClockwise, Parity::kCounterClockwise}) {
      auto pose = InverseKinematics(arms, base, target, parity);
      ASSERT_TRUE(pose.ok()) << pose.status();
      EXPECT_GE(pose->alpha_deg, 0.0);
      EXPECT_LT(pose->alpha_deg, 360.0);
      if (parity == Parity::kClockwise) {
        EXPECT_GE(pose->beta_deg, 0.0);
        EXPECT_LE(pose->beta_deg, 180.0);
      } else {
        EXPECT_GE(pose->beta_deg, 180.0);
        EXPECT_LE(pose->beta_deg, 360.0);
      }
      const Vec2 back = ForwardKinematics(arms, base, *pose);
      ASSERT_NEAR(back.x, target.x, 1e-7) << k;
      ASSERT_NEAR(back.y, target.y, 1e-7) << k;
    }
  }
}

TEST(Robot, TheTwoParitiesAreMirrorSolutions) {
  const ArmLengths arms;
  auto cw = InverseKinematics(arms, {0, 0}, {15, 5}, Parity::kClockwise);
  auto ccw = InverseKinematics(arms, {0, 0}, {15, 5}, Parity::kCounterClockwise);
  ASSERT_TRUE(cw.ok());
  ASSERT_TRUE(ccw.ok());
  EXPECT_NEAR(cw->beta_deg + ccw->beta_deg, 360.0, 1e-9);
}

TEST(Robot, UnreachableTargetsAreRefused) {
  const ArmLengths arms;
  EXPECT_FALSE(IsReachable(arms, {0, 0}, {5, 0}));
  EXPECT_FALSE(IsReachable(arms, {0, 0}, {22.5, 0}));
  EXPECT_TRUE(IsReachable(arms, {0, 0}, {7.6, 0}));
  EXPECT_TRUE(IsReachable(arms, {0, 0}, {0, 22.4}));
  auto pose = InverseKinematics(arms, {0, 0}, {30, 0}, Parity::kClockwise);
  EXPECT_EQ(pose.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_NE(pose.status().message().find("reach"), std::string::npos);
}

TEST(Robot, EdgesOfTheAnnulus) {
  const ArmLengths arms;
  auto out = InverseKinematics(arms, {0, 0}, {22.4, 0}, Parity::kClockwise);
  ASSERT_TRUE(out.ok());
  EXPECT_NEAR(out->beta_deg, 0.0, 1e-5);  // acos is ill-conditioned at 1
  auto in = InverseKinematics(arms, {0, 0}, {-7.6, 0}, Parity::kCounterClockwise);
  ASSERT_TRUE(in.ok());
  EXPECT_NEAR(in->beta_deg, 180.0, 1e-5);
}

TEST(Robot, ParseParity) {
  EXPECT_EQ(*ParseParity("0"), Parity::kClockwise);
  EXPECT_EQ(*ParseParity("ccw"), Parity::kCounterClockwise);
  EXPECT_EQ(ParseParity("2").status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace astroconv
