// Training one robot's predictor from a dataset: its feature rows, min-max scaling, the RBF SVM
// and the Platt calibration of its decision values on held-out runs.
#ifndef ASTROCONV_CORE_TRAINER_H_
#define ASTROCONV_CORE_TRAINER_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/calibration.h"
#include "core/dataset.h"
#include "core/features.h"
#include "core/hyperparameters.h"
#include "core/svm.h"

namespace astroconv {

struct RobotModel {
  int robot = 0;
  int neighbourhood_type = 0;
  Hyper hyper;
  // Feature order: the robot, then its neighbours ascending.
  std::vector<int> neighbourhood;
  FeatureScaling scaling;
  // svm.sv_rows are run indices of the training dataset.
  RbfSvm svm;
  PlattSigmoid platt;
};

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

#endif  // ASTROCONV_CORE_TRAINER_H_
