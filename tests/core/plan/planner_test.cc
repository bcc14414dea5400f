// The planner loop's core (issue 13 §2, §4): the static rules, the baseline planner and the
// optimizer, against brute force on tiny fields; determinism; repair; refusals.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/eval/fast_evaluator.h"
#include "core/plan/assignment_file.h"
#include "core/plan/baseline_planner.h"
#include "core/plan/field.h"
#include "core/plan/optimizer.h"
#include "core/plan/plan_geometry.h"
#include "core/plane/assignment.h"
#include "gtest/gtest.h"
#include "tests/synthetic_bundle.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

// Every assignment of science targets to the robots (each robot one of its targets or none,
// each target once) that keeps the static rules at `parities`; calls visit(choice) with
// choice[i] = (target index or kSky, parity).
using Choice = std::vector<std::pair<int, Parity>>;
void EnumerateAssignments(const Field& field, const PlanGeometry& geo,
                          const std::vector<Parity>& parities, bool allow_sky,
                          const std::function<void(const Choice&)>& visit) {
  const int n = geo.robots();
  Choice choice(static_cast<size_t>(n), {kSky, parities[0]});
  std::vector<std::optional<Segment>> arms(static_cast<size_t>(n));
  std::vector<char> used(field.targets().size(), 0);
  std::function<void(int)> rec = [&](int i) {
    if (i == n) {
      visit(choice);
      return;
    }
    const size_t u = static_cast<size_t>(i);
    if (allow_sky) {
      choice[u] = {kSky, parities[0]};
      arms[u].reset();
      rec(i + 1);
    }
    for (int t : field.TargetsOf(i)) {
      if (used[static_cast<size_t>(t)]) continue;
      for (Parity p : parities) {
        const auto arm = geo.Arm(i, field.targets()[static_cast<size_t>(t)].position, p);
        if (!arm) continue;
        bool clear = true;
        for (int j = 0; j < i && clear; ++j)
          if (arms[static_cast<size_t>(j)]) clear = geo.Clear(*arm, *arms[static_cast<size_t>(j)]);
        if (!clear) continue;
        used[static_cast<size_t>(t)] = 1;
        choice[u] = {t, p};
        arms[u] = arm;
        rec(i + 1);
        used[static_cast<size_t>(t)] = 0;
        arms[u].reset();
      }
    }
  };
  rec(0);
}

double ValueOf(const Choice& c, const Field& field) {
  double v = 0.0;
  for (const auto& [t, p] : c)
    if (t != kSky)
      v += PriorityWeight(field.targets()[static_cast<size_t>(t)].priority, field.priorities());
  return v;
}

TEST(PlanGeometry, ChecksReachOncePerTargetAndTheBuffer) {
  const FocalPlane plane = *FocalPlane::Hexagonal(7);
  const PlanGeometry geo(plane, ArmLengths{}, CollisionModel{});
  const Field field = *Field::Generate(plane, ArmLengths{}, FieldOptions{}, 3);
  BaselineOptions bo;
  auto base = PlanBaseline(field, geo, bo);
  ASSERT_TRUE(base.ok()) << base.status();
  EXPECT_TRUE(geo.Check(base->assignment, field).ok());
  // The simulator's own rule agrees.
  EXPECT_TRUE(CheckAssignment(base->assignment.ToAssignment(), plane, ArmLengths{},
                              CollisionModel{}, PoseGrid{})
                  .ok());
  // A target given twice.
  PlannedAssignment twice = base->assignment;
  int a = -1, b = -1;
  for (int i = 0; i < 7; ++i) {
    if (twice.target[static_cast<size_t>(i)] == kSky) continue;
    if (a < 0)
      a = i;
    else if (b < 0)
      b = i;
  }
  ASSERT_GE(b, 0);
  twice.target[static_cast<size_t>(b)] = twice.target[static_cast<size_t>(a)];
  auto s = geo.Check(twice, field);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("is given to robots"), std::string::npos) << s;
  // Out of reach.
  PlannedAssignment far = base->assignment;
  far.position[0] = plane.robot(0).base + Vec2{40.0, 0.0};
  far.target[0] = kSky;
  s = geo.Check(far, field);
  EXPECT_NE(s.message().find("robot 0: position"), std::string::npos) << s;
  // Two robots' arms inside the buffer: robot 1's fibre on robot 0's.
  PlannedAssignment clash = base->assignment;
  const Vec2 p0 = clash.position[0];
  for (int j = 1; j < 7; ++j) {
    if (!IsReachable(ArmLengths{}, plane.robot(j).base, p0)) continue;
    clash.position[static_cast<size_t>(j)] = p0;
    clash.target[static_cast<size_t>(j)] = kSky;
    s = geo.Check(clash, field);
    EXPECT_NE(s.message().find("collide at their targets"), std::string::npos) << s;
    break;
  }
}

// The integer program's optimum is brute force's on tiny fields, for both parity rules.
TEST(BaselinePlanner, FindsTheBruteForceOptimum) {
  const FocalPlane plane = *FocalPlane::Hexagonal(5);
  const PlanGeometry geo(plane, ArmLengths{}, CollisionModel{});
  for (const bool free_parity : {false, true}) {
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
      FieldOptions fo;
      fo.targets_per_robot = seed % 2 ? 1.0 : 1.6;  // scarce targets: choices matter
      const Field field = *Field::Generate(plane, ArmLengths{}, fo, seed);
      double best = 0.0;
      const std::vector<Parity> parities =
          free_parity ? std::vector<Parity>{Parity::kClockwise, Parity::kCounterClockwise}
                      : std::vector<Parity>{Parity::kClockwise};
      EnumerateAssignments(field, geo, parities, true,
                           [&](const Choice& c) { best = std::max(best, ValueOf(c, field)); });
      BaselineOptions bo;
      bo.seed = seed;
      bo.free_parity = free_parity;
      auto base = PlanBaseline(field, geo, bo);
      ASSERT_TRUE(base.ok()) << base.status();
      EXPECT_DOUBLE_EQ(base->value, best) << "seed " << seed << " free " << free_parity;
      EXPECT_TRUE(base->optimal);
      EXPECT_EQ(base->gap, 0.0);
      EXPECT_TRUE(geo.Check(base->assignment, field).ok());
      EXPECT_DOUBLE_EQ(AssignedValue(base->assignment, field), base->value);
      if (!free_parity) {
        for (Parity p : base->assignment.parity) EXPECT_EQ(p, Parity::kClockwise);
      }
    }
  }
}

TEST(BaselinePlanner, SeedsGiveTheSameValueAndDeterministicAssignments) {
  const FocalPlane plane = *FocalPlane::Hexagonal(37);
  const PlanGeometry geo(plane, ArmLengths{}, CollisionModel{});
  const Field field = *Field::Generate(plane, ArmLengths{}, FieldOptions{}, 11);
  BaselineOptions bo;
  bo.seed = 4;
  auto a = PlanBaseline(field, geo, bo);
  auto b = PlanBaseline(field, geo, bo);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->assignment.target, b->assignment.target);
  EXPECT_EQ(a->assignment.position, b->assignment.position);
  bo.seed = 5;
  auto c = PlanBaseline(field, geo, bo);
  ASSERT_TRUE(c.ok());
  EXPECT_DOUBLE_EQ(a->value, c->value);
  // Variants: other assignments of the same value and counts, each valid and reproducible.
  for (std::uint64_t s = 1; s <= 3; ++s) {
    auto v = BaselineVariant(a->assignment, field, geo, Parity::kClockwise, false, s, 20);
    auto w = BaselineVariant(a->assignment, field, geo, Parity::kClockwise, false, s, 20);
    ASSERT_TRUE(v.ok() && w.ok());
    EXPECT_TRUE(geo.Check(*v, field).ok());
    EXPECT_EQ(CountPerPriority(*v, field), CountPerPriority(a->assignment, field));
    EXPECT_EQ(v->target, w->target);
    EXPECT_NE(v->position, a->assignment.position);
  }
}

TEST(BaselinePlanner, WritesAFileThatReadsBackAsTheSameAssignment) {
  const FocalPlane plane = *FocalPlane::Hexagonal(19);
  const PlanGeometry geo(plane, ArmLengths{}, CollisionModel{});
  const Field field = *Field::Generate(plane, ArmLengths{}, FieldOptions{}, 2);
  auto base = PlanBaseline(field, geo, BaselineOptions{});
  ASSERT_TRUE(base.ok());
  const std::string path = testing::TempDir("planner") + "/a.csv";
  ASSERT_TRUE(WritePlannedCsv(path, field, {base->assignment}).ok());
  auto file = ReadAssignmentCsv(path, plane, Parity::kClockwise);
  ASSERT_TRUE(file.ok()) << file.status();
  ASSERT_EQ(file->assignments.size(), 1u);
  auto back = ToPlanned(file->assignments[0], file->target_ids[0], field);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->target, base->assignment.target);
  EXPECT_EQ(back->position, base->assignment.position);  // bit for bit
  EXPECT_EQ(back->parity, base->assignment.parity);
  // A target id the field does not have.
  std::vector<long long> ids = file->target_ids[0];
  for (auto& id : ids)
    if (id != kNoTargetId) {
      id = 99999;
      break;
    }
  auto bad = ToPlanned(file->assignments[0], ids, field);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("99999"), std::string::npos);
}

struct Tiny {
  FocalPlane plane;
  std::shared_ptr<const ModelBundle> bundle;
  std::unique_ptr<FastEvaluator> evaluator;
};

Tiny MakeTiny(int robots, Scenario scenario) {
  Tiny t{*FocalPlane::Hexagonal(robots), nullptr, nullptr};
  t.bundle = TrainSyntheticBundle(t.plane, scenario, FeatureSet::kPaper, true, 240);
  t.evaluator = *FastEvaluator::Create(t.bundle);
  return t;
}

// A tiny layout's bundle, a random field of it and the baseline's assignment.
struct Case {
  explicit Case(Tiny t) : tiny(std::move(t)) {}
  Tiny tiny;
  std::unique_ptr<PlanGeometry> geo;
  std::unique_ptr<Field> field;
  std::optional<BaselineResult> base;
  bool free_parity = false;
};

std::unique_ptr<Case> MakeCase(int robots, Scenario scenario, std::uint64_t field_seed) {
  auto c = std::make_unique<Case>(MakeTiny(robots, scenario));
  c->geo = std::make_unique<PlanGeometry>(c->tiny.plane, ArmLengths{}, CollisionModel{});
  c->field = std::make_unique<Field>(
      *Field::Generate(c->tiny.plane, ArmLengths{}, FieldOptions{}, field_seed));
  c->free_parity = scenario == Scenario::kGeneralized;
  BaselineOptions bo;
  bo.free_parity = c->free_parity;
  auto base = PlanBaseline(*c->field, *c->geo, bo);
  EXPECT_TRUE(base.ok()) << base.status();
  if (base.ok()) c->base = std::move(*base);
  return c;
}

// Keep-counts on a field where every robot gets a target: the optimizer's best over a few seeds
// is brute force's maximum of V over every valid assignment with the baseline's counts.
TEST(AssignmentOptimizer, FindsTheBruteForceOptimumOnTinyFields) {
  Tiny t = MakeTiny(4, Scenario::kConstrained);
  const PlanGeometry geo(t.plane, ArmLengths{}, CollisionModel{});
  int compared = 0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    FieldOptions fo;
    fo.targets_per_robot = 2.5;
    fo.priorities = 2;
    const Field field = *Field::Generate(t.plane, ArmLengths{}, fo, seed);
    BaselineOptions bo;
    bo.seed = seed;
    auto base = PlanBaseline(field, geo, bo);
    ASSERT_TRUE(base.ok());
    if (base->science != 4) continue;  // a robot on sky: sky positions are not enumerable
    const AssignmentOptimizer opt(*t.evaluator, field, geo, false);
    const std::vector<int> counts = CountPerPriority(base->assignment, field);
    double best = -1.0;
    std::string best_targets;
    EnumerateAssignments(field, geo, {Parity::kClockwise}, false, [&](const Choice& c) {
      PlannedAssignment a;
      for (const auto& [tg, p] : c) {
        a.target.push_back(tg);
        a.position.push_back(field.targets()[static_cast<size_t>(tg)].position);
        a.parity.push_back(p);
      }
      if (CountPerPriority(a, field) != counts) return;
      const double v = opt.Objective(a);
      if (v > best) {
        best = v;
        best_targets.clear();
        for (int tg : a.target) best_targets += std::to_string(tg) + " ";
      }
    });
    double found = -1.0;
    std::string found_targets;
    for (std::uint64_t s = 1; s <= 4; ++s) {
      OptimizerOptions oo;
      oo.seed = s;
      oo.max_moves = 3000;
      oo.budget_ms = 0;
      auto r = opt.Optimize(base->assignment, oo);
      ASSERT_TRUE(r.ok()) << r.status();
      EXPECT_TRUE(geo.Check(r->assignment, field).ok());
      EXPECT_EQ(CountPerPriority(r->assignment, field), counts);
      EXPECT_GE(r->objective_after, r->objective_before - 1e-12);
      EXPECT_NEAR(r->objective_after, opt.Objective(r->assignment), 1e-12);
      if (r->objective_after > found) {
        found = r->objective_after;
        found_targets.clear();
        for (int tg : r->assignment.target) found_targets += std::to_string(tg) + " ";
      }
    }
    EXPECT_NEAR(found, best, 1e-12)
        << "field seed " << seed << ": best " << best_targets << ", found " << found_targets;
    ++compared;
  }
  EXPECT_GE(compared, 3);
}

// On a layout wide enough for moves far apart, one batch's compatible improving moves are all
// taken, and the values stay exact (the result is what a fresh evaluation gives, to the bit).
TEST(AssignmentOptimizer, TakesABatchsCompatibleMovesTogether) {
  for (const Scenario scenario : {Scenario::kConstrained, Scenario::kGeneralized}) {
    const auto c = MakeCase(91, scenario, 3);
    const Tiny& t = c->tiny;
    const PlanGeometry& geo = *c->geo;
    const Field& field = *c->field;
    const auto& base = c->base;
    const AssignmentOptimizer opt(*t.evaluator, field, geo, c->free_parity);
    OptimizerOptions oo;
    oo.max_moves = 320;
    oo.budget_ms = 0;
    oo.batch = 32;
    auto r = opt.Optimize(base->assignment, oo);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->evaluations, 10);
    EXPECT_GT(r->moves_accepted, r->evaluations) << "no batch took two moves";
    std::vector<double> fresh;
    EXPECT_EQ(r->objective_after, opt.Objective(r->assignment, &fresh));
    EXPECT_EQ(r->probability, fresh);
    EXPECT_GT(r->objective_after, r->objective_before);
    EXPECT_TRUE(geo.Check(r->assignment, field).ok());
    EXPECT_TRUE(CheckAssignment(r->assignment.ToAssignment(), t.plane, ArmLengths{},
                                CollisionModel{}, PoseGrid{})
                    .ok());
    const auto before = CountPerPriority(base->assignment, field);
    const auto after = CountPerPriority(r->assignment, field);
    for (size_t k = 0; k < before.size(); ++k) EXPECT_GE(after[k], before[k]);
  }
}

TEST(AssignmentOptimizer, SameSeedSameAssignmentAndEveryRuleKept) {
  for (const Scenario scenario : {Scenario::kConstrained, Scenario::kGeneralized}) {
    const auto tc = MakeCase(19, scenario, 5);
    const Tiny& t = tc->tiny;
    const PlanGeometry& geo = *tc->geo;
    const Field& field = *tc->field;
    const auto& base = tc->base;
    const bool free_parity = tc->free_parity;
    const AssignmentOptimizer opt(*t.evaluator, field, geo, free_parity);
    for (const OptimizeMode mode : {OptimizeMode::kKeepCounts, OptimizeMode::kTrade}) {
      OptimizerOptions oo;
      oo.mode = mode;
      oo.seed = 7;
      oo.max_moves = 800;
      oo.budget_ms = 0;
      auto a = opt.Optimize(base->assignment, oo);
      auto b = opt.Optimize(base->assignment, oo);
      ASSERT_TRUE(a.ok() && b.ok());
      EXPECT_EQ(a->assignment.target, b->assignment.target);
      EXPECT_EQ(a->assignment.position, b->assignment.position);
      EXPECT_EQ(a->assignment.parity, b->assignment.parity);
      EXPECT_EQ(a->moves_tried, 800);
      EXPECT_GT(a->moves_accepted, 0);
      EXPECT_GT(a->objective_after, a->objective_before);
      // Moves of one batch applied together keep every value exact: the result's value and
      // probabilities are those of evaluating it afresh, to the bit.
      std::vector<double> fresh;
      EXPECT_EQ(a->objective_after, opt.Objective(a->assignment, &fresh));
      EXPECT_EQ(a->probability, fresh);
      EXPECT_TRUE(geo.Check(a->assignment, field).ok());
      EXPECT_TRUE(CheckAssignment(a->assignment.ToAssignment(), t.plane, ArmLengths{},
                                  CollisionModel{}, PoseGrid{})
                      .ok());
      if (mode == OptimizeMode::kKeepCounts) {
        const auto before = CountPerPriority(base->assignment, field);
        const auto after = CountPerPriority(a->assignment, field);
        for (size_t k = 0; k < before.size(); ++k) EXPECT_GE(after[k], before[k]);
      }
      if (!free_parity) {
        for (Parity p : a->assignment.parity) EXPECT_EQ(p, Parity::kClockwise);
      }
      oo.seed = 8;
      auto c = opt.Optimize(base->assignment, oo);
      ASSERT_TRUE(c.ok());
      EXPECT_TRUE(geo.Check(c->assignment, field).ok());
    }
  }
}

TEST(AssignmentOptimizer, RepairChangesOnlyDeadlockedRobots) {
  Tiny t = MakeTiny(19, Scenario::kConstrained);
  const PlanGeometry geo(t.plane, ArmLengths{}, CollisionModel{});
  const Field field = *Field::Generate(t.plane, ArmLengths{}, FieldOptions{}, 9);
  auto base = PlanBaseline(field, geo, BaselineOptions{});
  ASSERT_TRUE(base.ok());
  const AssignmentOptimizer opt(*t.evaluator, field, geo, false);
  const std::vector<int> dead = {0, 4, 11};
  auto r = opt.Repair(base->assignment, dead, 2, 1);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->changes.size(), 2u);
  EXPECT_NE(r->changes[0].robot, r->changes[1].robot);
  for (const RepairChange& c : r->changes) {
    EXPECT_NE(std::find(dead.begin(), dead.end(), c.robot), dead.end());
    EXPECT_EQ(r->assignment.target[static_cast<size_t>(c.robot)], c.give_up ? kSky : c.new_target);
  }
  for (int i = 0; i < 19; ++i) {
    if (std::find(dead.begin(), dead.end(), i) != dead.end()) continue;
    EXPECT_EQ(r->assignment.target[static_cast<size_t>(i)],
              base->assignment.target[static_cast<size_t>(i)]);
    EXPECT_EQ(r->assignment.position[static_cast<size_t>(i)],
              base->assignment.position[static_cast<size_t>(i)]);
  }
  EXPECT_TRUE(geo.Check(r->assignment, field).ok());
  EXPECT_NEAR(r->objective_after, opt.Objective(r->assignment), 1e-12);
  auto bad = opt.Repair(base->assignment, {19}, 1, 1);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(AssignmentOptimizer, RefusesInvalidInitialAssignmentsAndNoBudget) {
  Tiny t = MakeTiny(7, Scenario::kConstrained);
  const PlanGeometry geo(t.plane, ArmLengths{}, CollisionModel{});
  const Field field = *Field::Generate(t.plane, ArmLengths{}, FieldOptions{}, 1);
  auto base = PlanBaseline(field, geo, BaselineOptions{});
  ASSERT_TRUE(base.ok());
  const AssignmentOptimizer opt(*t.evaluator, field, geo, false);
  OptimizerOptions none;
  none.max_moves = 0;
  none.budget_ms = 0;
  EXPECT_EQ(opt.Optimize(base->assignment, none).status().code(),
            absl::StatusCode::kInvalidArgument);
  OptimizerOptions oo;
  oo.batch = 65;
  EXPECT_EQ(opt.Optimize(base->assignment, oo).status().code(), absl::StatusCode::kInvalidArgument);
  PlannedAssignment far = base->assignment;
  far.position[3] = t.plane.robot(3).base + Vec2{0.0, 30.0};
  far.target[3] = kSky;
  auto s = opt.Optimize(far, OptimizerOptions{});
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("robot 3"), std::string::npos) << s.status();
}

}  // namespace
}  // namespace astroconv
