// The feature vectors of the paper (eq. cons and eq. gen), built the same way for training and
// serving: for robot i, the targets of i and of its neighbours in ascending id order,
//   constrained: [x_i, y_i, x_n1, y_n1, ..., x_nk, y_nk]
//   generalized: [x_i, y_i, p_i, x_n1, y_n1, p_n1, ...]  (parity after each robot's coordinates)
// Coordinates are min-max scaled to [-1, 1] with ranges taken from the training data; parity is
// encoded as (low, high) = (-0.5, +0.5) by default, as the paper argues from explained variance.
#ifndef ASTROCONV_CORE_FEATURES_H_
#define ASTROCONV_CORE_FEATURES_H_

#include <vector>

#include "core/focal_plane.h"
#include "core/geometry.h"
#include "core/robot.h"

namespace astroconv {

struct ParityEncoding {
  double clockwise = -0.5;         // parity 0
  double counter_clockwise = 0.5;  // parity 1
};

// Per-feature min-max ranges of one robot (parity features keep min = max = 0: not scaled).
struct FeatureScaling {
  std::vector<double> min;
  std::vector<double> max;
};

class FeatureBuilder {
 public:
  FeatureBuilder(const FocalPlane& plane, bool with_parity, ParityEncoding encoding = {});

  bool with_parity() const { return with_parity_; }
  const ParityEncoding& encoding() const { return encoding_; }
  // Robot i first, then its neighbours ascending.
  const std::vector<int>& Neighbourhood(int robot) const { return hoods_[static_cast<size_t>(robot)]; }
  int Dimension(int robot) const;

  // Unscaled features of `robot` for one run (targets and parities indexed by robot id).
  void Raw(int robot, const Vec2* targets, const Parity* parity, double* out) const;

  // Ranges of the coordinate features over `rows` (row-major, Dimension(robot) wide).
  FeatureScaling FitScaling(int robot, const std::vector<double>& rows) const;
  // Scales one raw feature vector in place: coordinates to [-1, 1] (0 where the range is
  // empty), parities to the encoding.
  void Scale(int robot, const FeatureScaling& scaling, double* features) const;

 private:
  bool IsParity(int index) const { return with_parity_ && index % 3 == 2; }

  bool with_parity_;
  ParityEncoding encoding_;
  std::vector<std::vector<int>> hoods_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_FEATURES_H_
