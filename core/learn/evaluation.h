// What `astroconv evaluate` computes (paper §3.4, §5): the per-robot SVMs cross-validated
// against the weighted k-NN baseline on the same folds, their means per robot, per
// neighbourhood type and over the swarm, and the swarm convergence rate predicted from
// calibrated probabilities on held-out runs; plus the paper's parity-scaling PCA (§4.2).
// The command (cli/evaluate_command.cc) parses the flags and writes the report.
#ifndef ASTROCONV_CORE_LEARN_EVALUATION_H_
#define ASTROCONV_CORE_LEARN_EVALUATION_H_

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/parallel_runner.h"
#include "core/data/dataset.h"
#include "core/learn/metrics.h"
#include "core/model/features.h"
#include "core/model/hyperparameters.h"
#include "core/plane/focal_plane.h"

namespace astroconv {

struct EvaluationOptions {
  int folds = 10;
  std::uint64_t seed = 1;   // folds, and the swarm-rate split (seed + 7919, seed + 104729)
  std::vector<int> robots;  // cross-validated robots, ascending
  int knn_k = 51;
  // The swarm rate: `rate_fraction` of the runs held out for testing, as many again for the
  // calibration; every robot is trained on the rest.
  bool swarm_rate = true;
  double rate_fraction = 0.1;
};

// Held-out scores of many robots and folds together (for the pooled ROC curve).
struct PooledScores {
  std::vector<double> scores;
  std::vector<std::uint8_t> labels;
};

struct RobotEvaluation {
  int robot = 0;
  int nt = 0;        // neighbourhood type
  Metrics svm, knn;  // means over the folds
};

struct TypeEvaluation {
  int robots = 0;
  Metrics svm, knn;  // means over the type's robots
};

struct SwarmRateEvaluation {
  int train_runs = 0, calibration_runs = 0, test_runs = 0;
  // Per test run: the simulated converged fraction and the predicted one (the mean calibrated
  // probability), and how they agree.
  std::vector<double> simulated, predicted;
  SwarmRateAgreement agreement;
};

struct Evaluation {
  int folds = 0;
  int knn_k = 0;
  std::vector<RobotEvaluation> robots;  // in EvaluationOptions::robots order
  std::map<int, TypeEvaluation> per_type;
  Metrics svm_swarm, knn_swarm;  // means over the robots
  // Each type's mean weighted by its share of the layout's robots: the whole swarm's mean
  // estimated from a stratified sample.
  Metrics svm_weighted, knn_weighted;
  PooledScores svm_pooled, knn_pooled;
  std::optional<SwarmRateEvaluation> rate;
};

// Errors: INVALID_ARGUMENT for more folds than runs, no robots or a robot out of the layout;
// a training failure (naming the robot).
absl::StatusOr<Evaluation> Evaluate(const Dataset& data, const FocalPlane& plane,
                                    const FeatureBuilder& features, const HyperTable& hyper,
                                    const EvaluationOptions& options,
                                    const ParallelRunner& run = SequentialRunner);

// The paper's argument for scaling parity (§4.2): the explained variance ratios of one robot's
// scaled features (the first evaluated robot of the largest neighbourhood type) over all runs,
// with parity encoded as -1/+1 and as `features`' encoding. Generalized datasets only.
struct ParityPca {
  int robot = 0;
  int parities = 0;  // parity features of that robot
  std::vector<double> ratios_pm1, ratios_configured;
};
ParityPca ParityScalingPca(const Dataset& data, const FocalPlane& plane,
                           const FeatureBuilder& features, const std::vector<int>& robots);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_EVALUATION_H_
