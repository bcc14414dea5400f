#include "core/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace astroconv {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
double Ratio(long a, long b) { return b > 0 ? static_cast<double>(a) / static_cast<double>(b) : kNaN; }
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
    curve.emplace_back(static_cast<double>(fp) / static_cast<double>(neg), static_cast<double>(tp) / static_cast<double>(pos));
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
  return {field(&Metrics::tpr), field(&Metrics::tnr), field(&Metrics::ba),
          field(&Metrics::precision), field(&Metrics::f1), field(&Metrics::auc)};
}

}  // namespace astroconv
