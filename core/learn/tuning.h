// What `astroconv tune` computes: a grid search of the SVM's (omega_1, sigma) per neighbourhood
// type and of the k-NN's K, by k-fold cross-validation of a robot sample, and the paper's two
// picks per type: case I (max BA with TPR >= 75 %) and case II (max BA with TPR >= 80 %).
// The command (cli/tune_command.cc) parses the flags and writes the files.
#ifndef ASTROCONV_CORE_LEARN_TUNING_H_
#define ASTROCONV_CORE_LEARN_TUNING_H_

#include <cstddef>
#include <cstdint>
#include <map>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/parallel_runner.h"
#include "core/data/dataset.h"
#include "core/learn/metrics.h"
#include "core/model/features.h"
#include "core/model/hyperparameters.h"
#include "core/plane/focal_plane.h"

namespace astroconv {

struct TuningOptions {
  int folds = 5;
  std::uint64_t seed = 1;
  std::vector<int> robots;     // the sample, ascending
  std::vector<double> omegas;  // the grid
  std::vector<double> sigmas;
  std::vector<int> knn_ks;
};

struct GridPoint {
  double omega1 = 0, sigma = 0;
  Metrics metrics;  // mean over the type's sampled robots of their fold means
};

// The best point with TPR >= `min_tpr` by BA (`met`); when none reaches it, the one of highest
// TPR (`met` false). Requires a non-empty grid.
const GridPoint& PickGridPoint(const std::vector<GridPoint>& grid, double min_tpr, bool& met);

struct TypeTuning {
  std::vector<GridPoint> grid;  // omegas-major, in the options' order
  GridPoint case1, case2;
  bool case1_met = false, case2_met = false;
};

struct Tuning {
  int folds = 0;
  std::map<int, TypeTuning> per_type;
  std::vector<double> knn_ba;  // per options.knn_ks entry
  size_t knn_best = 0;         // the best entry: K = options.knn_ks[knn_best]
  int knn_k = 0;
  double knn_best_ba = 0;
  // The picks as hyperparameter tables (with knn_k), for `train` and `evaluate`.
  HyperTable Case1() const;
  HyperTable Case2() const;
};

// Errors: INVALID_ARGUMENT for more folds than runs, an empty grid or sample; a training
// failure (naming the robot).
absl::StatusOr<Tuning> Tune(const Dataset& data, const FocalPlane& plane,
                            const FeatureBuilder& features, const TuningOptions& options,
                            const ParallelRunner& run = SequentialRunner);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_TUNING_H_
