// core/learn: metrics, SVM training, folds and the k-NN baseline.
#include <libsvm/svm.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/base/random.h"
#include "core/learn/bundle_builder.h"
#include "core/learn/cross_validation.h"
#include "core/learn/knn.h"
#include "core/learn/metrics.h"
#include "core/learn/rbf_ridge.h"
#include "core/learn/svm_training.h"
#include "core/learn/trainer.h"
#include "core/model/calibration.h"
#include "core/model/features.h"
#include "core/model/libsvm_export.h"
#include "core/model/model_bundle.h"
#include "gtest/gtest.h"
#include "tests/synthetic_dataset.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

TEST(Metrics, HandComputed) {
  Confusion c;
  c.tp = 6;
  c.fn = 2;
  c.tn = 3;
  c.fp = 1;
  const Metrics m = FromConfusion(c, 0.5);
  EXPECT_DOUBLE_EQ(m.tpr, 0.75);
  EXPECT_DOUBLE_EQ(m.tnr, 0.75);
  EXPECT_DOUBLE_EQ(m.ba, 0.75);
  EXPECT_DOUBLE_EQ(m.precision, 6.0 / 7.0);
  EXPECT_NEAR(m.f1, 2 * (6.0 / 7) * 0.75 / (6.0 / 7 + 0.75), 1e-12);
  EXPECT_DOUBLE_EQ(RocAuc({0.1, 0.4, 0.35, 0.8}, {0, 0, 1, 1}), 0.75);
  EXPECT_DOUBLE_EQ(RocAuc({1, 1, 1, 1}, {0, 1, 0, 1}), 0.5);  // ties count half
  EXPECT_TRUE(std::isnan(RocAuc({1, 2}, {1, 1})));
  EXPECT_TRUE(std::isnan(FromConfusion(Confusion{}, 0).tpr));
  EXPECT_DOUBLE_EQ(FiniteMean({1.0, std::nan(""), 3.0}), 2.0);
}

// Issue 14 §1: the swarm-rate agreement figures on hand-computed cases.
TEST(SwarmRateAgreement, PerfectConstantAndReversedPredictors) {
  // Two groups of 4: simulated means 0.75 and 0.55; best 0.9 and 0.7; worst 0.6 and 0.4.
  const std::vector<double> sim = {0.7, 0.8, 0.9, 0.6, 0.5,
                                   0.7, 0.4, 0.6, 0.99};  // the 9th: a remainder
  const SwarmRateAgreement perfect = AgreeSwarmRates(sim, sim, 0.7, 4);
  EXPECT_EQ(perfect.runs, 9);
  EXPECT_NEAR(perfect.r, 1.0, 1e-12);
  EXPECT_NEAR(perfect.r2, 1.0, 1e-12);
  EXPECT_EQ(perfect.mae_pp, 0.0);
  EXPECT_EQ(perfect.groups, 2);
  EXPECT_NEAR(perfect.selection_gain_pp, 100.0 * ((0.9 - 0.75) + (0.7 - 0.55)) / 2, 1e-9);  // 15 pp
  EXPECT_NEAR(perfect.oracle_gain_pp, perfect.selection_gain_pp, 1e-12);
  EXPECT_NEAR(perfect.sd_predicted_pp, perfect.sd_simulated_pp, 1e-12);
  // MAE of the constant 0.7: |0, .1, .2, .1, .2, 0, .3, .1, .29| / 9.
  EXPECT_NEAR(perfect.mae_constant_pp, 100.0 * 1.29 / 9.0, 1e-9);

  const std::vector<double> constant(sim.size(), 0.66);
  const SwarmRateAgreement flat = AgreeSwarmRates(constant, sim, 0.66, 4);
  EXPECT_TRUE(std::isnan(flat.r));
  EXPECT_EQ(flat.sd_predicted_pp, 0.0);
  EXPECT_NEAR(flat.mae_pp, flat.mae_constant_pp, 1e-12);
  // All tied: the first run of each group is picked (0.7 and 0.5).
  EXPECT_NEAR(flat.selection_gain_pp, 100.0 * ((0.7 - 0.75) + (0.5 - 0.55)) / 2, 1e-9);

  std::vector<double> reversed;
  for (double v : sim) reversed.push_back(1.0 - v);
  const SwarmRateAgreement worst = AgreeSwarmRates(reversed, sim, 0.7, 4);
  EXPECT_NEAR(worst.r, -1.0, 1e-12);
  EXPECT_NEAR(worst.selection_gain_pp, 100.0 * ((0.6 - 0.75) + (0.4 - 0.55)) / 2, 1e-9);  // -15 pp
  EXPECT_NEAR(worst.oracle_gain_pp, 15.0, 1e-9);
  EXPECT_NEAR(worst.bias_pp, 100.0 * (1.0 - 2.0 * (6.19 / 9.0)), 1e-9);

  const SwarmRateAgreement few = AgreeSwarmRates({0.5, 0.6}, {0.5, 0.7}, 0.6, 16);
  EXPECT_EQ(few.groups, 0);
  EXPECT_TRUE(std::isnan(few.selection_gain_pp));
  EXPECT_NEAR(few.r, 1.0, 1e-12);
}

TEST(Svm, SeparableCaseIsLearntAlmostPerfectly) {
  // Robot converges exactly when its own target is on the +x side of its base: a rule the
  // features make easy to separate.
  const FocalPlane plane = *FocalPlane::Hexagonal(7);
  const Dataset d =
      SyntheticDataset(plane, 400, Scenario::kConstrained, [&](const Assignment& a, int i) {
        return a.targets[static_cast<size_t>(i)].x > plane.robot(i).base.x;
      });
  const FeatureBuilder features(plane, false);
  const auto folds = MakeFolds(d.runs(), 5, 1);
  for (int robot : {0, 3}) {
    std::vector<Metrics> m;
    for (size_t f = 0; f < folds.size(); ++f) {
      auto r = SvmFold(d, features, robot, Hyper{1.0, 1.0, 0}, folds, f);
      ASSERT_TRUE(r.ok()) << r.status();
      m.push_back(r->metrics);
    }
    EXPECT_GT(MeanMetrics(m).ba, 0.93) << robot;
  }
}

TEST(Svm, NoiseIsNotLearnt) {
  const FocalPlane plane = *FocalPlane::Hexagonal(7);
  Rng noise(9);
  const Dataset d = SyntheticDataset(plane, 300, Scenario::kConstrained,
                                     [&](const Assignment&, int) { return noise.Uniform() < 0.5; });
  const FeatureBuilder features(plane, false);
  const auto folds = MakeFolds(d.runs(), 5, 1);
  std::vector<Metrics> m;
  for (size_t f = 0; f < folds.size(); ++f)
    m.push_back(SvmFold(d, features, 0, Hyper{1.0, 1.0, 0}, folds, f)->metrics);
  EXPECT_LT(MeanMetrics(m).ba, 0.62);
}

TEST(Svm, OneClassGivesAConstantModel) {
  auto m = TrainRbfSvm({0, 1, 2, 3}, 2, {1, 1}, SvmParams{});
  ASSERT_TRUE(m.ok());
  EXPECT_TRUE(m->coef.empty());
  EXPECT_GT(DecisionValue(*m, nullptr, std::vector<double>{5, 5}.data()), 0.0);
  EXPECT_EQ(TrainRbfSvm({0, 1}, 2, {1, 0}, SvmParams{}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// Distillation's regression: an epsilon-SVR fits a smooth function to within its tube, and a
// wider tube takes fewer support vectors.
TEST(Svr, FitsASmoothFunctionWithinItsTube) {
  std::vector<double> rows, y;
  for (int a = 0; a < 15; ++a) {
    for (int b = 0; b < 15; ++b) {
      const double u = -1.0 + a / 7.0, v = -1.0 + b / 7.0;
      rows.push_back(u);
      rows.push_back(v);
      y.push_back(std::sin(2.0 * u) + 0.5 * v * v);
    }
  }
  SvmParams p;
  p.sigma = 0.7;
  p.c = 20.0;
  p.tolerance = 1e-5;
  auto narrow = TrainRbfSvr(rows, 2, y, p, 0.02);
  ASSERT_TRUE(narrow.ok()) << narrow.status();
  std::vector<double> sv;
  for (int r : narrow->sv_rows) {
    const auto at = 2 * static_cast<size_t>(r);
    sv.insert(sv.end(), {rows[at], rows[at + 1]});
  }
  double worst = 0.0;
  for (size_t k = 0; k < y.size(); ++k)
    worst = std::max(worst, std::abs(DecisionValue(*narrow, sv.data(), &rows[2 * k]) - y[k]));
  EXPECT_LT(worst, 0.02 + 1e-3);
  auto wide = TrainRbfSvr(rows, 2, y, p, 0.2);
  ASSERT_TRUE(wide.ok());
  EXPECT_LT(wide->sv_rows.size() * 2, narrow->sv_rows.size());
  // A constant target needs no support vector: the value is -rho.
  auto flat = TrainRbfSvr(rows, 2, std::vector<double>(y.size(), 0.75), p, 0.1);
  ASSERT_TRUE(flat.ok());
  EXPECT_TRUE(flat->sv_rows.empty());
  EXPECT_NEAR(-flat->rho, 0.75, 0.1 + 1e-9);
  EXPECT_EQ(TrainRbfSvr(rows, 2, y, p, -0.1).status().code(), absl::StatusCode::kInvalidArgument);
  std::vector<double> bad = y;
  bad[3] = std::nan("");
  EXPECT_EQ(TrainRbfSvr(rows, 2, bad, p, 0.1).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(TrainRbfSvr(rows, 2, {1.0}, p, 0.1).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// A student distilled from a teacher's decision values reproduces them on the training runs
// (within its tube) and agrees with the teacher's classes on runs neither saw; its sigmoid is
// fitted on the calibration runs' outcomes.
TEST(Distillation, StudentFollowsTheTeacher) {
  const FocalPlane plane = *FocalPlane::Hexagonal(7);
  const Dataset d =
      SyntheticDataset(plane, 500, Scenario::kConstrained, [&](const Assignment& a, int i) {
        const Vec2 t = a.targets[static_cast<size_t>(i)];
        return t.x - plane.robot(i).base.x + 0.5 * (t.y - plane.robot(i).base.y) > 1.0;
      });
  const FeatureBuilder features(plane, false);
  std::vector<int> teach, student, calib, test;
  for (int r = 0; r < d.runs(); ++r)
    (r < 200 ? teach : r < 350 ? student : r < 400 ? calib : test).push_back(r);
  const int robot = 3;
  const Hyper hyper{1.0, 1.2, 0};
  auto teacher = TrainRobot(d, features, robot, hyper, teach, {});
  ASSERT_TRUE(teacher.ok()) << teacher.status();
  const std::vector<double> tsv = SupportVectorFeatures(*teacher, d, features);
  const std::vector<double> targets = Decisions(*teacher, tsv, features, d, student);
  DistillParams dp;
  dp.c = 10.0;
  dp.epsilon = 0.05;
  auto m = DistillRobot(d, features, robot, hyper, student, targets, dp, calib);
  ASSERT_TRUE(m.ok()) << m.status();
  for (int r : m->svm.sv_rows) EXPECT_TRUE(r >= 200 && r < 350) << r;  // the student's runs
  const std::vector<double> ssv = SupportVectorFeatures(*m, d, features);
  const std::vector<double> fitted = Decisions(*m, ssv, features, d, student);
  double worst = 0.0;
  for (size_t k = 0; k < student.size(); ++k)
    worst = std::max(worst, std::abs(fitted[k] - targets[k]));
  EXPECT_LT(worst, 0.06);
  const std::vector<double> ts = Decisions(*teacher, tsv, features, d, test);
  const std::vector<double> ss = Decisions(*m, ssv, features, d, test);
  int agree = 0;
  for (size_t k = 0; k < test.size(); ++k) agree += (ts[k] > 0) == (ss[k] > 0) ? 1 : 0;
  EXPECT_GE(agree, static_cast<int>(0.95 * static_cast<double>(test.size())));
  EXPECT_LT(m->platt.a, 0.0);  // fitted on the outcomes: larger decisions, likelier to converge
  EXPECT_EQ(DistillRobot(d, features, robot, hyper, student, {1.0, 2.0}, dp, calib).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// The least-squares expansion on given centres: a function that is such an expansion is
// recovered (coefficients, intercept, values anywhere), a constant gives no coefficients, the
// ridge shrinks them, and bad input is refused.
TEST(RbfRidge, RecoversAnExpansionAndShrinksWithTheRidge) {
  Rng rng(3);
  const int d = 2;
  std::vector<double> centres, rows;
  for (int k = 0; k < 6 * d; ++k) centres.push_back(rng.Uniform(-1.0, 1.0));
  for (int k = 0; k < 400 * d; ++k) rows.push_back(rng.Uniform(-1.0, 1.0));
  const std::vector<double> a = {1.5, -2.0, 0.5, 3.0, -1.0, 0.25};
  const double b = -0.3, gamma = 1.7;
  RbfSvm truth;
  truth.dimension = d;
  truth.gamma = gamma;
  truth.rho = -b;
  truth.coef = a;
  for (int k = 0; k < 6; ++k) truth.sv_rows.push_back(k);
  std::vector<double> y;
  for (size_t r = 0; r < 400; ++r) y.push_back(DecisionValue(truth, centres.data(), &rows[r * d]));
  RbfRidgeParams p;
  p.gamma = gamma;
  p.lambda = 0.0;
  auto fit = FitRbfRidge(centres, rows, y, d, p);
  ASSERT_TRUE(fit.ok()) << fit.status();
  ASSERT_EQ(fit->coef.size(), 6u);
  for (size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(fit->sv_rows[k], static_cast<int>(k));
    EXPECT_NEAR(fit->coef[k], a[k], 1e-6);
  }
  EXPECT_NEAR(fit->rho, -b, 1e-6);
  EXPECT_EQ(fit->gamma, gamma);
  const double x[2] = {0.9, -0.8};
  EXPECT_NEAR(DecisionValue(*fit, centres.data(), x), DecisionValue(truth, centres.data(), x),
              1e-6);

  auto flat = FitRbfRidge(centres, rows, std::vector<double>(400, 0.75), d, p);
  ASSERT_TRUE(flat.ok()) << flat.status();
  for (double c : flat->coef) EXPECT_NEAR(c, 0.0, 1e-6);
  EXPECT_NEAR(flat->rho, -0.75, 1e-6);

  double l1_free = 0.0, l1_ridge = 0.0;
  p.lambda = 0.1;
  auto shrunk = FitRbfRidge(centres, rows, y, d, p);
  ASSERT_TRUE(shrunk.ok()) << shrunk.status();
  for (size_t k = 0; k < 6; ++k) {
    l1_free += std::abs(fit->coef[k]);
    l1_ridge += std::abs(shrunk->coef[k]);
  }
  EXPECT_LT(l1_ridge, 0.9 * l1_free);

  p.lambda = 0.0;
  std::vector<double> twice = centres;
  twice.insert(twice.end(), centres.begin(), centres.begin() + d);  // centre 0 twice
  EXPECT_EQ(FitRbfRidge(twice, rows, y, d, p).status().code(),
            absl::StatusCode::kFailedPrecondition);
  std::vector<double> bad = y;
  bad[7] = std::nan("");
  EXPECT_EQ(FitRbfRidge(centres, rows, bad, d, p).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FitRbfRidge(centres, rows, {1.0}, d, p).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FitRbfRidge({}, rows, y, d, p).status().code(), absl::StatusCode::kInvalidArgument);
  p.gamma = 0.0;
  EXPECT_EQ(FitRbfRidge(centres, rows, y, d, p).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// A ridge student keeps every training run as a centre, follows the teacher's values on the fit
// runs (another dataset's: their outcomes unread), agrees with its classes on runs neither saw,
// and fits its sigmoid on the calibration runs' outcomes.
TEST(Distillation, RidgeStudentFollowsTheTeacherOnTheFitRuns) {
  const FocalPlane plane = *FocalPlane::Hexagonal(7);
  const auto rule = [&](const Assignment& a, int i) {
    const Vec2 t = a.targets[static_cast<size_t>(i)];
    return t.x - plane.robot(i).base.x + 0.5 * (t.y - plane.robot(i).base.y) > 1.0;
  };
  const Dataset d = SyntheticDataset(plane, 500, Scenario::kConstrained, rule);
  const Dataset fit_data = SyntheticDataset(plane, 600, Scenario::kConstrained, rule, 99);
  const FeatureBuilder features(plane, false);
  std::vector<int> teach, student, calib, test, fit_runs;
  for (int r = 0; r < d.runs(); ++r)
    (r < 200 ? teach : r < 350 ? student : r < 400 ? calib : test).push_back(r);
  for (int r = 0; r < fit_data.runs(); ++r) fit_runs.push_back(r);
  const int robot = 3;
  const Hyper hyper{1.0, 1.2, 0};
  auto teacher = TrainRobot(d, features, robot, hyper, teach, {});
  ASSERT_TRUE(teacher.ok()) << teacher.status();
  const std::vector<double> tsv = SupportVectorFeatures(*teacher, d, features);
  const std::vector<double> targets = Decisions(*teacher, tsv, features, fit_data, fit_runs);
  RidgeDistillParams rp;
  rp.lambda = 1e-6;
  auto m =
      RidgeDistillRobot(d, features, robot, hyper, student, fit_data, fit_runs, targets, rp, calib);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->svm.sv_rows, student);  // every training run a centre
  const std::vector<double> ssv = SupportVectorFeatures(*m, d, features);
  const std::vector<double> fitted = Decisions(*m, ssv, features, fit_data, fit_runs);
  double sq = 0.0, var = 0.0, mean = 0.0;
  for (double t : targets) mean += t / static_cast<double>(targets.size());
  for (size_t k = 0; k < fit_runs.size(); ++k) {
    sq += (fitted[k] - targets[k]) * (fitted[k] - targets[k]);
    var += (targets[k] - mean) * (targets[k] - mean);
  }
  EXPECT_LT(sq, 0.02 * var);  // explains > 98 % of the teacher's variance on the fit runs
  const std::vector<double> ts = Decisions(*teacher, tsv, features, d, test);
  const std::vector<double> ss = Decisions(*m, ssv, features, d, test);
  int agree = 0;
  for (size_t k = 0; k < test.size(); ++k) agree += (ts[k] > 0) == (ss[k] > 0) ? 1 : 0;
  EXPECT_GE(agree, static_cast<int>(0.95 * static_cast<double>(test.size())));
  EXPECT_LT(m->platt.a, 0.0);
  EXPECT_EQ(
      RidgeDistillRobot(d, features, robot, hyper, student, fit_data, fit_runs, {1.0}, rp, calib)
          .status()
          .code(),
      absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RidgeDistillRobot(d, features, robot, hyper, student, fit_data, {}, {}, rp, calib)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(Folds, EveryRunTestedOnce) {
  const auto folds = MakeFolds(103, 10, 4);
  std::vector<int> seen(103, 0);
  for (const auto& f : folds) {
    EXPECT_GE(f.size(), 10u);
    EXPECT_LE(f.size(), 11u);
    for (int r : f) ++seen[static_cast<size_t>(r)];
  }
  for (int s : seen) EXPECT_EQ(s, 1);
  EXPECT_EQ(TrainingRuns(folds, 2).size(), 103 - folds[2].size());
  EXPECT_NE(MakeFolds(103, 10, 5)[0], folds[0]);
  const auto sample = SampleRobotsPerType(FocalPlane::SdssV487(), 3, 1);
  EXPECT_EQ(sample.size(), 12u);
}

// Three runs, hand-computed: with K = 1 the nearest run's outcome decides.
TEST(Knn, HandComputedSmallCase) {
  const FocalPlane plane = *FocalPlane::Hexagonal(1);  // one robot: its neighbourhood is itself
  DatasetHeader h;
  h.layout = "hex-1";
  h.bases = {{0, 0}};
  std::vector<RunRecord> runs;
  auto run = [&](double x, int conv) {
    RunRecord r;
    r.targets = {{x, 10.0}};
    r.parity = {Parity::kClockwise};
    r.converged = {static_cast<std::uint8_t>(conv)};
    runs.push_back(r);
  };
  run(0.0, 1);
  run(1.0, 1);
  run(10.0, 0);
  run(0.4, 1);  // query: nearest is run 0 (converged)
  run(9.0, 0);  // query: nearest is run 2
  const Dataset d = *Dataset::FromRuns(h, runs);
  const KnnBaseline k1(plane, KnnParams{1, 36.0, 0.5});
  auto p = k1.Predict(d, {0, 1, 2}, d, {3, 4}, {0});
  EXPECT_DOUBLE_EQ(p[0][0], 1.0);
  EXPECT_DOUBLE_EQ(p[1][0], 0.0);
  // K = 3: conv 2, nonconv 1, w = 2/1: p = 2 / (2 + 2 * 1) = 0.5.
  const KnnBaseline k3(plane, KnnParams{3, 36.0, 0.5});
  EXPECT_DOUBLE_EQ(k3.Predict(d, {0, 1, 2}, d, {3}, {0})[0][0], 0.5);
  // Neighbourhoods: robots within 36 mm.
  const KnnBaseline big(FocalPlane::SdssV487());
  EXPECT_EQ(big.Neighbourhood(0).size(), 7u);
}

}  // namespace
}  // namespace astroconv
