// Training one robot's predictor from a dataset: its feature rows, min-max scaling, the RBF SVM
// and the Platt calibration of its decision values on held-out runs.
#ifndef ASTROCONV_CORE_LEARN_TRAINER_H_
#define ASTROCONV_CORE_LEARN_TRAINER_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/model/features.h"
#include "core/model/hyperparameters.h"
#include "core/model/robot_model.h"

namespace astroconv {

// Unscaled feature rows of `robot` for `runs` (row-major).
std::vector<double> RobotRows(const Dataset& data, const FeatureBuilder& features, int robot,
                              const std::vector<int>& runs);
std::vector<std::uint8_t> RobotLabels(const Dataset& data, int robot, const std::vector<int>& runs);

// Trains `robot` on `train_runs` with `hyper` (C = 1), and fits its sigmoid on the decision
// values of `calibration_runs` (none: the default sigmoid a = -1, b = 0).
// Errors: INVALID_ARGUMENT for an empty training set or bad hyperparameters.
absl::StatusOr<RobotModel> TrainRobot(const Dataset& data, const FeatureBuilder& features,
                                      int robot, const Hyper& hyper,
                                      const std::vector<int>& train_runs,
                                      const std::vector<int>& calibration_runs);

// Distillation (issue 14 §2, "a reduced set of support vectors"): a bundle trained on many runs
// (the teacher) is too slow to serve, since its support vectors grow with its runs; a student
// trained on fewer runs can still learn the teacher's decision function there, which is far
// smoother than the outcomes it was fitted to. The student's SVM is an epsilon-SVR of the
// teacher's decision values on the student's training runs (its support vectors are rows of
// those runs, so the bundle and the serving evaluator take it as any other model), with the
// kernel width of `hyper` (its omega_1 does not apply); its sigmoid is then fitted on the
// calibration runs' simulated outcomes, as TrainRobot's.
struct DistillParams {
  double c = 1.0;        // the SVR's bound on each coefficient
  double epsilon = 0.1;  // the tube's half-width in decision units: wider, fewer SVs
};
// `teacher[k]`: the teacher's decision value of `robot` in train_runs[k].
// Errors: INVALID_ARGUMENT for an empty training set, a teacher value count other than the
// training runs', bad parameters.
absl::StatusOr<RobotModel> DistillRobot(const Dataset& data, const FeatureBuilder& features,
                                        int robot, const Hyper& hyper,
                                        const std::vector<int>& train_runs,
                                        const std::vector<double>& teacher,
                                        const DistillParams& distill,
                                        const std::vector<int>& calibration_runs);

// Scaled features of the model's support vectors (rows of `training_data`), row-major.
std::vector<double> SupportVectorFeatures(const RobotModel& model, const Dataset& training_data,
                                          const FeatureBuilder& features);

// Decision values of `model` for `runs` of `query` (the reference evaluator: exact, slow).
std::vector<double> Decisions(const RobotModel& model, const std::vector<double>& sv_features,
                              const FeatureBuilder& features, const Dataset& query,
                              const std::vector<int>& runs);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_TRAINER_H_
