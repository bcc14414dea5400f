#include "core/model/calibration.h"

#include <algorithm>

namespace astroconv {
namespace {

// Negative log-likelihood of targets t under P = 1/(1+exp(a f + b)), computed stably.
double Objective(const std::vector<double>& f, const std::vector<double>& t, double a, double b) {
  double v = 0.0;
  for (size_t i = 0; i < f.size(); ++i) {
    const double z = a * f[i] + b;
    v += z >= 0 ? t[i] * z + std::log1p(std::exp(-z)) : (t[i] - 1.0) * z + std::log1p(std::exp(z));
  }
  return v;
}

}  // namespace

PlattSigmoid FitPlatt(const std::vector<double>& decisions,
                      const std::vector<std::uint8_t>& labels) {
  const size_t n = std::min(decisions.size(), labels.size());
  double pos = 0, neg = 0;
  for (size_t i = 0; i < n; ++i) (labels[i] ? pos : neg) += 1.0;
  PlattSigmoid s;
  if (pos == 0 || neg == 0) {
    const double rate = (pos + 1.0) / (pos + neg + 2.0);
    s.b = std::log((1.0 - rate) / rate);
    return s;
  }
  // Platt's smoothed targets avoid overfitting the sigmoid to separable data.
  const double hi = (pos + 1.0) / (pos + 2.0);
  const double lo = 1.0 / (neg + 2.0);
  std::vector<double> f(decisions.begin(), decisions.begin() + static_cast<std::ptrdiff_t>(n));
  std::vector<double> t(n);
  for (size_t i = 0; i < n; ++i) t[i] = labels[i] ? hi : lo;
  double a = 0.0;
  double b = std::log((neg + 1.0) / (pos + 1.0));
  double value = Objective(f, t, a, b);
  constexpr double kSigma = 1e-12;  // keeps the Hessian positive definite
  for (int iter = 0; iter < 100; ++iter) {
    double h11 = kSigma, h22 = kSigma, h21 = 0.0, g1 = 0.0, g2 = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const double z = a * f[i] + b;
      double p, q;  // p = P(converged) = 1/(1+e^z), q = 1 - p
      if (z >= 0) {
        p = std::exp(-z) / (1.0 + std::exp(-z));
        q = 1.0 / (1.0 + std::exp(-z));
      } else {
        p = 1.0 / (1.0 + std::exp(z));
        q = std::exp(z) / (1.0 + std::exp(z));
      }
      const double w = p * q;
      h11 += f[i] * f[i] * w;
      h22 += w;
      h21 += f[i] * w;
      const double d1 = t[i] - p;
      g1 += f[i] * d1;
      g2 += d1;
    }
    if (std::abs(g1) < 1e-5 && std::abs(g2) < 1e-5) break;
    const double det = h11 * h22 - h21 * h21;
    const double da = -(h22 * g1 - h21 * g2) / det;
    const double db = -(-h21 * g1 + h11 * g2) / det;
    const double gd = g1 * da + g2 * db;
    double step = 1.0;
    bool improved = false;
    while (step >= 1e-10) {
      const double na = a + step * da, nb = b + step * db;
      const double nv = Objective(f, t, na, nb);
      if (nv < value + 1e-4 * step * gd) {
        a = na;
        b = nb;
        value = nv;
        improved = true;
        break;
      }
      step /= 2.0;
    }
    if (!improved) break;
  }
  s.a = a;
  s.b = b;
  return s;
}

}  // namespace astroconv
