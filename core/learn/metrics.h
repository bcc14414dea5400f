// Classification metrics of the paper (§5): true positive rate (converging robots predicted to
// converge), true negative rate, balanced accuracy, precision, F1, and ROC AUC.
#ifndef ASTROCONV_CORE_LEARN_METRICS_H_
#define ASTROCONV_CORE_LEARN_METRICS_H_

#include <cstdint>
#include <utility>
#include <vector>

namespace astroconv {

struct Confusion {
  long tp = 0, fp = 0, tn = 0, fn = 0;

  void Add(bool predicted, bool actual) {
    if (predicted)
      (actual ? tp : fp) += 1;
    else
      (actual ? fn : tn) += 1;
  }
  Confusion& operator+=(const Confusion& o) {
    tp += o.tp;
    fp += o.fp;
    tn += o.tn;
    fn += o.fn;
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

// How well predicted swarm convergence rates follow the simulated ones from one run (or
// assignment) to the next: what a planner steering by the predictions needs (issue 14 §1).
// Rates are fractions in [0, 1]; the _pp figures are percentage points.
struct SwarmRateAgreement {
  int runs = 0;
  double r = 0.0;   // Pearson correlation of predicted with simulated (NaN if either is constant)
  double r2 = 0.0;  // r * r
  double mae_pp = 0.0;   // mean |predicted - simulated|
  double bias_pp = 0.0;  // mean (predicted - simulated)
  double mae_constant_pp =
      0.0;  // the same for a constant prediction (e.g. the training runs' mean)
  double sd_simulated_pp = 0.0;  // population standard deviations across the runs
  double sd_predicted_pp = 0.0;
  // Consecutive groups of `group` runs (a remainder is left out): in each, the gain over the
  // group's mean simulated rate of the run ranked first by prediction (ties: the first), and of
  // the run ranked first by simulation (the oracle); means over the groups, NaN without a group.
  int groups = 0;
  double selection_gain_pp = 0.0;
  double oracle_gain_pp = 0.0;
};

// `predicted` and `simulated` have one rate per run, in the same order (sizes must match).
SwarmRateAgreement AgreeSwarmRates(const std::vector<double>& predicted,
                                   const std::vector<double>& simulated, double constant,
                                   int group = 16);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_METRICS_H_
