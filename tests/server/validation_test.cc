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
// default message limit is 4 KiB more: 12,739,599 bytes), growing with both.
TEST(Validation, LargestLegitimateRequest) {
  EXPECT_EQ(MaxLegitimateRequestBytes(487, 1024), 12'735'503);
  EXPECT_LT(MaxLegitimateRequestBytes(487, 16), MaxLegitimateRequestBytes(487, 1024));
  EXPECT_LT(MaxLegitimateRequestBytes(100, 1024), MaxLegitimateRequestBytes(487, 1024));
}

}  // namespace
}  // namespace astroconv::server
