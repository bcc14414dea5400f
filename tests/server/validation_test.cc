// server/validation.h: each rule a request must pass, and its message, without a server.
#include "server/validation.h"

#include <cmath>
#include <limits>

#include "gtest/gtest.h"

namespace astroconv::server {
namespace {

// Three robots on a line 30 mm apart; reach 7.6..22.4 mm.
LayoutRules Rules(Scenario scenario) {
  LayoutRules r;
  r.bases = {{0, 0}, {30, 0}, {60, 0}};
  r.scenario = scenario;
  r.constrained_parity = Parity::kClockwise;
  r.max_candidates = 4;
  return r;
}

v1::Assignment Valid(v1::Parity parity = v1::PARITY_UNSPECIFIED) {
  v1::Assignment a;
  for (int id : {2, 0, 1}) {  // any order
    v1::RobotTarget* t = a.add_targets();
    t->set_robot_id(id);
    t->set_x_mm(30.0 * id + 10.0);
    t->set_y_mm(5.0);
    t->set_parity(parity);
  }
  return a;
}

// The message of ToTargets for `a`, or "" when it is valid.
std::string Check(const v1::Assignment& a, Scenario scenario = Scenario::kConstrained) {
  Vec2 targets[3];
  Parity parity[3];
  const grpc::Status s = ToTargets(a, Rules(scenario), "assignment", targets, parity);
  if (s.ok()) return "";
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  return s.error_message();
}

TEST(Validation, AValidAssignmentFillsTheArraysByRobotId) {
  Vec2 targets[3];
  Parity parity[3];
  ASSERT_TRUE(ToTargets(Valid(v1::PARITY_COUNTER_CLOCKWISE), Rules(Scenario::kGeneralized), "a",
                        targets, parity)
                  .ok());
  for (int id = 0; id < 3; ++id) {
    EXPECT_EQ(targets[id].x, 30.0 * id + 10.0);
    EXPECT_EQ(parity[id], Parity::kCounterClockwise);
  }
  EXPECT_EQ(Check(Valid()), "");                      // constrained: unspecified parity
  EXPECT_EQ(Check(Valid(v1::PARITY_CLOCKWISE)), "");  // or the bundle's own
}

TEST(Validation, EachRuleNamesTheFieldAndTheRobot) {
  v1::Assignment a = Valid();
  a.set_label(std::string(kMaxLabelBytes + 1, 'x'));
  EXPECT_EQ(Check(a), "assignment.label: 257 bytes; a label has at most 256");
  a.set_label(std::string(kMaxLabelBytes, 'x'));
  EXPECT_EQ(Check(a), "");

  EXPECT_EQ(Check(v1::Assignment()),
            "assignment.targets: empty; give every robot of the layout (0..2) exactly once");

  a = Valid();
  a.mutable_targets(1)->set_robot_id(3);
  EXPECT_EQ(Check(a),
            "assignment.targets[1].robot_id: unknown robot 3 (the layout has robots 0..2)");
  a.mutable_targets(1)->set_robot_id(-1);
  EXPECT_EQ(Check(a),
            "assignment.targets[1].robot_id: unknown robot -1 (the layout has robots 0..2)");

  a = Valid();
  a.mutable_targets(2)->set_robot_id(2);
  EXPECT_EQ(Check(a),
            "assignment.targets[2].robot_id: robot 2 given twice (also assignment.targets[0])");

  a = Valid();
  a.mutable_targets(0)->set_x_mm(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(Check(a), "assignment.targets[0] (robot 2).x_mm: not a finite number");
  a = Valid();
  a.mutable_targets(0)->set_y_mm(std::numeric_limits<double>::infinity());
  EXPECT_EQ(Check(a), "assignment.targets[0] (robot 2).y_mm: not a finite number");

  a = Valid();
  a.mutable_targets(1)->set_x_mm(1e308);
  EXPECT_EQ(
      Check(a),
      "assignment.targets[1] (robot 0): target (1e+308, 5) is 1e+308 mm from the robot's base; "
      "its reach is 7.6..22.4 mm");
  a.mutable_targets(1)->set_x_mm(1.0);
  a.mutable_targets(1)->set_y_mm(1.0);
  EXPECT_NE(Check(a).find("is 1.414214 mm from the robot's base"), std::string::npos);

  EXPECT_EQ(Check(Valid(), Scenario::kGeneralized),
            "assignment.targets[0] (robot 2).parity: required by a generalized bundle "
            "(PARITY_CLOCKWISE or "
            "PARITY_COUNTER_CLOCKWISE)");
  a = Valid();
  a.mutable_targets(0)->set_parity(static_cast<v1::Parity>(7));
  EXPECT_EQ(Check(a), "assignment.targets[0] (robot 2).parity: invalid value 7");
  EXPECT_EQ(Check(Valid(v1::PARITY_COUNTER_CLOCKWISE)),
            "assignment.targets[0] (robot 2).parity: the constrained bundle was trained with "
            "PARITY_CLOCKWISE for "
            "every robot");

  a = Valid();
  a.mutable_targets()->RemoveLast();
  EXPECT_EQ(Check(a),
            "assignment.targets: robot 1 missing (2 of 3 robots given; every robot exactly once)");
}

// Robots by SDSS-V positioner id, offline robots, and kaiju-style configurations.
TEST(Validation, PositionerIdsOfflineRobotsAndConfigurations) {
  LayoutRules rules = Rules(Scenario::kConstrained);
  Vec2 targets[3];
  Parity parity[3];
  std::uint8_t offline[3] = {9, 9, 9};
  v1::Assignment a = Valid();
  a.mutable_targets(0)->set_robot_id(0);
  a.mutable_targets(0)->set_positioner_id(1200);  // robot 2
  EXPECT_EQ(ToTargets(a, rules, "a", targets, parity).error_message(),
            "a.targets[0].positioner_id: this bundle does not name its robots by SDSS-V "
            "positioner ids (only sdss-v-apo bundles do); give robot_id (0..2)");
  rules.robot_of_positioner = {{1000, 0}, {1100, 1}, {1200, 2}};
  ASSERT_TRUE(ToTargets(a, rules, "a", targets, parity, offline).ok());
  EXPECT_EQ(targets[2].x, 70.0);
  EXPECT_EQ(offline[0] + offline[1] + offline[2], 0);
  a.mutable_targets(0)->set_positioner_id(1300);
  EXPECT_EQ(ToTargets(a, rules, "a", targets, parity).error_message(),
            "a.targets[0].positioner_id: unknown positioner 1300");
  a.mutable_targets(0)->set_positioner_id(1000);  // robot 0, also targets[1]
  a.mutable_targets(0)->set_x_mm(10.0);
  EXPECT_EQ(ToTargets(a, rules, "a", targets, parity).error_message(),
            "a.targets[1].robot_id: robot 0 given twice (also a.targets[0])");
  a.mutable_targets(0)->set_robot_id(2);
  EXPECT_EQ(ToTargets(a, rules, "a", targets, parity).error_message(),
            "a.targets[0]: both robot_id 2 and positioner_id 1000; give one of them");

  // Offline: Predict only; any parity, even in a constrained bundle.
  a = Valid();
  a.mutable_targets(1)->set_offline(true);  // robot 0
  a.mutable_targets(1)->set_parity(v1::PARITY_COUNTER_CLOCKWISE);
  EXPECT_EQ(ToTargets(a, rules, "a", targets, parity).error_message(),
            "a.targets[1] (robot 0).offline: offline robots are taken by Predict only");
  ASSERT_TRUE(ToTargets(a, rules, "a", targets, parity, offline).ok());
  EXPECT_EQ(offline[0], 1);
  EXPECT_EQ(offline[1] + offline[2], 0);
  EXPECT_EQ(parity[0], Parity::kCounterClockwise);

  // A configuration: forward kinematics, parity from beta, names, buffer and destination.
  v1::Configuration c;
  c.set_collision_buffer_mm(2.0);
  c.set_label("kaiju");
  auto add = [&c](int positioner, double alpha, double beta, bool off = false) {
    v1::RobotConfiguration* r = c.add_robots();
    r->set_positioner_id(positioner);
    r->set_alpha_deg(alpha);
    r->set_beta_deg(beta);
    r->set_dest_alpha_deg(0.0);
    r->set_dest_beta_deg(180.0);
    r->set_is_offline(off);
    return r;
  };
  add(1100, 90.0, 90.0);          // robot 1 at (30, 0): alpha arm to (30, 7.4), beta to (15, 7.4)
  add(1000, 0.0, 180.0);          // folded: (0 + 7.4 - 15, 0)
  add(1200, 180.0, 200.0, true);  // offline, beta of the other parity
  v1::Assignment out;
  ASSERT_TRUE(ConfigurationToAssignment(c, rules, &out).ok());
  EXPECT_EQ(out.label(), "kaiju");
  ASSERT_EQ(out.targets_size(), 3);
  EXPECT_EQ(out.targets(0).robot_id(), 1);
  EXPECT_NEAR(out.targets(0).x_mm(), 15.0, 1e-12);
  EXPECT_NEAR(out.targets(0).y_mm(), 7.4, 1e-12);
  EXPECT_EQ(out.targets(0).parity(), v1::PARITY_CLOCKWISE);
  EXPECT_NEAR(out.targets(1).x_mm(), -7.6, 1e-12);
  EXPECT_NEAR(out.targets(1).y_mm(), 0.0, 1e-12);
  EXPECT_EQ(out.targets(1).parity(), v1::PARITY_CLOCKWISE);  // 180: the bundle's own
  EXPECT_TRUE(out.targets(2).offline());
  EXPECT_EQ(out.targets(2).parity(), v1::PARITY_COUNTER_CLOCKWISE);
  ASSERT_TRUE(ToTargets(out, rules, "configuration", targets, parity, offline).ok());
  EXPECT_EQ(offline[2], 1);
  // The folded robot is at the edge of its reach and still accepted.
  EXPECT_NEAR(Norm(targets[0] - rules.bases[0]), 7.6, 1e-9);

  v1::Configuration wrong = c;
  wrong.set_collision_buffer_mm(1.5);
  EXPECT_EQ(ConfigurationToAssignment(wrong, rules, &out).error_message(),
            "configuration.collision_buffer_mm: 1.5 mm, but the bundle was trained with a "
            "collision buffer of 2 mm; its predictions hold for that buffer only");
  wrong = c;
  wrong.mutable_robots(0)->set_beta_deg(250.0);
  EXPECT_EQ(ConfigurationToAssignment(wrong, rules, &out).error_message(),
            "configuration.robots[0] (robot 1): beta 250 deg is the PARITY_COUNTER_CLOCKWISE "
            "parity; the constrained bundle was trained with PARITY_CLOCKWISE for every robot");
  EXPECT_TRUE(ConfigurationToAssignment(wrong, Rules(Scenario::kGeneralized), &out)
                  .error_message()
                  .find("positioner_id: this bundle does not name") != std::string::npos);
  wrong = c;
  wrong.mutable_robots(1)->set_dest_beta_deg(170.0);
  EXPECT_EQ(ConfigurationToAssignment(wrong, rules, &out).error_message(),
            "configuration.robots[1] (robot 0): destination (0, 170) deg; astroconv predicts the "
            "coordination between the folded formation (0, 180) and the targets");
  wrong = c;
  wrong.mutable_robots(1)->set_alpha_deg(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(ConfigurationToAssignment(wrong, rules, &out).error_message(),
            "configuration.robots[1] (robot 0): alpha nan, beta 180 deg; both must be in [0, 360]");
  wrong = c;
  wrong.mutable_robots()->RemoveLast();
  ASSERT_TRUE(ConfigurationToAssignment(wrong, rules, &out).ok());
  EXPECT_EQ(ToTargets(out, rules, "configuration", targets, parity, offline).error_message(),
            "configuration.targets: robot 2 missing (2 of 3 robots given; every robot exactly "
            "once)");
}

TEST(Validation, ThresholdAndRankLimits) {
  EXPECT_TRUE(ValidateThreshold(false, -5.0).ok());  // absent: not checked
  for (double ok : {0.0, 0.5, 1.0}) EXPECT_TRUE(ValidateThreshold(true, ok).ok());
  for (double bad : {-0.01, 1.01, std::numeric_limits<double>::quiet_NaN()}) {
    const grpc::Status s = ValidateThreshold(true, bad);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(s.error_message().find("min_convergence_rate"), std::string::npos);
  }
  const LayoutRules rules = Rules(Scenario::kConstrained);
  v1::RankRequest r;
  EXPECT_EQ(ValidateRank(r, rules).error_message(),
            "candidates: empty; give at least one assignment");
  for (int k = 0; k < 5; ++k) *r.add_candidates() = Valid();
  EXPECT_EQ(ValidateRank(r, rules).error_message(),
            "candidates: 5 assignments; this server takes at most 4 per call");
  r.mutable_candidates()->RemoveLast();
  EXPECT_TRUE(ValidateRank(r, rules).ok());
  r.set_top_k(-1);
  EXPECT_EQ(ValidateRank(r, rules).error_message(), "top_k: -1 is negative");
  r.set_top_k(2);
  r.set_min_convergence_rate(2.0);
  EXPECT_EQ(ValidateRank(r, rules).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

// The largest legitimate request for SDSS-V's 487 robots and 1024 candidates (the server's
// default message limit is 4 KiB more: 13,238,287 bytes), growing with both.
TEST(Validation, LargestLegitimateRequest) {
  EXPECT_EQ(MaxLegitimateRequestBytes(487, 1024), 13'234'191);
  EXPECT_LT(MaxLegitimateRequestBytes(487, 16), MaxLegitimateRequestBytes(487, 1024));
  EXPECT_LT(MaxLegitimateRequestBytes(100, 1024), MaxLegitimateRequestBytes(487, 1024));
}

}  // namespace
}  // namespace astroconv::server
