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

// Scaled features of the model's support vectors (rows of `training_data`), row-major.
std::vector<double> SupportVectorFeatures(const RobotModel& model, const Dataset& training_data,
                                          const FeatureBuilder& features);

// Decision values of `model` for `runs` of `query` (the reference evaluator: exact, slow).
std::vector<double> Decisions(const RobotModel& model, const std::vector<double>& sv_features,
                              const FeatureBuilder& features, const Dataset& query,
                              const std::vector<int>& runs);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_TRAINER_H_
