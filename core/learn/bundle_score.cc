#include "core/learn/bundle_score.h"

#include <cmath>

#include "absl/strings/str_format.h"

namespace astroconv {

absl::StatusOr<BundleScore> ScoreBundle(const FastEvaluator& evaluator, const Dataset& heldout,
                                        int group) {
  const ModelBundle& b = evaluator.bundle();
  const int n = b.robots();
  if (heldout.robots() != n) {
    return absl::InvalidArgumentError(
        absl::StrFormat("the held-out runs have %d robots; the bundle %d", heldout.robots(), n));
  }
  for (int i = 0; i < n; ++i) {
    const Vec2 p = heldout.header().bases[static_cast<size_t>(i)],
               q = b.bases()[static_cast<size_t>(i)];
    if (!(std::abs(p.x - q.x) <= 1e-9 && std::abs(p.y - q.y) <= 1e-9)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "robot %d's base differs between the held-out runs (%s) and the bundle (%s)", i,
          heldout.header().layout, b.info().layout));
    }
  }
  if (heldout.header().scenario != b.info().scenario) {
    return absl::InvalidArgumentError(absl::StrFormat("the held-out runs are %s; the bundle is %s",
                                                      ScenarioName(heldout.header().scenario),
                                                      ScenarioName(b.info().scenario)));
  }
  std::vector<int> runs;
  for (int r = 0; r < heldout.runs(); ++r)
    if (heldout.done(r)) runs.push_back(r);
  if (runs.empty()) return absl::InvalidArgumentError("the held-out dataset has no complete run");

  constexpr int kBatch = 16;
  auto ws = evaluator.NewWorkspace(kBatch);
  const size_t nz = static_cast<size_t>(n);
  std::vector<Vec2> targets(kBatch * nz);
  std::vector<Parity> parity(kBatch * nz);
  std::vector<double> out(kBatch * nz);
  BundleScore s;
  s.runs = static_cast<int>(runs.size());
  for (size_t first = 0; first < runs.size(); first += kBatch) {
    const int count = static_cast<int>(std::min<size_t>(kBatch, runs.size() - first));
    for (int c = 0; c < count; ++c) {
      const int run = runs[first + static_cast<size_t>(c)];
      for (size_t i = 0; i < nz; ++i) {
        targets[static_cast<size_t>(c) * nz + i] = heldout.target(run, static_cast<int>(i));
        parity[static_cast<size_t>(c) * nz + i] = heldout.parity(run, static_cast<int>(i));
      }
    }
    evaluator.Evaluate(targets.data(), parity.data(), count, *ws, out.data());
    for (int c = 0; c < count; ++c) {
      const int run = runs[first + static_cast<size_t>(c)];
      double p = 0.0, sim = 0.0;
      for (size_t i = 0; i < nz; ++i) {
        const double f = out[static_cast<size_t>(c) * nz + i];
        const bool converged = heldout.converged(run, static_cast<int>(i));
        p += evaluator.Probability(static_cast<int>(i), f);
        sim += converged ? 1.0 : 0.0;
        s.decisions.push_back(f);
        s.converged.push_back(converged ? 1 : 0);
      }
      s.predicted.push_back(p / n);
      s.simulated.push_back(sim / n);
    }
  }
  double mean = 0.0;
  for (double v : s.simulated) mean += v;
  mean /= static_cast<double>(s.simulated.size());
  s.rate = AgreeSwarmRates(s.predicted, s.simulated, mean, group);
  // Each robot's held-out figures, from its column of the run-major decisions and outcomes.
  std::vector<Metrics> per_robot;
  std::vector<double> scores(runs.size());
  std::vector<std::uint8_t> labels(runs.size());
  for (size_t i = 0; i < nz; ++i) {
    Confusion c;
    for (size_t k = 0; k < runs.size(); ++k) {
      scores[k] = s.decisions[k * nz + i];
      labels[k] = s.converged[k * nz + i];
      c.Add(scores[k] > 0.0, labels[k] != 0);
    }
    per_robot.push_back(FromConfusion(c, RocAuc(scores, labels)));
  }
  s.robots = MeanMetrics(per_robot);
  return s;
}

}  // namespace astroconv
