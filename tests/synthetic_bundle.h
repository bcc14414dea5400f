// A small bundle trained in memory (libsvm) on a synthetic dataset: the evaluator's and the
// planner's tests.
#ifndef ASTROCONV_TESTS_SYNTHETIC_BUNDLE_H_
#define ASTROCONV_TESTS_SYNTHETIC_BUNDLE_H_

#include <cmath>
#include <memory>
#include <vector>

#include "core/base/random.h"
#include "core/eval/fast_evaluator.h"
#include "core/learn/bundle_builder.h"
#include "core/learn/bundle_score.h"
#include "core/learn/trainer.h"
#include "core/model/model_bundle.h"
#include "core/model/pooled_rows.h"
#include "tests/synthetic_dataset.h"

namespace astroconv {

// A stacked set's MLP for the all-robot pooled rows of `scenario`: 16 hidden units, weights drawn
// from a fixed seed, so that its logits vary over a few units with the rows.
inline std::shared_ptr<const StackedMlp> SyntheticStackedMlp(Scenario scenario) {
  auto stack = std::make_shared<StackedMlp>();
  const int dim = PooledNeighbourhoods::RowDimension(scenario == Scenario::kGeneralized,
                                                     FeatureSet::kApproach, PoolScope::kAll);
  stack->mlp.sizes = {dim, 16, 1};
  Rng rng(41);
  for (size_t k = 0; k < Mlp::ParamCount(stack->mlp.sizes); ++k)
    stack->mlp.params.push_back(static_cast<float>(rng.Uniform() - 0.5));
  stack->pool_checksum = "synthetic";
  return stack;
}

// Models of every robot of `plane` on `runs` random runs whose labels follow a noisy,
// non-linear rule of the robot's and a neighbour's targets (and parity).
inline std::shared_ptr<const ModelBundle> TrainSyntheticBundle(const FocalPlane& plane,
                                                               Scenario scenario, FeatureSet set,
                                                               bool same_runs = true,
                                                               int runs = 300,
                                                               double clip_mm = 1.0) {
  const int kRobots = plane.robot_count();
  const Dataset data = SyntheticDataset(
      plane, runs, scenario,
      [&](const Assignment& a, int i) {
        const Vec2 t = a.targets[static_cast<size_t>(i)], b = plane.robot(i).base;
        // A noisy, non-linear rule of the robot's and a neighbour's targets.
        const Vec2 n = a.targets[static_cast<size_t>((i + 1) % kRobots)];
        return std::sin(0.3 * (t.x - b.x)) + 0.02 * n.y +
                   (a.parity[static_cast<size_t>(i)] == Parity::kClockwise ? 0.3 : 0.0) >
               0.1 * std::cos(static_cast<double>(i) * t.y);
      },
      11);
  FeatureOptions options;
  options.set = set;
  options.clearance_clip_mm = clip_mm;
  if (IsStacked(set)) options.stack = SyntheticStackedMlp(scenario);
  const FeatureBuilder features(plane, scenario == Scenario::kGeneralized, ParityEncoding{},
                                options);
  std::vector<RobotModel> models;
  for (int i = 0; i < kRobots; ++i) {
    std::vector<int> train, calib;
    for (int r = 0; r < runs; ++r) (r % 6 == (same_runs ? 0 : i % 6) ? calib : train).push_back(r);
    models.push_back(*TrainRobot(data, features, i, Hyper{0.8, 1.2, 0}, train, calib));
  }
  BundleInfo info;
  info.layout = plane.name();
  info.scenario = scenario;
  info.features = options;
  info.hyper = HyperTable({{6, {0.8, 1.2, 0}}});
  return std::make_shared<const ModelBundle>(*BuildBundle(info, data, std::move(models)));
}

// A student of `teacher` (TrainSyntheticBundle's) distilled on `runs` runs of another seed: each
// model an epsilon-SVR (C `c`, tube `epsilon`) of the teacher's served decision values, with the
// teacher's feature options.
inline std::shared_ptr<const ModelBundle> DistilSyntheticBundle(const ModelBundle& teacher,
                                                                const FocalPlane& plane, int runs,
                                                                double c, double epsilon) {
  const Scenario scenario = teacher.info().scenario;
  const Dataset data = SyntheticDataset(
      plane, runs, scenario,
      [](const Assignment& a, int i) { return a.targets[static_cast<size_t>(i)].x > 0; }, 12);
  const FeatureBuilder features(plane, scenario == Scenario::kGeneralized, ParityEncoding{},
                                teacher.info().features);
  auto evaluator = FastEvaluator::Create(std::make_shared<const ModelBundle>(teacher));
  std::vector<int> train, calib;
  for (int r = 0; r < runs; ++r) (r % 5 == 0 ? calib : train).push_back(r);
  const std::vector<double> values = BundleDecisions(**evaluator, data, train);
  DistillParams dp;
  dp.c = c;
  dp.epsilon = epsilon;
  std::vector<RobotModel> models;
  for (int i = 0; i < plane.robot_count(); ++i) {
    models.push_back(*DistillRobot(data, features, i, Hyper{0.8, 1.2, 0}, train,
                                   RobotColumn(values, plane.robot_count(), i), dp, calib));
  }
  BundleInfo info = teacher.info();
  return std::make_shared<const ModelBundle>(*BuildBundle(info, data, std::move(models)));
}

}  // namespace astroconv

#endif  // ASTROCONV_TESTS_SYNTHETIC_BUNDLE_H_
