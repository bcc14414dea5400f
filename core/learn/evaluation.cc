#include "core/learn/evaluation.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"
#include "core/learn/cross_validation.h"
#include "core/learn/knn.h"
#include "core/learn/pca.h"
#include "core/learn/trainer.h"
#include "core/model/robot_model.h"

namespace astroconv {
namespace {

void Append(PooledScores& to, const FoldResult& fold) {
  to.scores.insert(to.scores.end(), fold.scores.begin(), fold.scores.end());
  to.labels.insert(to.labels.end(), fold.labels.begin(), fold.labels.end());
}

Metrics WeightedByLayout(const FocalPlane& plane,
                         const std::map<int, std::vector<Metrics>>& by_type) {
  const auto counts = plane.NeighbourhoodTypeCounts();
  Metrics out{0, 0, 0, 0, 0, 0};
  double total = 0;
  for (const auto& [nt, v] : by_type) {
    const Metrics m = MeanMetrics(v);
    const double wgt = counts.count(nt) ? counts.at(nt) : 0;
    for (double Metrics::*f : {&Metrics::tpr, &Metrics::tnr, &Metrics::ba, &Metrics::precision,
                               &Metrics::f1, &Metrics::auc}) {
      out.*f += wgt * m.*f;
    }
    total += wgt;
  }
  for (double Metrics::*f : {&Metrics::tpr, &Metrics::tnr, &Metrics::ba, &Metrics::precision,
                             &Metrics::f1, &Metrics::auc}) {
    out.*f /= total;
  }
  return out;
}

// Every robot trained on the runs left after a test and a calibration part are held out, its
// sigmoid fitted on the calibration part, and the expected converging fraction compared with the
// simulated one on each test run.
absl::StatusOr<SwarmRateEvaluation> EvaluateSwarmRate(const Dataset& data, const FocalPlane& plane,
                                                      const FeatureBuilder& features,
                                                      const HyperTable& hyper,
                                                      const EvaluationOptions& options,
                                                      const ParallelRunner& run) {
  std::vector<int> rest, test, train, calib;
  SplitRuns(data.runs(), options.rate_fraction, options.seed + 7919, rest, test);
  std::vector<int> rest_train, rest_calib;
  SplitRuns(static_cast<int>(rest.size()), options.rate_fraction / (1.0 - options.rate_fraction),
            options.seed + 104729, rest_train, rest_calib);
  for (int k : rest_train) train.push_back(rest[static_cast<size_t>(k)]);
  for (int k : rest_calib) calib.push_back(rest[static_cast<size_t>(k)]);
  SwarmRateEvaluation out;
  out.train_runs = static_cast<int>(train.size());
  out.calibration_runs = static_cast<int>(calib.size());
  out.test_runs = static_cast<int>(test.size());
  std::vector<std::vector<double>> prob(static_cast<size_t>(data.robots()));
  ASTROCONV_RETURN_IF_ERROR(
      run("evaluate: swarm rate (every robot)", data.robots(), [&](int robot) {
        ASTROCONV_ASSIGN_OR_RETURN(
            const RobotModel model,
            TrainRobot(data, features, robot, hyper.For(plane.NeighbourhoodType(robot)), train,
                       calib));
        const std::vector<double> dec =
            Decisions(model, SupportVectorFeatures(model, data, features), features, data, test);
        auto& p = prob[static_cast<size_t>(robot)];
        for (double d : dec) p.push_back(model.platt.Probability(d));
        return absl::OkStatus();
      }));
  for (size_t q = 0; q < test.size(); ++q) {
    double predicted = 0.0, simulated = 0.0;
    for (int i = 0; i < data.robots(); ++i) {
      predicted += prob[static_cast<size_t>(i)][q];
      simulated += data.converged(test[q], i) ? 1.0 : 0.0;
    }
    out.predicted.push_back(predicted / data.robots());
    out.simulated.push_back(simulated / data.robots());
  }
  // The constant to beat: the training runs' mean simulated rate.
  double train_mean = 0.0;
  for (int r : train) {
    for (int i = 0; i < data.robots(); ++i) train_mean += data.converged(r, i) ? 1.0 : 0.0;
  }
  train_mean /= static_cast<double>(train.size()) * data.robots();
  out.agreement = AgreeSwarmRates(out.predicted, out.simulated, train_mean);
  return out;
}

}  // namespace

absl::StatusOr<Evaluation> Evaluate(const Dataset& data, const FocalPlane& plane,
                                    const FeatureBuilder& features, const HyperTable& hyper,
                                    const EvaluationOptions& options, const ParallelRunner& run) {
  if (options.folds < 2 || options.folds > data.runs()) {
    return absl::InvalidArgumentError(options.folds > data.runs() ? "more folds than runs"
                                                                  : "at least 2 folds");
  }
  if (options.robots.empty()) return absl::InvalidArgumentError("no robots to evaluate");
  for (int robot : options.robots) {
    if (robot < 0 || robot >= data.robots()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("robot %d is not in the layout's %d", robot, data.robots()));
    }
  }
  const auto folds = MakeFolds(data.runs(), options.folds, options.seed);
  const size_t nf = folds.size();
  const std::vector<int>& robots = options.robots;
  const size_t nr = robots.size();
  // Per robot and fold: the held-out results of the SVM and of the k-NN.
  std::vector<std::vector<FoldResult>> svm(nr, std::vector<FoldResult>(nf)),
      knn(nr, std::vector<FoldResult>(nf));
  ASTROCONV_RETURN_IF_ERROR(run("evaluate: SVM folds", static_cast<int>(nr * nf), [&](int task) {
    const size_t r = static_cast<size_t>(task) / nf, f = static_cast<size_t>(task) % nf;
    const int robot = robots[r];
    ASTROCONV_ASSIGN_OR_RETURN(
        svm[r][f],
        SvmFold(data, features, robot, hyper.For(plane.NeighbourhoodType(robot)), folds, f));
    return absl::OkStatus();
  }));
  const KnnBaseline baseline(plane, KnnParams{options.knn_k, 36.0, 0.5});
  ASTROCONV_RETURN_IF_ERROR(run("evaluate: k-NN folds", static_cast<int>(nf), [&](int fi) {
    const size_t f = static_cast<size_t>(fi);
    std::vector<FoldResult> results = KnnFold(baseline, data, robots, folds, f);
    for (size_t r = 0; r < nr; ++r) knn[r][f] = std::move(results[r]);
    return absl::OkStatus();
  }));

  // Metrics averaged over folds per robot, then over robots (swarm) and per type.
  Evaluation e;
  e.folds = static_cast<int>(nf);
  e.knn_k = options.knn_k;
  std::map<int, std::vector<Metrics>> svm_nt, knn_nt;
  std::vector<Metrics> svm_robot, knn_robot;
  for (size_t r = 0; r < nr; ++r) {
    std::vector<Metrics> s, k;
    for (size_t f = 0; f < nf; ++f) {
      s.push_back(svm[r][f].metrics);
      k.push_back(knn[r][f].metrics);
    }
    RobotEvaluation re{robots[r], plane.NeighbourhoodType(robots[r]), MeanMetrics(s),
                       MeanMetrics(k)};
    svm_robot.push_back(re.svm);
    knn_robot.push_back(re.knn);
    svm_nt[re.nt].push_back(re.svm);
    knn_nt[re.nt].push_back(re.knn);
    e.robots.push_back(re);
  }
  for (size_t r = 0; r < nr; ++r) {  // pooled in robot, then fold order
    for (size_t f = 0; f < nf; ++f) {
      Append(e.svm_pooled, svm[r][f]);
      Append(e.knn_pooled, knn[r][f]);
    }
  }
  e.svm_swarm = MeanMetrics(svm_robot);
  e.knn_swarm = MeanMetrics(knn_robot);
  for (const auto& [nt, v] : svm_nt) {
    e.per_type[nt] =
        TypeEvaluation{static_cast<int>(v.size()), MeanMetrics(v), MeanMetrics(knn_nt[nt])};
  }
  // With a stratified sample, each type's mean weighted by its share of the layout's robots
  // estimates the whole swarm's mean (NT6 is 84 % of sdss-v-487).
  e.svm_weighted = WeightedByLayout(plane, svm_nt);
  e.knn_weighted = WeightedByLayout(plane, knn_nt);
  if (options.swarm_rate) {
    ASTROCONV_ASSIGN_OR_RETURN(e.rate,
                               EvaluateSwarmRate(data, plane, features, hyper, options, run));
  }
  return e;
}

ParityPca ParityScalingPca(const Dataset& data, const FocalPlane& plane,
                           const FeatureBuilder& features, const std::vector<int>& robots) {
  ParityPca out;
  out.robot = robots.front();
  for (int r : robots) {
    if (plane.NeighbourhoodType(r) > plane.NeighbourhoodType(out.robot)) out.robot = r;
  }
  std::vector<int> all(static_cast<size_t>(data.runs()));
  for (int k = 0; k < data.runs(); ++k) all[static_cast<size_t>(k)] = k;
  const std::vector<double> raw = RobotRows(data, features, out.robot, all);
  const FeatureScaling scaling = features.FitScaling(out.robot, raw);
  const size_t d = static_cast<size_t>(features.Dimension(out.robot));
  std::vector<std::vector<double>> ratios;
  for (ParityEncoding enc : {ParityEncoding{-1.0, 1.0}, features.encoding()}) {
    const FeatureBuilder fb(plane, true, enc);
    std::vector<double> rows = raw;
    for (size_t k = 0; k < all.size(); ++k) fb.Scale(out.robot, scaling, &rows[k * d]);
    ratios.push_back(ExplainedVarianceRatios(rows, static_cast<int>(d)));
  }
  out.parities = static_cast<int>(d / 3);
  out.ratios_pm1 = std::move(ratios[0]);
  out.ratios_configured = std::move(ratios[1]);
  return out;
}

}  // namespace astroconv
