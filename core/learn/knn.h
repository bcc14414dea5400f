// The weighted k-NN predictor of the paper's predecessor (Macktoobian et al., IEEE T-ASE,
// "data-driven convergence prediction of astrobots swarms"; the authors' public MATLAB code
// Matin-Macktoobian/kNN_Astrobots_Convergence_Prediction),
// the baseline the SVMs are compared with. Lazy: every query scans the training runs.
//
// A robot j's neighbourhood is every robot whose base is closer than 36 mm (itself included).
// The distance between two runs over that neighbourhood is the sum of the Euclidean distances
// between corresponding targets. For robot i and each neighbourhood j containing it, the K = 51
// nearest training runs vote: p_ij = conv / (conv + w_i * nonconv), where conv / nonconv count
// robot i's outcomes among them and w_i is robot i's converged / non-converged ratio in training.
// Robot i's probability is the mean of p_ij over those neighbourhoods; it converges when >= 0.5.
#ifndef ASTROCONV_CORE_LEARN_KNN_H_
#define ASTROCONV_CORE_LEARN_KNN_H_

#include <vector>

#include "core/data/dataset.h"
#include "core/plane/focal_plane.h"

namespace astroconv {

struct KnnParams {
  int k = 51;
  double radius_mm = 36.0;
  double threshold = 0.5;
};

class KnnBaseline {
 public:
  KnnBaseline(const FocalPlane& plane, KnnParams params = {});

  const KnnParams& params() const { return params_; }
  // Robots within the radius of robot j's base (j included), ascending.
  const std::vector<int>& Neighbourhood(int j) const { return hoods_[static_cast<size_t>(j)]; }

  // P(converge) of each robot in `robots` for each run in `query_runs` of `query`, learnt from
  // `train_runs` of `train`: result[q][r] for query_runs[q] and robots[r].
  std::vector<std::vector<double>> Predict(const Dataset& train, const std::vector<int>& train_runs,
                                           const Dataset& query, const std::vector<int>& query_runs,
                                           const std::vector<int>& robots) const;

 private:
  KnnParams params_;
  std::vector<std::vector<int>> hoods_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_KNN_H_
