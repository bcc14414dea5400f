// core/sim/job.h: a job's runs and its summary.
#include "core/sim/job.h"

#include "core/base/random.h"
#include "gtest/gtest.h"

namespace astroconv {
namespace {

// Run k of a job is the sampler's draw with RunSeed(seed, first_run + k), simulated; a given
// assignment is simulated as it is.
TEST(Job, RunKIsTheSeededDrawOrTheGivenAssignment) {
  const FocalPlane plane = *FocalPlane::Hexagonal(19);
  const Simulator sim = *Simulator::Create(plane, SimulatorParams{});
  const TargetSampler sampler(plane, ArmLengths{}, CollisionModel{}, sim.grid(), SamplerOptions{});
  Rng rng(RunSeed(9, 5 + 3));
  const Assignment a = *sampler.Sample(rng);
  const RunRecord expected = MakeRunRecord(a, *sim.Run(a));
  const auto run = SimulateJobRun(sim, sampler, 9, 5, 3, nullptr);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ(RunOutcomeHash(run->targets, run->parity, run->converged),
            RunOutcomeHash(expected.targets, expected.parity, expected.converged));
  EXPECT_EQ(run->steps, expected.steps);
  const auto given = SimulateJobRun(sim, sampler, 1, 0, 0, &a);  // another seed: the given one wins
  ASSERT_TRUE(given.ok());
  ASSERT_EQ(given->targets.size(), a.targets.size());
  for (size_t i = 0; i < a.targets.size(); ++i) {
    EXPECT_EQ(given->targets[i].x, a.targets[i].x);
    EXPECT_EQ(given->targets[i].y, a.targets[i].y);
  }
  EXPECT_EQ(given->converged, expected.converged);
  Assignment short_one = a;
  short_one.targets.pop_back();
  EXPECT_EQ(SimulateJobRun(sim, sampler, 1, 0, 0, &short_one).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(Job, SummaryOfHandMadeRuns) {
  std::vector<RunSummary> runs(3);
  runs[0] = {10, 0, 0, StopReason::kAllConverged, 11, true};
  runs[1] = {6, 0, 2, StopReason::kDeadlock, 22, true};
  runs[2] = {4, 1, 3, StopReason::kTimeLimit, 33, true};
  const JobSummary s = SummarizeJob(runs, 10);
  EXPECT_EQ(s.runs, 3);
  EXPECT_DOUBLE_EQ(s.mean_convergence, (1.0 + 0.6 + 0.4) / 3);
  EXPECT_EQ(s.collisions, 1);
  EXPECT_DOUBLE_EQ(s.progressing_share, 5.0 / 10.0);  // 5 progressing of 0 + 4 + 6 not converged
  EXPECT_EQ(s.stop_reasons[0], 1);
  EXPECT_EQ(s.stop_reasons[1], 1);
  EXPECT_EQ(s.stop_reasons[2], 1);
  EXPECT_EQ(s.outcome_checksum, OutcomeChecksum({11, 22, 33}));
  EXPECT_NE(s.outcome_checksum, OutcomeChecksum({22, 11, 33}));  // run order matters
}

}  // namespace
}  // namespace astroconv
