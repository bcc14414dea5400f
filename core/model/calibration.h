// Calibrated probabilities from SVM decision values: Platt's sigmoid
//   P(converge | f) = 1 / (1 + exp(a f + b)),
// fitted on decision values of samples the model was not trained on, with Platt's smoothed
// targets, by the Newton method with backtracking of Lin, Lin and Weng, "A note on Platt's
// probabilistic outputs for support vector machines", Machine Learning 68 (2007).
#ifndef ASTROCONV_CORE_MODEL_CALIBRATION_H_
#define ASTROCONV_CORE_MODEL_CALIBRATION_H_

#include <cmath>
#include <cstdint>
#include <vector>

namespace astroconv {

struct PlattSigmoid {
  double a = -1.0;
  double b = 0.0;

  double Probability(double decision) const {
    const double z = a * decision + b;
    // Written so that exp never overflows.
    return z >= 0 ? std::exp(-z) / (1.0 + std::exp(-z)) : 1.0 / (1.0 + std::exp(z));
  }
};

// Fits the sigmoid to `decisions` with labels 0/1 (1 = converged). With no samples, or one
// class only, returns the sigmoid through the empirical rate at f = 0 with the default slope.
PlattSigmoid FitPlatt(const std::vector<double>& decisions,
                      const std::vector<std::uint8_t>& labels);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_MODEL_CALIBRATION_H_
