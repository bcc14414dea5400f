// Classification metrics of the paper (§5): true positive rate (converging robots predicted to
// converge), true negative rate, balanced accuracy, precision, F1, and ROC AUC.
#ifndef ASTROCONV_CORE_METRICS_H_
#define ASTROCONV_CORE_METRICS_H_

#include <cstdint>
#include <utility>
#include <vector>

namespace astroconv {

struct Confusion {
  long tp = 0, fp = 0, tn = 0, fn = 0;

  void Add(bool predicted, bool actual) {
    if (predicted) (actual ? tp : fp) += 1;
    else (actual ? fn : tn) += 1;
  }
  Confusion& operator+=(const Confusion& o) {
    tp += o.tp; fp += o.fp; tn += o.tn; fn += o.fn;
    return *this;
  }
};

// Metric values; NaN where undefined (e.g. TPR without any positive sample).
struct Metrics {
  double tpr, tnr, ba, precision, f1, auc;
};

Metrics FromConfusion(const Confusion& c, double auc);

// Area under the ROC curve of `scores` (higher = more likely class 1), with ties counted half
// (the Mann-Whitney statistic). NaN with one class only.
double RocAuc(const std::vector<double>& scores, const std::vector<std::uint8_t>& labels);

// Points (false positive rate, true positive rate) of the ROC curve, thresholds descending.
std::vector<std::pair<double, double>> RocCurve(const std::vector<double>& scores,
                                                const std::vector<std::uint8_t>& labels);

// The mean of the finite values (NaN when there are none), and the same per field.
double FiniteMean(const std::vector<double>& values);
Metrics MeanMetrics(const std::vector<Metrics>& values);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_METRICS_H_
