#include "core/plane/collision.h"

#include "gtest/gtest.h"

namespace astroconv {
namespace {

TEST(CollisionModel, NeighboursFoldedDoNotCollide) {
  const ArmLengths arms;
  const CollisionModel model;
  const Segment a = BetaArm(arms, {0, 0}, kFoldedPose);
  const Segment b = BetaArm(arms, {22.4, 0}, kFoldedPose);
  // a spans x in [-7.6, 7.4], b spans [14.8, 29.8]: gap 7.4, clearance 7.4 - 4.
  EXPECT_NEAR(model.RobotClearance(a, b), 3.4, 1e-9);
  EXPECT_FALSE(model.RobotsCollide(a, b));
}

TEST(CollisionModel, ArmsPointingAtEachOtherCollide) {
  const ArmLengths arms;
  const CollisionModel model;
  const Segment a = BetaArm(arms, {0, 0}, {0.0, 0.0});       // fibre at (22.4, 0)
  const Segment b = BetaArm(arms, {22.4, 0}, {180.0, 0.0});  // fibre at (0, 0)
  EXPECT_TRUE(model.RobotsCollide(a, b));
  EXPECT_LT(model.RobotClearance(a, b), 0.0);
}

TEST(CollisionModel, ThresholdIsTwiceTheBuffer) {
  const CollisionModel model{2.0, 1.5};
  const Segment a{{0, 0}, {15, 0}};
  EXPECT_FALSE(model.RobotsCollide(a, {{0, 4.01}, {15, 4.01}}));
  EXPECT_TRUE(model.RobotsCollide(a, {{0, 3.99}, {15, 3.99}}));
  const CollisionModel small{1.5, 1.5};
  EXPECT_FALSE(small.RobotsCollide(a, {{0, 3.01}, {15, 3.01}}));
}

TEST(CollisionModel, FiducialThresholdIsBufferPlusRadius) {
  const CollisionModel model{2.0, 1.5};
  const Segment beta{{0, 0}, {15, 0}};
  EXPECT_TRUE(model.FiducialCollides({7, 3.49}, beta));
  EXPECT_FALSE(model.FiducialCollides({7, 3.51}, beta));
  EXPECT_TRUE(model.FiducialCollides({-3.4, 0}, beta));  // beyond the end, within the cap
  EXPECT_NEAR(model.FiducialClearance({7, 5}, beta), 1.5, 1e-12);
}

TEST(CollisionModel, Ranges) {
  const ArmLengths arms;
  const CollisionModel model;
  EXPECT_DOUBLE_EQ(model.RobotPairRangeMm(arms), 48.8);
  EXPECT_DOUBLE_EQ(model.FiducialRangeMm(arms), 25.9);
}

}  // namespace
}  // namespace astroconv
