// Datasets built in memory for the learning and serving tests.
#ifndef ASTROCONV_TESTS_SYNTHETIC_DATASET_H_
#define ASTROCONV_TESTS_SYNTHETIC_DATASET_H_

#include <cstdint>
#include <utility>
#include <vector>

#include "core/base/random.h"
#include "core/data/dataset.h"
#include "core/plane/focal_plane.h"
#include "core/sim/target_sampler.h"

namespace astroconv {

// A dataset built in memory on a small layout: targets random in each annulus, and a
// converged flag given by `rule(run targets, robot)`.
template <typename Rule>
Dataset SyntheticDataset(const FocalPlane& plane, int runs, Scenario scenario, Rule rule,
                         std::uint64_t seed = 1) {
  DatasetHeader h;
  h.layout = plane.name();
  h.scenario = scenario;
  for (const auto& r : plane.robots()) h.bases.push_back(r.base);
  SamplerOptions so;
  so.scenario = scenario;
  so.decollide = false;
  const TargetSampler sampler(plane, ArmLengths{}, CollisionModel{}, PoseGrid{}, so);
  std::vector<RunRecord> records;
  for (int k = 0; k < runs; ++k) {
    Rng rng(RunSeed(seed, static_cast<std::uint64_t>(k)));
    const Assignment a = *sampler.Sample(rng);
    RunRecord r;
    r.targets = a.targets;
    r.parity = a.parity;
    for (int i = 0; i < plane.robot_count(); ++i) r.converged.push_back(rule(a, i) ? 1 : 0);
    records.push_back(std::move(r));
  }
  return *Dataset::FromRuns(h, std::move(records));
}

}  // namespace astroconv

#endif  // ASTROCONV_TESTS_SYNTHETIC_DATASET_H_
