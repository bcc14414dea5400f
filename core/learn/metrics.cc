#include "core/learn/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace astroconv {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
double Ratio(long a, long b) {
  return b > 0 ? static_cast<double>(a) / static_cast<double>(b) : kNaN;
}
}  // namespace

Metrics FromConfusion(const Confusion& c, double auc) {
  Metrics m;
  m.tpr = Ratio(c.tp, c.tp + c.fn);
  m.tnr = Ratio(c.tn, c.tn + c.fp);
  m.ba = (std::isfinite(m.tpr) && std::isfinite(m.tnr)) ? 0.5 * (m.tpr + m.tnr) : kNaN;
  m.precision = Ratio(c.tp, c.tp + c.fp);
  m.f1 = (std::isfinite(m.precision) && std::isfinite(m.tpr) && m.precision + m.tpr > 0)
             ? 2 * m.precision * m.tpr / (m.precision + m.tpr)
             : kNaN;
  m.auc = auc;
  return m;
}

double RocAuc(const std::vector<double>& scores, const std::vector<std::uint8_t>& labels) {
  const size_t n = std::min(scores.size(), labels.size());
  std::vector<size_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return scores[a] < scores[b]; });
  // Sum of the ranks of the positives, average ranks for ties.
  double rank_sum = 0.0;
  long pos = 0;
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j < n && scores[idx[j]] == scores[idx[i]]) ++j;
    const double avg_rank = 0.5 * static_cast<double>(i + 1 + j);  // ranks i+1..j
    for (size_t k = i; k < j; ++k) {
      if (labels[idx[k]]) {
        rank_sum += avg_rank;
        ++pos;
      }
    }
    i = j;
  }
  const long neg = static_cast<long>(n) - pos;
  if (pos == 0 || neg == 0) return kNaN;
  return (rank_sum - 0.5 * static_cast<double>(pos) * static_cast<double>(pos + 1)) /
         (static_cast<double>(pos) * static_cast<double>(neg));
}

std::vector<std::pair<double, double>> RocCurve(const std::vector<double>& scores,
                                                const std::vector<std::uint8_t>& labels) {
  const size_t n = std::min(scores.size(), labels.size());
  std::vector<size_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return scores[a] > scores[b]; });
  long pos = 0, neg = 0;
  for (size_t i = 0; i < n; ++i) (labels[i] ? pos : neg) += 1;
  std::vector<std::pair<double, double>> curve{{0.0, 0.0}};
  if (pos == 0 || neg == 0) return curve;
  long tp = 0, fp = 0;
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j < n && scores[idx[j]] == scores[idx[i]]) {
      (labels[idx[j]] ? tp : fp) += 1;
      ++j;
    }
    curve.emplace_back(static_cast<double>(fp) / static_cast<double>(neg),
                       static_cast<double>(tp) / static_cast<double>(pos));
    i = j;
  }
  return curve;
}

double FiniteMean(const std::vector<double>& values) {
  double sum = 0.0;
  long n = 0;
  for (double v : values) {
    if (std::isfinite(v)) {
      sum += v;
      ++n;
    }
  }
  return n ? sum / static_cast<double>(n) : kNaN;
}

Metrics MeanMetrics(const std::vector<Metrics>& values) {
  auto field = [&](double Metrics::*f) {
    std::vector<double> v;
    for (const auto& m : values) v.push_back(m.*f);
    return FiniteMean(v);
  };
  return {field(&Metrics::tpr),       field(&Metrics::tnr), field(&Metrics::ba),
          field(&Metrics::precision), field(&Metrics::f1),  field(&Metrics::auc)};
}

SwarmRateAgreement AgreeSwarmRates(const std::vector<double>& predicted,
                                   const std::vector<double>& simulated, double constant,
                                   int group) {
  SwarmRateAgreement a;
  const size_t n = std::min(predicted.size(), simulated.size());
  a.runs = static_cast<int>(n);
  if (n == 0) {
    a.r = a.r2 = a.mae_pp = a.bias_pp = a.mae_constant_pp = a.sd_simulated_pp = a.sd_predicted_pp =
        kNaN;
    a.selection_gain_pp = a.oracle_gain_pp = kNaN;
    return a;
  }
  double mp = 0.0, ms = 0.0, abs_err = 0.0, err = 0.0, abs_const = 0.0;
  for (size_t k = 0; k < n; ++k) {
    mp += predicted[k];
    ms += simulated[k];
    abs_err += std::abs(predicted[k] - simulated[k]);
    err += predicted[k] - simulated[k];
    abs_const += std::abs(constant - simulated[k]);
  }
  const double dn = static_cast<double>(n);
  mp /= dn;
  ms /= dn;
  double spp = 0.0, sss = 0.0, sps = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const double dp = predicted[k] - mp, ds = simulated[k] - ms;
    spp += dp * dp;
    sss += ds * ds;
    sps += dp * ds;
  }
  a.r = spp > 0.0 && sss > 0.0 ? sps / std::sqrt(spp * sss) : kNaN;
  a.r2 = a.r * a.r;
  a.mae_pp = 100.0 * abs_err / dn;
  a.bias_pp = 100.0 * err / dn;
  a.mae_constant_pp = 100.0 * abs_const / dn;
  a.sd_simulated_pp = 100.0 * std::sqrt(sss / dn);
  a.sd_predicted_pp = 100.0 * std::sqrt(spp / dn);
  double selection = 0.0, oracle = 0.0;
  const size_t g = static_cast<size_t>(std::max(1, group));
  for (size_t start = 0; start + g <= n; start += g) {
    size_t by_prediction = start;
    double mean = 0.0, best = simulated[start];
    for (size_t k = start; k < start + g; ++k) {
      mean += simulated[k];
      best = std::max(best, simulated[k]);
      if (predicted[k] > predicted[by_prediction]) by_prediction = k;
    }
    mean /= static_cast<double>(g);
    selection += simulated[by_prediction] - mean;
    oracle += best - mean;
    ++a.groups;
  }
  a.selection_gain_pp = a.groups > 0 ? 100.0 * selection / a.groups : kNaN;
  a.oracle_gain_pp = a.groups > 0 ? 100.0 * oracle / a.groups : kNaN;
  return a;
}

}  // namespace astroconv
