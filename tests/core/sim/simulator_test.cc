#include "core/sim/simulator.h"

#include <cmath>

#include "core/base/check.h"
#include "gtest/gtest.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

Assignment SampleAssignment(const FocalPlane& plane, const Simulator& sim, Scenario scenario,
                            std::uint64_t seed) {
  SamplerOptions options;
  options.scenario = scenario;
  const TargetSampler sampler(plane, sim.params().arms, sim.params().collision, sim.grid(),
                              options);
  Rng rng(seed);
  auto a = sampler.Sample(rng);
  ASTROCONV_CHECK(a.ok());
  return *a;
}

// Checks every pair of robots (and robot-fiducial pair) at every step, independently of the
// simulator's own bookkeeping: real trigonometry from the reported poses.
class StepAuditor {
 public:
  StepAuditor(const FocalPlane& p, const SimulatorParams& sp, const PoseGrid& g,
              const Assignment& a)
      : plane(p),
        params(sp),
        grid(g),
        assignment(a),
        pairs(p.RobotPairsWithin(sp.collision.RobotPairRangeMm(sp.arms))),
        fid_pairs(p.FiducialPairsWithin(sp.collision.FiducialRangeMm(sp.arms))) {}

  const FocalPlane& plane;
  const SimulatorParams& params;
  const PoseGrid& grid;
  const Assignment& assignment;
  std::vector<std::pair<int, int>> pairs;
  std::vector<std::pair<int, int>> fid_pairs;
  std::vector<GridPose> previous;
  int collisions = 0;
  int bad_moves = 0;
  int steps = 0;

  void operator()(int step, const std::vector<GridPose>& poses) {
    steps = step;
    std::vector<Segment> beta(poses.size());
    for (size_t i = 0; i < poses.size(); ++i) {
      beta[i] = BetaArm(params.arms, plane.robots()[i].base, grid.ToPose(poses[i]));
      const Parity parity = assignment.parity[i];
      if (poses[i].beta < grid.BetaMin(parity) || poses[i].beta > grid.BetaMax(parity)) ++bad_moves;
      if (!previous.empty()) {
        if (grid.AlphaDistance(poses[i].alpha, previous[i].alpha) > 1 ||
            std::abs(poses[i].beta - previous[i].beta) > 1) {
          ++bad_moves;
        }
      }
    }
    for (auto [i, j] : pairs)
      collisions += params.collision.RobotsCollide(beta[static_cast<size_t>(i)],
                                                   beta[static_cast<size_t>(j)]);
    for (auto [i, f] : fid_pairs)
      collisions += params.collision.FiducialCollides(
          plane.fiducials()[static_cast<size_t>(f)].position, beta[static_cast<size_t>(i)]);
    previous = poses;
  }
};

void ExpectCleanRuns(const FocalPlane& plane, Scenario scenario, int runs) {
  SimulatorParams params;
  params.verify_every_step = true;
  auto sim = Simulator::Create(plane, params);
  ASSERT_TRUE(sim.ok());
  for (int r = 0; r < runs; ++r) {
    const Assignment a =
        SampleAssignment(plane, *sim, scenario, RunSeed(100, static_cast<std::uint64_t>(r)));
    StepAuditor audit(plane, sim->params(), sim->grid(), a);
    auto result =
        sim->Run(a, [&](int step, const std::vector<GridPose>& poses) { audit(step, poses); });
    ASSERT_TRUE(result.ok());
    EXPECT_EQ(audit.collisions, 0) << plane.name() << " run " << r;
    EXPECT_EQ(audit.bad_moves, 0) << plane.name() << " run " << r;
    EXPECT_EQ(result->collisions, 0);
    EXPECT_EQ(audit.steps, result->steps);
    EXPECT_GT(result->convergence_fraction(), 0.5);
    EXPECT_LT(result->convergence_fraction(), 0.98);
  }
}

TEST(Simulator, NoCollisionAtAnyStepOnTheDefaultLayout) {
  ExpectCleanRuns(FocalPlane::SdssV487(), Scenario::kConstrained, 3);
  ExpectCleanRuns(FocalPlane::SdssV487(), Scenario::kGeneralized, 2);
}

TEST(Simulator, NoCollisionAtAnyStepWithFiducials) {
  const std::string dir = testing::WokDir();
  if (dir.empty()) GTEST_SKIP() << "../shared/data/sdss-v-wok not present";
  auto plane = FocalPlane::LoadSdssWok(dir);
  ASSERT_TRUE(plane.ok());
  ExpectCleanRuns(*plane, Scenario::kConstrained, 2);
}

// Issue 15: the simulator's shortcuts (pairs put off by time and by moves, sleeping robots,
// bounds on each candidate's clearances) change no decision: every robot's pose at every step
// equals that of the planner without them, every robot deciding at every step against every
// pair within reach, with far fewer distance computations.
void ExpectSkipsChangeNothing(const FocalPlane& plane, Scenario scenario, int runs) {
  SimulatorParams every;
  every.measure_everything = true;
  auto pruned = Simulator::Create(plane, SimulatorParams{});
  auto full = Simulator::Create(plane, every);
  ASSERT_TRUE(pruned.ok() && full.ok());
  long checks_pruned = 0, checks_full = 0;
  for (int r = 0; r < runs; ++r) {
    const Assignment a =
        SampleAssignment(plane, *pruned, scenario, RunSeed(300, static_cast<std::uint64_t>(r)));
    std::vector<std::vector<GridPose>> want, got;
    auto w = full->Run(a, [&](int, const std::vector<GridPose>& p) { want.push_back(p); });
    auto g = pruned->Run(a, [&](int, const std::vector<GridPose>& p) { got.push_back(p); });
    ASSERT_TRUE(w.ok() && g.ok());
    ASSERT_EQ(got.size(), want.size()) << plane.name() << " run " << r;
    for (size_t step = 0; step < want.size(); ++step) {
      for (size_t i = 0; i < want[step].size(); ++i) {
        ASSERT_TRUE(got[step][i].alpha == want[step][i].alpha &&
                    got[step][i].beta == want[step][i].beta)
            << plane.name() << " run " << r << " step " << step << " robot " << i;
      }
    }
    EXPECT_EQ(g->steps, w->steps);
    EXPECT_EQ(g->moves, w->moves);
    for (size_t i = 0; i < w->robots.size(); ++i)
      EXPECT_EQ(g->robots[i].arrival_step, w->robots[i].arrival_step);
    checks_pruned += g->distance_checks;
    checks_full += w->distance_checks;
  }
  std::printf("%s: %ld distances, %ld without the shortcuts\n", plane.name().c_str(), checks_pruned,
              checks_full);
  EXPECT_LT(10 * checks_pruned, checks_full) << plane.name();
}

TEST(Simulator, SkippedMeasurementsChangeNoDecision) {
  ExpectSkipsChangeNothing(FocalPlane::SdssV487(), Scenario::kConstrained, 3);
  ExpectSkipsChangeNothing(FocalPlane::SdssV487(), Scenario::kGeneralized, 3);
  // Fiducials: a lattice with obstacles in six of its places.
  const FocalPlane hex = *FocalPlane::Hexagonal(127);
  std::vector<Vec2> bases, fiducials;
  for (const RobotSite& r : hex.robots()) {
    (r.id % 21 == 5 ? fiducials : bases).push_back(r.base);
  }
  ExpectSkipsChangeNothing(*FocalPlane::FromBases("hex-fid", bases, fiducials),
                           Scenario::kGeneralized, 4);
}

TEST(Simulator, SameAssignmentSameOutcome) {
  const FocalPlane plane = FocalPlane::SdssV487();
  auto sim = Simulator::Create(plane, SimulatorParams{});
  const Assignment a = SampleAssignment(plane, *sim, Scenario::kGeneralized, 77);
  auto r1 = sim->Run(a);
  auto r2 = sim->Run(a);
  ASSERT_EQ(r1->steps, r2->steps);
  for (size_t i = 0; i < r1->robots.size(); ++i) {
    EXPECT_EQ(r1->robots[i].converged, r2->robots[i].converged);
    EXPECT_EQ(r1->robots[i].final_pose.alpha_deg, r2->robots[i].final_pose.alpha_deg);
    EXPECT_EQ(r1->robots[i].final_pose.beta_deg, r2->robots[i].final_pose.beta_deg);
    EXPECT_EQ(r1->robots[i].arrival_step, r2->robots[i].arrival_step);
  }
}

TEST(Simulator, ConvergedRobotsAreWithinOneStepOfTheirTargets) {
  const FocalPlane plane = FocalPlane::SdssV487();
  auto sim = Simulator::Create(plane, SimulatorParams{});
  const Assignment a = SampleAssignment(plane, *sim, Scenario::kConstrained, 5);
  auto result = sim->Run(a);
  ASSERT_TRUE(result.ok());
  int converged = 0;
  for (int i = 0; i < plane.robot_count(); ++i) {
    const RobotOutcome& o = result->robots[static_cast<size_t>(i)];
    auto target =
        InverseKinematics(sim->params().arms, plane.robot(i).base,
                          a.targets[static_cast<size_t>(i)], a.parity[static_cast<size_t>(i)]);
    double da = std::fmod(std::abs(o.final_pose.alpha_deg - target->alpha_deg), 360.0);
    da = std::min(da, 360.0 - da);
    const double db = std::abs(o.final_pose.beta_deg - target->beta_deg);
    const bool within = da <= 0.1 + 1e-9 && db <= 0.1 + 1e-9;
    EXPECT_EQ(o.converged, within) << i;
    if (o.converged) {
      ++converged;
      EXPECT_GE(o.arrival_step, 1);
      EXPECT_LE(o.arrival_step, result->steps);
      const Vec2 fibre = ForwardKinematics(sim->params().arms, plane.robot(i).base, o.final_pose);
      EXPECT_LT(Norm(fibre - a.targets[static_cast<size_t>(i)]),
                0.06);  // 0.1 deg at 22.4 mm + rounding
    } else {
      EXPECT_EQ(o.arrival_step, -1);
    }
  }
  EXPECT_EQ(converged, result->converged_count());
}

TEST(Simulator, ALoneRobotGoesStraightToItsTarget) {
  auto plane = FocalPlane::Hexagonal(1);
  auto sim = Simulator::Create(*plane, SimulatorParams{});
  Assignment a;
  a.targets = {{-10.0, 12.0}};
  a.parity = {Parity::kCounterClockwise};
  auto result = sim->Run(a);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->stop_reason, StopReason::kAllConverged);
  EXPECT_TRUE(result->robots[0].converged);
  auto target = InverseKinematics(sim->params().arms, {0, 0}, a.targets[0], a.parity[0]);
  const GridPose g = sim->grid().Round(*target);
  // Both joints move at once, one step each: the longer joint travel decides the time.
  const int alpha_steps = sim->grid().AlphaDistance(0, g.alpha);
  const int beta_steps = std::abs(g.beta - 1800);
  EXPECT_EQ(result->steps, std::max(alpha_steps, beta_steps));
  EXPECT_EQ(result->robots[0].arrival_step, result->steps);
}

TEST(Simulator, TimeLimitMarksRobotsStillProgressing) {
  const FocalPlane plane = FocalPlane::SdssV487();
  SimulatorParams params;
  params.max_steps = 300;
  auto sim = Simulator::Create(plane, params);
  const Assignment a = SampleAssignment(plane, *sim, Scenario::kConstrained, 8);
  auto result = sim->Run(a);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->stop_reason, StopReason::kTimeLimit);
  EXPECT_EQ(result->steps, 300);
  int progressing = 0;
  for (const auto& o : result->robots) progressing += o.progressing_at_end;
  EXPECT_GT(progressing, 100);
}

TEST(Simulator, DeadlockEndsTheRunWithNobodyProgressing) {
  const FocalPlane plane = FocalPlane::SdssV487();
  auto sim = Simulator::Create(plane, SimulatorParams{});
  const Assignment a = SampleAssignment(plane, *sim, Scenario::kConstrained, 9);
  auto result = sim->Run(a);
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(result->stop_reason, StopReason::kDeadlock);
  for (const auto& o : result->robots) EXPECT_FALSE(o.progressing_at_end);
  // A longer window changes little: robots left short are stuck, not slow.
  SimulatorParams longer;
  longer.deadlock_window_steps = 800;
  auto patient = Simulator::Create(plane, longer);
  auto r2 = patient->Run(a);
  EXPECT_NEAR(r2->convergence_fraction(), result->convergence_fraction(), 0.03);
}

TEST(Simulator, RejectsBadParameters) {
  const FocalPlane plane = FocalPlane::SdssV487();
  SimulatorParams p;
  p.collision.buffer_mm = 0;
  EXPECT_EQ(Simulator::Create(plane, p).status().code(), absl::StatusCode::kInvalidArgument);
  p = SimulatorParams{};
  p.steps_per_turn = 7;
  EXPECT_EQ(Simulator::Create(plane, p).status().code(), absl::StatusCode::kInvalidArgument);
  p = SimulatorParams{};
  p.arrived_attraction_factor = 2;
  EXPECT_EQ(Simulator::Create(plane, p).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(Simulator, RejectsBadAssignments) {
  const FocalPlane plane = FocalPlane::SdssV487();
  auto sim = Simulator::Create(plane, SimulatorParams{});
  Assignment a = SampleAssignment(plane, *sim, Scenario::kConstrained, 1);
  Assignment short_one = a;
  short_one.targets.pop_back();
  EXPECT_EQ(sim->Run(short_one).status().code(), absl::StatusCode::kInvalidArgument);
  a.targets[17] = plane.robot(17).base + Vec2{30, 0};
  auto r = sim->Run(a);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("robot 17"), std::string::npos) << r.status();
}

}  // namespace
}  // namespace astroconv
