// What one coordination run says, as a dataset stores it: the assignment, which robots converged
// and when, where every robot stopped, and why the run ended; and the hashes that name outcomes.
#ifndef ASTROCONV_CORE_SIM_RUN_RECORD_H_
#define ASTROCONV_CORE_SIM_RUN_RECORD_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/plane/assignment.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"
#include "core/sim/simulator.h"

namespace astroconv {

// One run's data. Vectors are indexed by robot id.
struct RunRecord {
  std::vector<Vec2> targets;
  std::vector<Parity> parity;
  std::vector<std::uint8_t> converged;
  std::vector<std::int32_t> arrival_step;
  std::vector<float> final_alpha_deg;
  std::vector<float> final_beta_deg;
  std::int32_t steps = 0;
  StopReason stop_reason = StopReason::kDeadlock;
  std::int32_t collisions = 0;
  // Robots not converged but still getting closer when the run ended (see RobotOutcome).
  std::int32_t progressing = 0;
};

// A RunRecord from a simulated run.
RunRecord MakeRunRecord(const Assignment& assignment, const RunResult& result);

// The hash of what a run says: targets (x, y as little-endian float64), then parities, then
// converged flags (one byte each).
std::uint64_t RunOutcomeHash(const std::vector<Vec2>& targets, const std::vector<Parity>& parity,
                             const std::vector<std::uint8_t>& converged);
// The same hash over raw arrays of `robots` entries (parity as one byte each).
std::uint64_t OutcomeHashRaw(const Vec2* targets, const std::uint8_t* parity,
                             const std::uint8_t* converged, size_t robots);
// The dataset's outcome checksum: FNV-1a-64 over the runs' outcome hashes in run order
// (as little-endian uint64), so it depends only on targets, parities and outcomes.
std::string OutcomeChecksum(const std::vector<std::uint64_t>& run_outcome_hashes);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_SIM_RUN_RECORD_H_
