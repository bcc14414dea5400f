// core/learn/evaluation.h: the evaluation `astroconv evaluate` reports, computed from its parts.
#include "core/learn/evaluation.h"

#include <atomic>
#include <cmath>
#include <mutex>
#include <set>
#include <thread>

#include "core/eval/fast_evaluator.h"
#include "core/learn/bundle_builder.h"
#include "core/learn/bundle_score.h"
#include "core/learn/cross_validation.h"
#include "core/learn/knn.h"
#include "core/learn/trainer.h"
#include "core/learn/tuning.h"
#include "gtest/gtest.h"
#include "tests/synthetic_dataset.h"

namespace astroconv {
namespace {

class EvaluationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    plane_ = *FocalPlane::Hexagonal(19);
    data_ = std::make_unique<Dataset>(
        SyntheticDataset(plane_, 90, Scenario::kConstrained, [&](const Assignment& a, int i) {
          return a.targets[static_cast<size_t>(i)].y > plane_.robot(i).base.y - 3.0;
        }));
    features_ = std::make_unique<FeatureBuilder>(plane_, false);
    hyper_ = HyperTable(
        {{3, {0.8, 1.2, 0}}, {4, {0.8, 1.2, 0}}, {5, {0.8, 1.2, 0}}, {6, {0.8, 1.2, 0}}});
    options_.folds = 3;
    options_.seed = 5;
    options_.robots = {0, 4, 7, 18};
    options_.knn_k = 9;
  }

  FocalPlane plane_ = FocalPlane::SdssV487();
  std::unique_ptr<Dataset> data_;
  std::unique_ptr<FeatureBuilder> features_;
  HyperTable hyper_;
  EvaluationOptions options_;
};

bool SameMetrics(const Metrics& a, const Metrics& b) {
  for (double Metrics::*f : {&Metrics::tpr, &Metrics::tnr, &Metrics::ba, &Metrics::precision,
                             &Metrics::f1, &Metrics::auc}) {
    if (!(a.*f == b.*f) && !(std::isnan(a.*f) && std::isnan(b.*f))) return false;
  }
  return true;
}

// Every figure is the mean of the folds' own (SvmFold, KnnFold), per robot, per type and over
// the robots; the pooled scores hold every held-out run of every robot once.
TEST_F(EvaluationTest, FiguresAreTheFoldsMeans) {
  const auto e = Evaluate(*data_, plane_, *features_, hyper_, options_);
  ASSERT_TRUE(e.ok()) << e.status();
  ASSERT_EQ(e->robots.size(), options_.robots.size());
  EXPECT_EQ(e->folds, 3);
  const auto folds = MakeFolds(data_->runs(), 3, 5);
  const KnnBaseline knn(plane_, KnnParams{9, 36.0, 0.5});
  std::vector<Metrics> svm_means;
  for (size_t r = 0; r < options_.robots.size(); ++r) {
    const int robot = options_.robots[r];
    std::vector<Metrics> svm, kn;
    for (size_t f = 0; f < folds.size(); ++f) {
      svm.push_back(
          SvmFold(*data_, *features_, robot, hyper_.For(plane_.NeighbourhoodType(robot)), folds, f)
              ->metrics);
      kn.push_back(KnnFold(knn, *data_, {robot}, folds, f)[0].metrics);
    }
    EXPECT_EQ(e->robots[r].robot, robot);
    EXPECT_EQ(e->robots[r].nt, plane_.NeighbourhoodType(robot));
    EXPECT_TRUE(SameMetrics(e->robots[r].svm, MeanMetrics(svm))) << robot;
    EXPECT_TRUE(SameMetrics(e->robots[r].knn, MeanMetrics(kn))) << robot;
    svm_means.push_back(MeanMetrics(svm));
  }
  EXPECT_TRUE(SameMetrics(e->svm_swarm, MeanMetrics(svm_means)));
  int typed = 0;
  for (const auto& [nt, t] : e->per_type) typed += t.robots;
  EXPECT_EQ(typed, 4);
  EXPECT_EQ(e->svm_pooled.scores.size(), 4u * static_cast<size_t>(data_->runs()));
  EXPECT_EQ(e->knn_pooled.labels.size(), 4u * static_cast<size_t>(data_->runs()));
  // The swarm rate: every run in exactly one of the three parts, rates in [0, 1].
  ASSERT_TRUE(e->rate.has_value());
  EXPECT_EQ(e->rate->train_runs + e->rate->calibration_runs + e->rate->test_runs, data_->runs());
  EXPECT_EQ(e->rate->predicted.size(), static_cast<size_t>(e->rate->test_runs));
  for (double p : e->rate->predicted) {
    EXPECT_GE(p, 0.0);
    EXPECT_LE(p, 1.0);
  }
}

// A runner that spreads the tasks over threads (as the CLI's) gives the same figures.
TEST_F(EvaluationTest, ThreadsDoNotChangeTheFigures) {
  const ParallelRunner threaded = [](std::string_view, int count,
                                     const std::function<absl::Status(int)>& task) {
    std::atomic<int> next{0};
    std::vector<std::thread> pool;
    for (int t = 0; t < 3; ++t) {
      pool.emplace_back([&] {
        for (int k = next++; k < count; k = next++) EXPECT_TRUE(task(k).ok());
      });
    }
    for (auto& t : pool) t.join();
    return absl::OkStatus();
  };
  const auto a = Evaluate(*data_, plane_, *features_, hyper_, options_);
  const auto b = Evaluate(*data_, plane_, *features_, hyper_, options_, threaded);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(SameMetrics(a->svm_swarm, b->svm_swarm));
  EXPECT_TRUE(SameMetrics(a->knn_swarm, b->knn_swarm));
  EXPECT_EQ(a->svm_pooled.scores, b->svm_pooled.scores);
  EXPECT_EQ(a->rate->predicted, b->rate->predicted);
}

TEST_F(EvaluationTest, BadOptionsAndFailuresAreReported) {
  EvaluationOptions o = options_;
  o.folds = 1000;
  EXPECT_EQ(Evaluate(*data_, plane_, *features_, hyper_, o).status().code(),
            absl::StatusCode::kInvalidArgument);
  o = options_;
  o.robots = {19};
  const auto out = Evaluate(*data_, plane_, *features_, hyper_, o);
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(out.status().message().find("robot 19"), std::string_view::npos);
  o.robots = {};
  EXPECT_EQ(Evaluate(*data_, plane_, *features_, hyper_, o).status().code(),
            absl::StatusCode::kInvalidArgument);
  // The runner's failure is the evaluation's.
  const ParallelRunner failing = [](std::string_view, int,
                                    const std::function<absl::Status(int)>&) {
    return absl::CancelledError("stopped");
  };
  EXPECT_EQ(Evaluate(*data_, plane_, *features_, hyper_, options_, failing).status().code(),
            absl::StatusCode::kCancelled);
  // Without the swarm rate there is none.
  o = options_;
  o.swarm_rate = false;
  EXPECT_FALSE(Evaluate(*data_, plane_, *features_, hyper_, o)->rate.has_value());
}

// The paper's picks: the best BA among the points with TPR >= the bound; the highest TPR when
// none reaches it.
TEST(Tuning, PicksTheBestBalancedAccuracyAboveTheTprBound) {
  auto point = [](double omega, double tpr, double ba) {
    GridPoint g;
    g.omega1 = omega;
    g.sigma = 1.0;
    g.metrics = Metrics{tpr, 0, ba, 0, 0, 0};
    return g;
  };
  const std::vector<GridPoint> grid = {point(0.2, 0.70, 0.74), point(0.4, 0.76, 0.70),
                                       point(0.6, 0.81, 0.72), point(0.8, 0.90, 0.60)};
  bool met = false;
  EXPECT_EQ(PickGridPoint(grid, 0.75, met).omega1, 0.6);
  EXPECT_TRUE(met);
  EXPECT_EQ(PickGridPoint(grid, 0.95, met).omega1, 0.8);  // none reaches 95 %: the highest TPR
  EXPECT_FALSE(met);
}

TEST_F(EvaluationTest, TuneCoversTheGridAndPicksByTheRules) {
  TuningOptions o;
  o.folds = 3;
  o.seed = 2;
  o.robots = options_.robots;
  o.omegas = {0.4, 0.8};
  o.sigmas = {0.9, 1.5, 2.0};
  o.knn_ks = {5, 21};
  const auto t = Tune(*data_, plane_, *features_, o);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->folds, 3);
  std::set<int> types;
  for (int r : o.robots) types.insert(plane_.NeighbourhoodType(r));
  ASSERT_EQ(t->per_type.size(), types.size());
  const HyperTable case1 = t->Case1();
  for (const auto& [nt, tt] : t->per_type) {
    ASSERT_EQ(tt.grid.size(), 6u);
    EXPECT_EQ(tt.grid[1].omega1, 0.4);  // omegas-major
    EXPECT_EQ(tt.grid[1].sigma, 1.5);
    bool met = false;
    const GridPoint& p1 = PickGridPoint(tt.grid, 0.75, met);
    EXPECT_EQ(tt.case1.omega1, p1.omega1);
    EXPECT_EQ(tt.case1.sigma, p1.sigma);
    EXPECT_EQ(tt.case1_met, met);
    EXPECT_EQ(case1.For(nt).omega1, tt.case1.omega1);
    EXPECT_EQ(case1.For(nt).knn_k, t->knn_k);
  }
  ASSERT_EQ(t->knn_ba.size(), 2u);
  EXPECT_EQ(t->knn_k, o.knn_ks[t->knn_best]);
  EXPECT_GE(t->knn_best_ba, t->knn_ba[1 - t->knn_best]);
  o.sigmas.clear();
  EXPECT_EQ(Tune(*data_, plane_, *features_, o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace astroconv

namespace astroconv {
namespace {

// core/learn/bundle_score.h: the served model's predictions on held-out runs, by hand.
TEST(BundleScore, RatesAndRobotFiguresAreTheEvaluatorsOnTheHeldOutRuns) {
  const FocalPlane plane = *FocalPlane::Hexagonal(19);
  auto rule = [&](const Assignment& a, int i) {
    return a.targets[static_cast<size_t>(i)].x > plane.robot(i).base.x - 2.0;
  };
  const Dataset train = SyntheticDataset(plane, 120, Scenario::kConstrained, rule, 3);
  const Dataset heldout = SyntheticDataset(plane, 40, Scenario::kConstrained, rule, 4);
  const FeatureBuilder features(plane, false);
  std::vector<int> tr, cal;
  for (int r = 0; r < 120; ++r) (r % 6 == 0 ? cal : tr).push_back(r);
  std::vector<RobotModel> models;
  for (int i = 0; i < 19; ++i)
    models.push_back(*TrainRobot(train, features, i, Hyper{0.8, 1.2, 0}, tr, cal));
  BundleInfo info;
  info.layout = plane.name();
  info.hyper = HyperTable({{6, {0.8, 1.2, 0}}});
  auto bundle = std::make_shared<const ModelBundle>(*BuildBundle(info, train, std::move(models)));
  auto evaluator = FastEvaluator::Create(bundle);
  ASSERT_TRUE(evaluator.ok()) << evaluator.status();
  auto s = ScoreBundle(**evaluator, heldout, 8);
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->runs, 40);
  auto ws = (*evaluator)->NewWorkspace(1);
  std::vector<double> f(19);
  Confusion c3;
  for (int run = 0; run < 40; ++run) {
    const RunRecord r = heldout.Run(run);
    (*evaluator)->Evaluate(r.targets.data(), r.parity.data(), 1, *ws, f.data());
    double p = 0.0, sim = 0.0;
    for (int i = 0; i < 19; ++i) {
      p += (*evaluator)->Probability(i, f[static_cast<size_t>(i)]);
      sim += heldout.converged(run, i);
    }
    EXPECT_NEAR(s->predicted[static_cast<size_t>(run)], p / 19, 1e-12);
    EXPECT_EQ(s->simulated[static_cast<size_t>(run)], sim / 19);
    c3.Add(f[3] > 0.0, heldout.converged(run, 3));
  }
  double mean = 0.0;
  for (double v : s->simulated) mean += v / 40;
  const SwarmRateAgreement want = AgreeSwarmRates(s->predicted, s->simulated, mean, 8);
  EXPECT_EQ(s->rate.r, want.r);
  EXPECT_EQ(s->rate.mae_constant_pp, want.mae_constant_pp);
  EXPECT_EQ(s->rate.groups, 5);
  // The rule is learnable: the models beat a coin on held-out runs.
  EXPECT_GT(s->robots.ba, 0.7);
  EXPECT_LE(s->robots.ba, 1.0);

  const Dataset other = SyntheticDataset(plane, 5, Scenario::kGeneralized, rule, 5);
  EXPECT_EQ(ScoreBundle(**evaluator, other).status().code(), absl::StatusCode::kInvalidArgument);
  const Dataset small = SyntheticDataset(
      *FocalPlane::Hexagonal(7), 5, Scenario::kConstrained,
      [](const Assignment&, int) { return true; }, 6);
  EXPECT_NE(ScoreBundle(**evaluator, small).status().message().find("have 7 robots"),
            std::string::npos);
}

}  // namespace
}  // namespace astroconv
