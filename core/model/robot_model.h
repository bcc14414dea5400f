// One robot's trained predictor as a bundle holds it: the neighbourhood whose targets it reads,
// their scaling, the RBF SVM and the Platt sigmoid that turns its decision into a probability.
#ifndef ASTROCONV_CORE_MODEL_ROBOT_MODEL_H_
#define ASTROCONV_CORE_MODEL_ROBOT_MODEL_H_

#include <vector>

#include "core/model/calibration.h"
#include "core/model/features.h"
#include "core/model/hyperparameters.h"
#include "core/model/svm.h"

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

}  // namespace astroconv

#endif  // ASTROCONV_CORE_MODEL_ROBOT_MODEL_H_
