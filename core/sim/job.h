// A simulation job: runs 0..N-1 of a seeded job (run k samples its assignment with
// RunSeed(seed, first_run + k)), or one run per given assignment, and what the job's runs say
// together. `astroconv simulate` (cli/simulate_command.cc) runs the runs on threads, writes them
// to a dataset as they finish and prints the summary.
#ifndef ASTROCONV_CORE_SIM_JOB_H_
#define ASTROCONV_CORE_SIM_JOB_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/plane/assignment.h"
#include "core/sim/run_record.h"
#include "core/sim/simulator.h"
#include "core/sim/target_sampler.h"

namespace astroconv {

// The assignment of run `index` of a job: `given` when it is not null, else the sampler's draw
// with RunSeed(seed, first_run + index). Error: the sampler's.
absl::StatusOr<Assignment> JobAssignment(const TargetSampler& sampler, std::uint64_t seed,
                                         std::int64_t first_run, int index,
                                         const Assignment* given);

// Run `index` of the job: the given assignment when `given` is not null, else the one the
// sampler draws with RunSeed(seed, first_run + index); simulated. Errors: the sampler's or the
// simulator's.
absl::StatusOr<RunRecord> SimulateJobRun(const Simulator& sim, const TargetSampler& sampler,
                                         std::uint64_t seed, std::int64_t first_run, int index,
                                         const Assignment* given);

// What the summary keeps of one run.
struct RunSummary {
  int converged = 0;
  int collisions = 0;
  int progressing = 0;
  StopReason stop = StopReason::kDeadlock;
  std::uint64_t outcome_hash = 0;
  bool done = false;
};
RunSummary SummarizeRun(const RunRecord& record);

struct JobSummary {
  int runs = 0;
  double mean_convergence = 0;  // the mean over runs of the converged fraction
  long collisions = 0;
  // Of the robots that did not converge, the share still getting closer at the end.
  double progressing_share = 0;
  long stop_reasons[3] = {0, 0, 0};  // by StopReason
  std::string outcome_checksum;      // OutcomeChecksum of the runs' hashes, in run order
};
// Over `runs`, each of them done (the summary of an interrupted job: its done runs; with none,
// the mean is NaN).
JobSummary SummarizeJob(const std::vector<RunSummary>& runs, int robots);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_SIM_JOB_H_
