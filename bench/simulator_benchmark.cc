// Benchmarks of the simulator's pieces: the collision check, the sampler, simulation steps
// and whole runs. Run: build/bin/simulator_benchmark (docs/BENCHMARKS.md has the figures).
#include <benchmark/benchmark.h>

#include "core/base/random.h"
#include "core/plane/collision.h"
#include "core/sim/simulator.h"
#include "core/sim/target_sampler.h"

namespace astroconv {
namespace {

void BM_SegmentDistance(benchmark::State& state) {
  Rng rng(1);
  std::vector<Segment> segs(1024);
  for (auto& s : segs) {
    s = {{rng.Uniform(-10, 10), rng.Uniform(-10, 10)},
         {rng.Uniform(-10, 10), rng.Uniform(-10, 10)}};
  }
  size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(SegmentDistanceSq(segs[k & 1023], segs[(k + 1) & 1023]));
    ++k;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SegmentDistance);

// The collision check of two robots' beta capsules from their poses (kinematics included).
void BM_RobotCollisionCheck(benchmark::State& state) {
  const ArmLengths arms;
  const CollisionModel model;
  Rng rng(2);
  std::vector<Pose> poses(1024);
  for (auto& p : poses) p = {rng.Uniform(0, 360), rng.Uniform(0, 180)};
  size_t k = 0;
  for (auto _ : state) {
    const Segment a = BetaArm(arms, {0, 0}, poses[k & 1023]);
    const Segment b = BetaArm(arms, {22.4, 0}, poses[(k + 7) & 1023]);
    benchmark::DoNotOptimize(model.RobotsCollide(a, b));
    ++k;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RobotCollisionCheck);

void BM_SampleAssignment(benchmark::State& state) {
  const FocalPlane plane = FocalPlane::SdssV487();
  const TargetSampler sampler(plane, ArmLengths{}, CollisionModel{}, PoseGrid{}, SamplerOptions{});
  std::uint64_t run = 0;
  for (auto _ : state) {
    Rng rng(RunSeed(1, run++));
    benchmark::DoNotOptimize(sampler.Sample(rng));
  }
}
BENCHMARK(BM_SampleAssignment)->Unit(benchmark::kMillisecond);

// The first N steps of a 487-robot run, per step: early steps (everyone travelling) are cheap,
// the middle (crowds near their targets) is the expensive part.
void BM_SimulationSteps(benchmark::State& state) {
  const FocalPlane plane = FocalPlane::SdssV487();
  SimulatorParams params;
  params.max_steps = static_cast<int>(state.range(0));
  auto sim = Simulator::Create(plane, params);
  const TargetSampler sampler(plane, params.arms, params.collision, sim->grid(), SamplerOptions{});
  Rng rng(RunSeed(1, 0));
  const Assignment a = *sampler.Sample(rng);
  long steps = 0;
  for (auto _ : state) {
    auto r = sim->Run(a);
    steps += r->steps;
  }
  state.SetItemsProcessed(steps);
  state.counters["us_per_step"] = benchmark::Counter(
      static_cast<double>(steps) * 1e-6, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SimulationSteps)->Arg(500)->Arg(1000)->Arg(2000)->Unit(benchmark::kMillisecond);

// Whole runs to deadlock, over several assignments (the dataset workload, one thread).
void BM_SimulationRun(benchmark::State& state) {
  const int robots = static_cast<int>(state.range(0));
  auto plane = robots == 487 ? FocalPlane::SdssV487() : *FocalPlane::Hexagonal(robots);
  auto sim = Simulator::Create(plane, SimulatorParams{});
  const TargetSampler sampler(plane, ArmLengths{}, CollisionModel{}, sim->grid(), SamplerOptions{});
  std::uint64_t run = 0;
  long moves = 0, candidates = 0, checks = 0, steps = 0;
  for (auto _ : state) {
    Rng rng(RunSeed(1, run++));
    const Assignment a = *sampler.Sample(rng);
    auto r = sim->Run(a);
    moves += r->moves;
    candidates += r->candidates;
    checks += r->distance_checks;
    steps += r->steps;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["steps"] = static_cast<double>(steps) / n;
  state.counters["moves"] = static_cast<double>(moves) / n;
  state.counters["candidates"] = static_cast<double>(candidates) / n;
  state.counters["distance_checks"] = static_cast<double>(checks) / n;
}
BENCHMARK(BM_SimulationRun)->Arg(487)->Unit(benchmark::kMillisecond)->Iterations(20);
BENCHMARK(BM_SimulationRun)->Arg(20000)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace astroconv

BENCHMARK_MAIN();
