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

// Ridge distillation (issue 14; docs/LEARNING.md, "Ridge distillation"): the SVR student keeps
// the support vectors its tube picks among the training runs and fits the teacher there only;
// this student keeps every training run as a centre (a bundle's cost follows its stored runs,
// not its coefficients: core/eval/fast_evaluator.h) and fits the coefficients by least squares
// (core/learn/rbf_ridge.h) to the teacher's values on `fit_runs` of `fit_data`, runs that need
// no outcomes (the teacher labels them), as many as time allows. The kernel width is `hyper`'s,
// the scaling the training runs'; the sigmoid is fitted on the calibration runs' outcomes.
struct RidgeDistillParams {
  double lambda = 1e-5;  // the ridge, relative to the normal matrix's mean diagonal
  double clip = 8.0;     // teacher values clipped to [-clip, clip] (a logit's saturated tails)
};
// `fit_teacher[k]`: the teacher's decision value of `robot` in fit_runs[k] of fit_data (of the
// same layout and scenario as data). Errors: INVALID_ARGUMENT for empty training or fit runs, a
// teacher value count other than the fit runs', bad parameters; FitRbfRidge's.
absl::StatusOr<RobotModel> RidgeDistillRobot(
    const Dataset& data, const FeatureBuilder& features, int robot, const Hyper& hyper,
    const std::vector<int>& train_runs, const Dataset& fit_data, const std::vector<int>& fit_runs,
    const std::vector<double>& fit_teacher, const RidgeDistillParams& ridge,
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
