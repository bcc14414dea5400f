#include "core/sim/run_record.h"

#include "core/base/checksum.h"

namespace astroconv {

std::uint64_t OutcomeHashRaw(const Vec2* targets, const std::uint8_t* parity,
                             const std::uint8_t* converged, size_t robots) {
  Fnv1a64 h;
  for (size_t i = 0; i < robots; ++i) {
    h.UpdateValue(targets[i].x);
    h.UpdateValue(targets[i].y);
  }
  h.Update(parity, robots);
  h.Update(converged, robots);
  return h.value();
}

RunRecord MakeRunRecord(const Assignment& assignment, const RunResult& result) {
  RunRecord r;
  r.targets = assignment.targets;
  r.parity = assignment.parity;
  const size_t n = result.robots.size();
  r.converged.resize(n);
  r.arrival_step.resize(n);
  r.final_alpha_deg.resize(n);
  r.final_beta_deg.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const RobotOutcome& o = result.robots[i];
    r.converged[i] = o.converged ? 1 : 0;
    r.arrival_step[i] = o.arrival_step;
    r.final_alpha_deg[i] = static_cast<float>(o.final_pose.alpha_deg);
    r.final_beta_deg[i] = static_cast<float>(o.final_pose.beta_deg);
    r.progressing += o.progressing_at_end ? 1 : 0;
  }
  r.steps = result.steps;
  r.stop_reason = result.stop_reason;
  r.collisions = result.collisions;
  return r;
}

std::uint64_t RunOutcomeHash(const std::vector<Vec2>& targets, const std::vector<Parity>& parity,
                             const std::vector<std::uint8_t>& converged) {
  static_assert(sizeof(Parity) == 1);
  return OutcomeHashRaw(targets.data(), reinterpret_cast<const std::uint8_t*>(parity.data()),
                        converged.data(), targets.size());
}

std::string OutcomeChecksum(const std::vector<std::uint64_t>& run_outcome_hashes) {
  Fnv1a64 h;
  for (std::uint64_t v : run_outcome_hashes) h.UpdateValue(v);
  return h.Hex();
}

}  // namespace astroconv
