// The serving evaluator against libsvm's svm_predict over the same models, in the same run.
//   ASTROCONV_BENCH_BUNDLE=path/to.bundle build/bin/evaluator_benchmark
// (default: models/default.bundle). docs/BENCHMARKS.md has the figures and the floor.
#include <benchmark/benchmark.h>
#include <libsvm/svm.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/base/random.h"
#include "core/eval/fast_evaluator.h"
#include "core/learn/mlp.h"
#include "core/learn/pooled_teacher.h"
#include "core/model/features.h"
#include "core/model/mlp.h"
#include "core/model/model_bundle.h"
#include "core/sim/target_sampler.h"

namespace astroconv {
namespace {

// A libsvm model built in memory from a bundle's model (what svm_load_model would give for
// `astroconv bundle export-libsvm`, without the text round trip).
struct LibsvmModel {
  svm_model model{};
  std::vector<svm_node> nodes;
  std::vector<svm_node*> sv;
  std::vector<double> coef;
  double* coef_row = nullptr;
  double rho = 0.0;
  int labels[2] = {1, -1};
  int counts[2] = {0, 0};

  LibsvmModel(const ModelBundle& bundle, int robot) {
    const RobotModel& m = bundle.model(robot);
    const std::vector<double> features = bundle.SupportVectorFeatures(robot);
    const size_t d = static_cast<size_t>(m.svm.dimension), n = m.svm.coef.size();
    nodes.resize(n * (d + 1));
    for (size_t k = 0; k < n; ++k) {
      for (size_t j = 0; j < d; ++j)
        nodes[k * (d + 1) + j] = {static_cast<int>(j + 1), features[k * d + j]};
      nodes[k * (d + 1) + d] = {-1, 0.0};
    }
    // libsvm keeps the first label's support vectors first.
    for (int pass = 0; pass < 2; ++pass) {
      for (size_t k = 0; k < n; ++k) {
        if ((m.svm.coef[k] > 0) != (pass == 0)) continue;
        sv.push_back(&nodes[k * (d + 1)]);
        coef.push_back(m.svm.coef[k]);
        ++counts[pass];
      }
    }
    coef_row = coef.data();
    rho = m.svm.rho;
    model.param.svm_type = C_SVC;
    model.param.kernel_type = RBF;
    model.param.gamma = m.svm.gamma;
    model.nr_class = 2;
    model.l = static_cast<int>(n);
    model.SV = sv.data();
    model.sv_coef = &coef_row;
    model.rho = &rho;
    model.label = labels;
    model.nSV = counts;
    model.free_sv = 0;
  }
};

struct Fixture {
  std::shared_ptr<const ModelBundle> bundle;
  std::unique_ptr<FastEvaluator> evaluator;   // one core per query
  std::unique_ptr<FastEvaluator> evaluator2;  // two cores per query
  std::vector<std::unique_ptr<LibsvmModel>> libsvm;
  std::vector<Assignment> queries;
  std::unique_ptr<FocalPlane> plane;
  std::unique_ptr<TargetSampler> sampler;

  static Fixture& Get() {
    static Fixture* f = [] {
      auto* x = new Fixture();
      const char* env = std::getenv("ASTROCONV_BENCH_BUNDLE");
      const std::string path = env ? env : "models/default.bundle";
      auto b = ModelBundle::Load(path);
      if (!b.ok()) {
        std::fprintf(stderr, "evaluator_benchmark: %s\n",
                     std::string(b.status().message()).c_str());
        std::exit(2);
      }
      x->bundle = std::make_shared<const ModelBundle>(*std::move(b));
      // ASTROCONV_EVALUATOR_ISA=avx2|portable: a lesser inner loop than the CPU's best.
      FastEvaluator::Options options;
      if (const char* isa = std::getenv("ASTROCONV_EVALUATOR_ISA"); isa != nullptr) {
        auto parsed = ParseEvaluatorIsa(isa);
        if (!parsed.ok()) {
          std::fprintf(stderr, "evaluator_benchmark: %s\n",
                       std::string(parsed.status().message()).c_str());
          std::exit(2);
        }
        options.isa = *parsed;
      }
      // ASTROCONV_EVALUATOR_PREFETCH=on|off: fetch the next block ahead or not, instead of what
      // Create measures (the two-thread evaluator takes the one-thread one's choice, so that
      // their ratio compares threads only).
      if (const char* env_pf = std::getenv("ASTROCONV_EVALUATOR_PREFETCH"); env_pf != nullptr) {
        const std::string_view pf(env_pf);
        if (pf != "on" && pf != "off") {
          std::fprintf(stderr,
                       "evaluator_benchmark: ASTROCONV_EVALUATOR_PREFETCH must be on or off\n");
          std::exit(2);
        }
        options.prefetch = pf == "on";
      }
      auto e = FastEvaluator::Create(x->bundle, options);
      if (!e.ok()) {
        std::fprintf(stderr, "evaluator_benchmark: %s\n",
                     std::string(e.status().message()).c_str());
        std::exit(2);
      }
      x->evaluator = *std::move(e);
      options.threads = 2;
      options.prefetch = x->evaluator->prefetch();
      x->evaluator2 = *FastEvaluator::Create(x->bundle, options);
      x->plane = std::make_unique<FocalPlane>(
          *FocalPlane::FromBases(x->bundle->info().layout, x->bundle->bases()));
      SamplerOptions so;
      so.scenario = x->bundle->info().scenario;
      x->sampler = std::make_unique<TargetSampler>(*x->plane, ArmLengths{}, CollisionModel{},
                                                   PoseGrid{}, so);
      for (int q = 0; q < 64; ++q) x->queries.push_back(x->Query(q));
      std::fprintf(stderr,
                   "bundle %s: %d robots, %ld support vectors, %d stored runs; inner loop %s, "
                   "next block fetched ahead: %s\n",
                   path.c_str(), x->bundle->robots(), x->bundle->support_vectors(),
                   x->bundle->stored_runs(), x->evaluator->isa(),
                   x->evaluator->prefetch() ? "yes" : "no");
      return x;
    }();
    return *f;
  }

  // Query q, the same assignment in every run (the benchmark loops over the first 64).
  Assignment Query(int q) const {
    if (q < static_cast<int>(queries.size())) return queries[static_cast<size_t>(q)];
    Rng rng(RunSeed(2024, static_cast<std::uint64_t>(q)));
    return *sampler->Sample(rng);
  }

  void BuildLibsvm() {
    if (!libsvm.empty()) return;
    for (int i = 0; i < bundle->robots(); ++i)
      libsvm.push_back(std::make_unique<LibsvmModel>(*bundle, i));
  }
};

// One 487-robot query: every robot's decision value.
void BM_FastEvaluatorQuery(benchmark::State& state) {
  Fixture& f = Fixture::Get();
  const int n = f.bundle->robots();
  const FastEvaluator* e = state.range(0) == 2 ? f.evaluator2.get() : f.evaluator.get();
  auto ws = e->NewWorkspace(1);
  std::vector<double> out(static_cast<size_t>(n));
  size_t q = 0;
  for (auto _ : state) {
    const Assignment& a = f.queries[q++ % f.queries.size()];
    e->Evaluate(a.targets.data(), a.parity.data(), 1, *ws, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["support_vectors"] = static_cast<double>(f.bundle->support_vectors());
}
BENCHMARK(BM_FastEvaluatorQuery)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0)
    ->UseRealTime();

// RankAssignments' inner loop: a batch of candidate assignments per pass over the data.
void BM_FastEvaluatorBatch(benchmark::State& state) {
  Fixture& f = Fixture::Get();
  const int n = f.bundle->robots();
  const int batch = static_cast<int>(state.range(0));
  const FastEvaluator* e = state.range(1) == 2 ? f.evaluator2.get() : f.evaluator.get();
  auto ws = e->NewWorkspace(batch);
  std::vector<Vec2> targets;
  std::vector<Parity> parity;
  for (int c = 0; c < batch; ++c) {
    const Assignment& a = f.queries[static_cast<size_t>(c) % f.queries.size()];
    targets.insert(targets.end(), a.targets.begin(), a.targets.end());
    parity.insert(parity.end(), a.parity.begin(), a.parity.end());
  }
  std::vector<double> out(static_cast<size_t>(n * batch));
  for (auto _ : state) {
    e->Evaluate(targets.data(), parity.data(), batch, *ws, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_FastEvaluatorBatch)
    ->ArgNames({"batch", "threads"})
    ->Args({16, 1})
    ->Args({16, 2})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0)
    ->UseRealTime();

// RankAssignments as a planner uses it: a base assignment and variants that each re-draw the
// targets of 4 robots (the planner reassigning a few fibres). Models whose neighbourhoods did not
// change are copied from the base (bit-identical), so a variant costs a fraction of a query.
void BM_FastEvaluatorPlannerVariants(benchmark::State& state) {
  Fixture& f = Fixture::Get();
  const int n = f.bundle->robots();
  const int batch = 16;
  const FastEvaluator* e = state.range(0) == 2 ? f.evaluator2.get() : f.evaluator.get();
  auto ws = e->NewWorkspace(batch);
  std::vector<Vec2> targets;
  std::vector<Parity> parity;
  Rng rng(12);
  const Assignment& base = f.queries[0];
  for (int c = 0; c < batch; ++c) {
    Assignment a = base;
    const Assignment& other = f.queries[1 + static_cast<size_t>(c) % (f.queries.size() - 1)];
    for (int k = 0; c > 0 && k < 4; ++k) {
      const size_t r = static_cast<size_t>(rng.Below(static_cast<std::uint64_t>(n)));
      a.targets[r] = other.targets[r];
      a.parity[r] = other.parity[r];
    }
    targets.insert(targets.end(), a.targets.begin(), a.targets.end());
    parity.insert(parity.end(), a.parity.begin(), a.parity.end());
  }
  std::vector<double> out(static_cast<size_t>(n * batch));
  for (auto _ : state) {
    e->Evaluate(targets.data(), parity.data(), batch, *ws, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_FastEvaluatorPlannerVariants)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0)
    ->UseRealTime();

// The optimizer's inner loop (core/plan/optimizer.cc): `batch` variants of a reference whose
// values are known, each moving one robot to another target (EvaluateVariants). A move's floor is
// the ~7 models around the moved robot, about 1/50 of BM_FastEvaluatorQuery's work.
void BM_FastEvaluatorMoves(benchmark::State& state) {
  Fixture& f = Fixture::Get();
  const int n = f.bundle->robots();
  const int batch = static_cast<int>(state.range(0));
  const FastEvaluator* e = f.evaluator.get();
  auto ws = e->NewWorkspace(batch + 1);
  const Assignment& base = f.queries[0];
  std::vector<double> known(static_cast<size_t>(n));
  e->Evaluate(base.targets.data(), base.parity.data(), 1, *ws, known.data());
  std::vector<Vec2> targets;
  std::vector<Parity> parity;
  Rng rng(13);
  for (int c = 0; c < batch; ++c) {
    Assignment a = base;
    const Assignment& other = f.queries[1 + static_cast<size_t>(c) % (f.queries.size() - 1)];
    const size_t r = static_cast<size_t>(rng.Below(static_cast<std::uint64_t>(n)));
    a.targets[r] = other.targets[r];
    a.parity[r] = other.parity[r];
    targets.insert(targets.end(), a.targets.begin(), a.targets.end());
    parity.insert(parity.end(), a.parity.begin(), a.parity.end());
  }
  std::vector<double> out(static_cast<size_t>(n * batch));
  for (auto _ : state) {
    e->EvaluateVariants(base.targets.data(), base.parity.data(), known.data(), targets.data(),
                        parity.data(), batch, *ws, out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_FastEvaluatorMoves)
    ->ArgName("batch")
    ->Arg(16)
    ->Arg(64)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0)
    ->UseRealTime();

// The approach features of one 487-robot query alone, one thread: every robot's free path and
// every neighbour pair's clipped closest approach (what an approach bundle's query computes
// before its kernels). Skipped for bundles without approach features.
void BM_ApproachPairFeatures(benchmark::State& state) {
  Fixture& f = Fixture::Get();
  const FeatureBuilder& fb = f.bundle->features();
  if (!HasApproachFeatures(fb.options().set)) {
    state.SkipWithError("the bundle has no approach features");
    return;
  }
  const int n = f.bundle->robots();
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < n; ++i) {
    for (int j : fb.Neighbourhood(i)) {
      if (j > i) pairs.emplace_back(i, j);
    }
  }
  std::vector<FeatureBuilder::FreePath> paths(static_cast<size_t>(n));
  size_t q = 0;
  double sum = 0.0;
  for (auto _ : state) {
    const Assignment& a = f.queries[q++ % f.queries.size()];
    for (int i = 0; i < n; ++i) {
      const size_t ii = static_cast<size_t>(i);
      fb.ApproachPathInto(i, a.targets[ii], a.parity[ii], paths[ii]);
    }
    for (auto [i, j] : pairs)
      sum += fb.ClippedApproach(paths[static_cast<size_t>(i)], paths[static_cast<size_t>(j)]);
  }
  benchmark::DoNotOptimize(sum);
  state.counters["pairs"] = static_cast<double>(pairs.size());
}
BENCHMARK(BM_ApproachPairFeatures)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// What serving the pooled MLP teacher instead of the per-robot SVMs would cost (issue 14's
// trade-off; docs/LEARNING.md "The pooled MLP"): one 487-robot query's pooled rows (every free
// path, every pair's approach, as the approach bundle computes them) and the MLP's logits, one
// thread. ASTROCONV_BENCH_POOL=P takes an all-robot MLP pool; without it an MLP of the default
// widths (128, 128, 64) with random weights on the bundle's plane and approach features (the
// time of its dense products does not depend on the weights). range(0): 0 the whole query, 1 the
// rows alone, 2 the logits alone; range(1): the forward pass's loops (MlpKernel: 0 portable, 1
// AVX2, 2 AVX-512; -1 the best this CPU has), the same bits each (core/model/mlp.h).
void BM_PooledMlpQuery(benchmark::State& state) {
  Fixture& f = Fixture::Get();
  static const auto* setup = [&f]() -> std::pair<FeatureBuilder, Mlp>* {
    const char* env = std::getenv("ASTROCONV_BENCH_POOL");
    if (env != nullptr) {
      auto t = LoadPooledTeacher(env);
      if (!t.ok() || t->model != PooledModel::kMlp || t->scope != PoolScope::kAll) return nullptr;
      return new std::pair<FeatureBuilder, Mlp>(
          PooledFeatureBuilder(*t, *f.plane, f.bundle->features().options()), t->mlp);
    }
    const FeatureBuilder& fb = f.bundle->features();
    if (!HasApproachFeatures(fb.options().set)) return nullptr;
    Mlp mlp;
    mlp.sizes = {
        PooledNeighbourhoods::RowDimension(fb.with_parity(), fb.options().set, PoolScope::kAll),
        128, 128, 64, 1};
    Rng rng(5);
    mlp.params.resize(Mlp::ParamCount(mlp.sizes));
    for (float& v : mlp.params) v = static_cast<float>(rng.Uniform() - 0.5) * 0.2F;
    return new std::pair<FeatureBuilder, Mlp>(fb, mlp);
  }();
  if (setup == nullptr) {
    state.SkipWithError(
        "needs an approach bundle, or ASTROCONV_BENCH_POOL naming an all-robot MLP pool");
    return;
  }
  const MlpKernel kernel =
      state.range(1) < 0 ? BestMlpKernel() : static_cast<MlpKernel>(state.range(1));
  if (!MlpKernelAvailable(kernel)) {
    state.SkipWithError("this build or CPU lacks the kernel");
    return;
  }
  const PooledNeighbourhoods pool(*f.plane, setup->first, PoolScope::kAll);
  const size_t m = pool.robots().size(), d = static_cast<size_t>(pool.dimension());
  std::vector<double> rows(m * d);
  std::vector<float> frows(m * d);
  std::vector<float> logits(m);
  const Assignment& first = f.queries[0];
  pool.RunRows(first.targets.data(), first.parity.data(), rows.data());
  std::copy(rows.begin(), rows.end(), frows.begin());
  size_t q = 0;
  for (auto _ : state) {
    const Assignment& a = f.queries[q++ % f.queries.size()];
    if (state.range(0) != 2) {
      pool.RunRows(a.targets.data(), a.parity.data(), rows.data());
      std::copy(rows.begin(), rows.end(), frows.begin());
    }
    if (state.range(0) != 1) setup->second.Logits(kernel, frows.data(), m, logits.data());
    benchmark::DoNotOptimize(logits.data());
    benchmark::DoNotOptimize(frows.data());
  }
  state.counters["robots"] = static_cast<double>(m);
  state.counters["parameters"] = static_cast<double>(setup->second.params.size());
  state.SetLabel(MlpKernelName(kernel));
}
BENCHMARK(BM_PooledMlpQuery)
    ->ArgNames({"part", "kernel"})
    ->Args({0, -1})
    ->Args({1, -1})
    ->Args({2, -1})
    ->Args({2, 0})
    ->Args({2, 1})
    ->Args({2, 2})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

// The baseline: libsvm's svm_predict_values on each robot's model, features built per robot.
double LibsvmQuery(Fixture& f, const Assignment& a, std::vector<double>& values) {
  const FeatureBuilder& fb = f.bundle->features();
  double x[256];
  svm_node nodes[257];
  double sum = 0.0;
  for (int i = 0; i < f.bundle->robots(); ++i) {
    const RobotModel& m = f.bundle->model(i);
    const size_t d = static_cast<size_t>(m.svm.dimension);
    fb.Raw(i, a.targets.data(), a.parity.data(), x);
    fb.Scale(i, m.scaling, x);
    for (size_t j = 0; j < d; ++j) nodes[j] = {static_cast<int>(j + 1), x[j]};
    nodes[d] = {-1, 0.0};
    double value = -m.svm.rho;
    if (!m.svm.sv_rows.empty())
      svm_predict_values(&f.libsvm[static_cast<size_t>(i)]->model, nodes, &value);
    values[static_cast<size_t>(i)] = value;
    sum += value;
  }
  return sum;
}

void BM_LibsvmQuery(benchmark::State& state) {
  Fixture& f = Fixture::Get();
  f.BuildLibsvm();
  const int n = f.bundle->robots();
  std::vector<double> reference(static_cast<size_t>(n)), fast(static_cast<size_t>(n));
  // Exactness on the real models first: the largest |fast - libsvm| / max(1, |libsvm|) over
  // ASTROCONV_BENCH_EXACT_QUERIES queries (default 16; ~0.1 s each for libsvm).
  auto ws = f.evaluator->NewWorkspace(1);
  double worst = 0.0;
  int disagreements = 0;
  const char* env = std::getenv("ASTROCONV_BENCH_EXACT_QUERIES");
  const int exact_queries = env != nullptr ? std::max(1, std::atoi(env)) : 16;
  for (int q = 0; q < exact_queries; ++q) {
    const Assignment a = f.Query(q);
    LibsvmQuery(f, a, reference);
    f.evaluator->Evaluate(a.targets.data(), a.parity.data(), 1, *ws, fast.data());
    for (size_t i = 0; i < reference.size(); ++i) {
      worst =
          std::max(worst, std::abs(fast[i] - reference[i]) / std::max(1.0, std::abs(reference[i])));
      if (std::abs(reference[i]) > 1e-5 && (fast[i] > 0) != (reference[i] > 0)) ++disagreements;
    }
  }
  size_t q = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(LibsvmQuery(f, f.queries[q++ % f.queries.size()], reference));
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["worst_rel_diff"] = worst;
  state.counters["sign_disagreements"] = disagreements;
}
BENCHMARK(BM_LibsvmQuery)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace
}  // namespace astroconv

BENCHMARK_MAIN();
