#include "core/learn/bundle_score.h"

#include <algorithm>
#include <cmath>
#include <string_view>

#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"

namespace astroconv {

absl::Status CheckSameLayout(const std::vector<Vec2>& bases, Scenario scenario,
                             std::string_view model, std::string_view model_layout,
                             const Dataset& data, std::string_view what) {
  if (data.header().bases.size() != bases.size()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s have %d robots; %s %d", what, data.header().bases.size(), model, bases.size()));
  }
  for (size_t i = 0; i < bases.size(); ++i) {
    const Vec2 p = data.header().bases[i], q = bases[i];
    if (!(std::abs(p.x - q.x) <= 1e-9 && std::abs(p.y - q.y) <= 1e-9)) {
      return absl::InvalidArgumentError(
          model_layout.empty()
              ? absl::StrFormat("robot %d's base differs between %s (%s) and %s", i, what,
                                data.header().layout, model)
              : absl::StrFormat("robot %d's base differs between %s (%s) and %s (%s)", i, what,
                                data.header().layout, model, model_layout));
    }
  }
  if (data.header().scenario != scenario) {
    return absl::InvalidArgumentError(absl::StrFormat("%s are %s; %s is %s", what,
                                                      ScenarioName(data.header().scenario), model,
                                                      ScenarioName(scenario)));
  }
  return absl::OkStatus();
}

absl::Status CheckSameLayout(const ModelBundle& b, const Dataset& data, std::string_view what) {
  return CheckSameLayout(b.bases(), b.info().scenario, "the bundle", b.info().layout, data, what);
}

std::vector<double> BundleDecisions(const FastEvaluator& evaluator, const Dataset& data,
                                    const std::vector<int>& runs) {
  const size_t nz = static_cast<size_t>(evaluator.robots());
  constexpr int kBatch = 16;
  auto ws = evaluator.NewWorkspace(kBatch);
  std::vector<Vec2> targets(kBatch * nz);
  std::vector<Parity> parity(kBatch * nz);
  std::vector<double> out(runs.size() * nz);
  for (size_t first = 0; first < runs.size(); first += kBatch) {
    const int count = static_cast<int>(std::min<size_t>(kBatch, runs.size() - first));
    for (int c = 0; c < count; ++c) {
      const int run = runs[first + static_cast<size_t>(c)];
      for (size_t i = 0; i < nz; ++i) {
        targets[static_cast<size_t>(c) * nz + i] = data.target(run, static_cast<int>(i));
        parity[static_cast<size_t>(c) * nz + i] = data.parity(run, static_cast<int>(i));
      }
    }
    evaluator.Evaluate(targets.data(), parity.data(), count, *ws, &out[first * nz]);
  }
  return out;
}

std::vector<double> RobotColumn(const std::vector<double>& values, int robots, int robot) {
  const size_t n = static_cast<size_t>(robots);
  std::vector<double> column(values.size() / n);
  for (size_t r = 0; r < column.size(); ++r) column[r] = values[r * n + static_cast<size_t>(robot)];
  return column;
}

absl::StatusOr<BundleScore> ScoreBundle(const FastEvaluator& evaluator, const Dataset& heldout,
                                        int group) {
  const ModelBundle& b = evaluator.bundle();
  const int n = b.robots();
  ASTROCONV_RETURN_IF_ERROR(CheckSameLayout(b, heldout, "the held-out runs"));
  const std::vector<int> runs = heldout.CompleteRuns();
  if (runs.empty()) return absl::InvalidArgumentError("the held-out dataset has no complete run");

  const size_t nz = static_cast<size_t>(n);
  BundleScore s;
  s.runs = static_cast<int>(runs.size());
  s.decisions = BundleDecisions(evaluator, heldout, runs);
  for (size_t k = 0; k < runs.size(); ++k) {
    double p = 0.0, sim = 0.0;
    for (size_t i = 0; i < nz; ++i) {
      const bool converged = heldout.converged(runs[k], static_cast<int>(i));
      p += evaluator.Probability(static_cast<int>(i), s.decisions[k * nz + i]);
      sim += converged ? 1.0 : 0.0;
      s.converged.push_back(converged ? 1 : 0);
    }
    s.predicted.push_back(p / n);
    s.simulated.push_back(sim / n);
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
