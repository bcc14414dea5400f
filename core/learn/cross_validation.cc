#include "core/learn/cross_validation.h"

#include <algorithm>
#include <map>
#include <numeric>

#include "core/base/check.h"
#include "core/base/random.h"
#include "core/base/status_macros.h"
#include "core/learn/trainer.h"

namespace astroconv {

std::vector<std::vector<int>> MakeFolds(int runs, int k, std::uint64_t seed) {
  ASTROCONV_CHECK(k >= 2 && k <= runs);
  std::vector<int> order(static_cast<size_t>(runs));
  std::iota(order.begin(), order.end(), 0);
  Rng rng(seed);
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.Below(i)]);
  std::vector<std::vector<int>> folds(static_cast<size_t>(k));
  size_t start = 0;
  for (int f = 0; f < k; ++f) {
    const size_t size = static_cast<size_t>(runs / k + (f < runs % k ? 1 : 0));
    folds[static_cast<size_t>(f)].assign(order.begin() + static_cast<std::ptrdiff_t>(start),
                                         order.begin() + static_cast<std::ptrdiff_t>(start + size));
    std::sort(folds[static_cast<size_t>(f)].begin(), folds[static_cast<size_t>(f)].end());
    start += size;
  }
  return folds;
}

void SplitRuns(int n, double fraction, std::uint64_t seed, std::vector<int>& train,
               std::vector<int>& held_out) {
  std::vector<int> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  Rng rng(seed);
  for (size_t k = order.size(); k > 1; --k) std::swap(order[k - 1], order[rng.Below(k)]);
  const size_t cut = static_cast<size_t>(fraction * n + 0.5);
  held_out.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(cut));
  train.assign(order.begin() + static_cast<std::ptrdiff_t>(cut), order.end());
  std::sort(held_out.begin(), held_out.end());
  std::sort(train.begin(), train.end());
}

std::vector<int> TrainingRuns(const std::vector<std::vector<int>>& folds, size_t f) {
  std::vector<int> out;
  for (size_t g = 0; g < folds.size(); ++g) {
    if (g != f) out.insert(out.end(), folds[g].begin(), folds[g].end());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<int> SampleRobotsPerType(const FocalPlane& plane, int per_type, std::uint64_t seed) {
  std::map<int, std::vector<int>> by_type;
  for (const RobotSite& r : plane.robots())
    by_type[static_cast<int>(r.neighbours.size())].push_back(r.id);
  Rng rng(seed);
  std::vector<int> out;
  for (auto& [type, ids] : by_type) {
    for (size_t i = ids.size(); i > 1; --i) std::swap(ids[i - 1], ids[rng.Below(i)]);
    const size_t take = std::min(ids.size(), static_cast<size_t>(std::max(per_type, 0)));
    out.insert(out.end(), ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(take));
  }
  std::sort(out.begin(), out.end());
  return out;
}

absl::StatusOr<FoldResult> SvmFold(const Dataset& data, const FeatureBuilder& features, int robot,
                                   const Hyper& hyper, const std::vector<std::vector<int>>& folds,
                                   size_t f) {
  ASTROCONV_ASSIGN_OR_RETURN(auto model,
                             TrainRobot(data, features, robot, hyper, TrainingRuns(folds, f), {}));
  const std::vector<double> sv = SupportVectorFeatures(model, data, features);
  return ScoreFold(Decisions(model, sv, features, data, folds[f]),
                   RobotLabels(data, robot, folds[f]), 0.0, true);
}

std::vector<FoldResult> KnnFold(const KnnBaseline& knn, const Dataset& data,
                                const std::vector<int>& robots,
                                const std::vector<std::vector<int>>& folds, size_t f) {
  const auto p = knn.Predict(data, TrainingRuns(folds, f), data, folds[f], robots);
  std::vector<FoldResult> out;
  out.reserve(robots.size());
  for (size_t r = 0; r < robots.size(); ++r) {
    std::vector<double> scores(folds[f].size());
    for (size_t q = 0; q < scores.size(); ++q) scores[q] = p[q][r];
    out.push_back(ScoreFold(std::move(scores), RobotLabels(data, robots[r], folds[f]),
                            knn.params().threshold, false));
  }
  return out;
}

FoldResult ScoreFold(std::vector<double> scores, std::vector<std::uint8_t> labels, double threshold,
                     bool strict) {
  FoldResult r;
  Confusion c;
  for (size_t k = 0; k < scores.size(); ++k) {
    c.Add(strict ? scores[k] > threshold : scores[k] >= threshold, labels[k] != 0);
  }
  r.metrics = FromConfusion(c, RocAuc(scores, labels));
  r.scores = std::move(scores);
  r.labels = std::move(labels);
  return r;
}

}  // namespace astroconv
