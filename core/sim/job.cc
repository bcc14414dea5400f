#include "core/sim/job.h"

#include "core/base/random.h"
#include "core/base/status_macros.h"

namespace astroconv {

absl::StatusOr<Assignment> JobAssignment(const TargetSampler& sampler, std::uint64_t seed,
                                         std::int64_t first_run, int index,
                                         const Assignment* given) {
  if (given != nullptr) return *given;
  Rng rng(RunSeed(seed, static_cast<std::uint64_t>(first_run + index)));
  return sampler.Sample(rng);
}

absl::StatusOr<RunRecord> SimulateJobRun(const Simulator& sim, const TargetSampler& sampler,
                                         std::uint64_t seed, std::int64_t first_run, int index,
                                         const Assignment* given) {
  ASTROCONV_ASSIGN_OR_RETURN(const Assignment assignment,
                             JobAssignment(sampler, seed, first_run, index, given));
  ASTROCONV_ASSIGN_OR_RETURN(const RunResult result, sim.Run(assignment));
  return MakeRunRecord(assignment, result);
}

RunSummary SummarizeRun(const RunRecord& r) {
  RunSummary s;
  for (std::uint8_t c : r.converged) s.converged += c;
  s.collisions = r.collisions;
  s.progressing = r.progressing;
  s.stop = r.stop_reason;
  s.outcome_hash = RunOutcomeHash(r.targets, r.parity, r.converged);
  s.done = true;
  return s;
}

JobSummary SummarizeJob(const std::vector<RunSummary>& runs, int robots) {
  JobSummary out;
  out.runs = static_cast<int>(runs.size());
  double conv_sum = 0.0;
  long progressing = 0, not_converged = 0;
  std::vector<std::uint64_t> hashes;
  for (const RunSummary& s : runs) {
    conv_sum += static_cast<double>(s.converged) / robots;
    out.collisions += s.collisions;
    progressing += s.progressing;
    not_converged += robots - s.converged;
    ++out.stop_reasons[static_cast<int>(s.stop)];
    hashes.push_back(s.outcome_hash);
  }
  out.mean_convergence = conv_sum / static_cast<double>(runs.size());
  out.progressing_share =
      not_converged > 0 ? static_cast<double>(progressing) / static_cast<double>(not_converged)
                        : 0.0;
  out.outcome_checksum = OutcomeChecksum(hashes);
  return out;
}

}  // namespace astroconv
