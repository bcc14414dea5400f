// k-fold cross-validation of the paper (§3.4): the runs are shuffled with a seed and cut into k
// contiguous folds, so every run is tested exactly once; plus the stratified robot subsets the
// evaluation uses when cross-validating every robot would take hours.
#ifndef ASTROCONV_CORE_LEARN_CROSS_VALIDATION_H_
#define ASTROCONV_CORE_LEARN_CROSS_VALIDATION_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/learn/knn.h"
#include "core/learn/metrics.h"
#include "core/model/features.h"
#include "core/model/hyperparameters.h"
#include "core/plane/focal_plane.h"

namespace astroconv {

// Folds of run indices 0..runs-1 (each ascending); sizes differ by at most one.
// Precondition: 2 <= k <= runs.
std::vector<std::vector<int>> MakeFolds(int runs, int k, std::uint64_t seed);

// The runs not in fold `f`, ascending.
std::vector<int> TrainingRuns(const std::vector<std::vector<int>>& folds, size_t f);

// Splits runs 0..n-1 by a seeded shuffle: `fraction` of them (rounded) held out, the rest for
// training (both ascending).
void SplitRuns(int n, double fraction, std::uint64_t seed, std::vector<int>& train,
               std::vector<int>& held_out);

// Up to `per_type` robots of each neighbourhood type, chosen by a seeded shuffle; ascending.
std::vector<int> SampleRobotsPerType(const FocalPlane& plane, int per_type, std::uint64_t seed);

// One robot's held-out scores and metrics on one fold.
struct FoldResult {
  std::vector<double> scores;  // SVM decision values or k-NN probabilities
  std::vector<std::uint8_t> labels;
  Metrics metrics;
};

// Trains `robot`'s SVM on every fold but `f` and scores fold `f` (decision > 0: converges).
absl::StatusOr<FoldResult> SvmFold(const Dataset& data, const FeatureBuilder& features, int robot,
                                   const Hyper& hyper, const std::vector<std::vector<int>>& folds,
                                   size_t f);

// The k-NN baseline learnt from every fold but `f`, scoring fold `f` for each of `robots`
// (probability >= the baseline's threshold: converges); one result per robot, in order.
std::vector<FoldResult> KnnFold(const KnnBaseline& knn, const Dataset& data,
                                const std::vector<int>& robots,
                                const std::vector<std::vector<int>>& folds, size_t f);

// Metrics of held-out scores thresholded at `threshold` (predicted converged when >= it, or
// > it when `strict`).
FoldResult ScoreFold(std::vector<double> scores, std::vector<std::uint8_t> labels, double threshold,
                     bool strict);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_CROSS_VALIDATION_H_
