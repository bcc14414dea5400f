// The fast evaluator against libsvm's own svm_predict_values on the same models.
#include <libsvm/svm.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "core/base/checksum.h"
#include "core/base/random.h"
#include "core/eval/fast_evaluator.h"
#include "core/learn/bundle_builder.h"
#include "core/learn/trainer.h"
#include "core/model/libsvm_export.h"
#include "core/model/model_bundle.h"
#include "core/sim/target_sampler.h"
#include "gtest/gtest.h"
#include "tests/synthetic_bundle.h"
#include "tests/test_paths.h"

namespace astroconv {
namespace {

constexpr int kRobots = 19;

std::shared_ptr<const ModelBundle> TrainBundle(const FocalPlane& plane, Scenario scenario,
                                               FeatureSet set, bool same_runs = true,
                                               int runs = 300, double clip_mm = 1.0) {
  return TrainSyntheticBundle(plane, scenario, set, same_runs, runs, clip_mm);
}

// Random assignments to query with (targets as drawn, not decollided).
TargetSampler QuerySampler(const FocalPlane& plane, Scenario scenario) {
  SamplerOptions so;
  so.scenario = scenario;
  so.decollide = false;
  return TargetSampler(plane, ArmLengths{}, CollisionModel{}, PoseGrid{}, so);
}

// The AVX2 loops where this CPU has them (the portable ones elsewhere, compared twice then).
EvaluatorIsa Avx2OrPortable() {
  return BestEvaluatorIsa() == EvaluatorIsa::kPortable ? EvaluatorIsa::kPortable
                                                       : EvaluatorIsa::kAvx2;
}

class EvaluatorVsLibsvm : public ::testing::TestWithParam<std::tuple<Scenario, FeatureSet>> {};

// Every robot's decision value for `queries` random assignments, from the inner loops this CPU
// gets, the AVX2 ones and the portable ones, equals libsvm's on the exported models.
void ExpectLibsvmsValues(const std::shared_ptr<const ModelBundle>& bundle, const FocalPlane& plane,
                         Scenario scenario, int queries) {
  // The inner loops this CPU gets (AVX-512 where present), the AVX2 one and the portable one.
  auto evaluator = FastEvaluator::Create(bundle);
  ASSERT_TRUE(evaluator.ok()) << evaluator.status();
  auto evaluator_avx2 =
      FastEvaluator::Create(bundle, {.threads = 2, .isa = Avx2OrPortable(), .prefetch = true});
  auto evaluator_portable = FastEvaluator::Create(
      bundle, {.threads = 1, .isa = EvaluatorIsa::kPortable, .prefetch = false});
  ASSERT_TRUE(evaluator_avx2.ok()) << evaluator_avx2.status();
  ASSERT_TRUE(evaluator_portable.ok()) << evaluator_portable.status();
  EXPECT_STREQ((*evaluator_portable)->isa(), "portable");
  ::testing::Test::RecordProperty("isa", (*evaluator)->isa());
  const std::string dir = testing::TempDir("evaluator");
  std::vector<svm_model*> libsvm(kRobots);
  for (int i = 0; i < kRobots; ++i) {
    const std::string path = dir + "/r" + std::to_string(i) + ".model";
    ASSERT_TRUE(WriteLibsvmModel(*bundle, i, path).ok());
    libsvm[static_cast<size_t>(i)] = svm_load_model(path.c_str());
    ASSERT_NE(libsvm[static_cast<size_t>(i)], nullptr);
  }
  const TargetSampler sampler = QuerySampler(plane, scenario);
  const FeatureBuilder& fb = bundle->features();
  constexpr int kBatch = 5;
  auto ws = (*evaluator)->NewWorkspace(kBatch);
  auto ws2 = (*evaluator_avx2)->NewWorkspace(kBatch);
  auto ws3 = (*evaluator_portable)->NewWorkspace(kBatch);
  std::vector<Vec2> targets(kBatch * kRobots);
  std::vector<Parity> parity(kBatch * kRobots);
  std::vector<double> fast(kBatch * kRobots), fast2(kBatch * kRobots), fast3(kBatch * kRobots);
  int compared = 0, near_zero = 0;
  double worst = 0.0;
  for (int q0 = 0; q0 < queries; q0 += kBatch) {
    for (int c = 0; c < kBatch; ++c) {
      Rng rng(RunSeed(77, static_cast<std::uint64_t>(q0 + c)));
      const Assignment a = *sampler.Sample(rng);
      std::copy(a.targets.begin(), a.targets.end(), targets.begin() + c * kRobots);
      std::copy(a.parity.begin(), a.parity.end(), parity.begin() + c * kRobots);
    }
    (*evaluator)->Evaluate(targets.data(), parity.data(), kBatch, *ws, fast.data());
    (*evaluator_avx2)->Evaluate(targets.data(), parity.data(), kBatch, *ws2, fast2.data());
    (*evaluator_portable)->Evaluate(targets.data(), parity.data(), kBatch, *ws3, fast3.data());
    for (int c = 0; c < kBatch; ++c) {
      for (int i = 0; i < kRobots; ++i) {
        const RobotModel& m = bundle->model(i);
        std::vector<double> x(static_cast<size_t>(m.svm.dimension));
        fb.Raw(i, &targets[static_cast<size_t>(c * kRobots)],
               &parity[static_cast<size_t>(c * kRobots)], x.data());
        fb.Scale(i, m.scaling, x.data());
        std::vector<svm_node> nodes(x.size() + 1);
        for (size_t j = 0; j < x.size(); ++j) nodes[j] = {static_cast<int>(j + 1), x[j]};
        nodes[x.size()] = {-1, 0.0};
        double reference = 0.0;
        svm_predict_values(libsvm[static_cast<size_t>(i)], nodes.data(), &reference);
        const double ours = fast[static_cast<size_t>(c * kRobots + i)];
        const double tolerance = 1e-5 * std::max(1.0, std::abs(reference));
        ASSERT_LE(std::abs(ours - reference), tolerance) << "query " << q0 + c << " robot " << i;
        ASSERT_LE(std::abs(fast2[static_cast<size_t>(c * kRobots + i)] - reference), tolerance)
            << "avx2, query " << q0 + c;
        ASSERT_LE(std::abs(fast3[static_cast<size_t>(c * kRobots + i)] - reference), tolerance)
            << "portable, query " << q0 + c;
        worst = std::max(worst, std::abs(ours - reference) / std::max(1.0, std::abs(reference)));
        if (std::abs(reference) <= 1e-5) {
          ++near_zero;
        } else {
          ASSERT_EQ(ours > 0, reference > 0) << "query " << q0 + c << " robot " << i;
        }
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, queries * kRobots);
  EXPECT_LT(near_zero, compared / 100);
  char text[32];
  std::snprintf(text, sizeof(text), "%.3g", worst);
  ::testing::Test::RecordProperty("worst_relative_difference", text);
  for (svm_model*& m : libsvm) svm_free_and_destroy_model(&m);
  std::filesystem::remove_all(dir);
}

TEST_P(EvaluatorVsLibsvm, DecisionValuesEqualLibsvmsOn10000Queries) {
  const auto [scenario, set] = GetParam();
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  ExpectLibsvmsValues(TrainBundle(plane, scenario, set), plane, scenario, 10000);
}

// A distilled bundle's models are epsilon-SVRs: their coefficients lie anywhere in [-C, C], not
// at the C-SVC's two bounds, so most of them are listed rather than masked. Served as exactly.
TEST(FastEvaluator, DistilledBundlesEqualLibsvm) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  for (Scenario scenario : {Scenario::kConstrained, Scenario::kGeneralized}) {
    const auto teacher = TrainBundle(plane, scenario, FeatureSet::kApproach);
    const auto student = DistilSyntheticBundle(*teacher, plane, 200, 2.0, 0.05);
    long listed = 0, total = 0;
    for (int i = 0; i < kRobots; ++i) {
      for (double c : student->model(i).svm.coef) listed += std::abs(std::abs(c) - 2.0) > 1e-6;
      total += static_cast<long>(student->model(i).svm.coef.size());
    }
    SCOPED_TRACE(ScenarioName(scenario));
    EXPECT_GT(listed, total / 2);  // most coefficients not at a bound
    ASSERT_NO_FATAL_FAILURE(ExpectLibsvmsValues(student, plane, scenario, 2000));
  }
}

INSTANTIATE_TEST_SUITE_P(
    ScenariosAndFeatures, EvaluatorVsLibsvm,
    ::testing::Combine(::testing::Values(Scenario::kConstrained, Scenario::kGeneralized),
                       ::testing::Values(FeatureSet::kPaper, FeatureSet::kClearance,
                                         FeatureSet::kApproach, FeatureSet::kRing,
                                         FeatureSet::kStacked)),
    [](const auto& p) {
      return std::string(ScenarioName(std::get<0>(p.param))) + "_" +
             std::string(FeatureSetName(std::get<1>(p.param)));
    });

// Evaluates `count` candidates in one batch, checks that each equals evaluating it alone, bit
// for bit, and that the batch on one core equals it on all of the evaluator's, and returns the
// batch's values.
std::vector<double> BatchEqualToSingles(const FastEvaluator& e, const std::vector<Vec2>& targets,
                                        const std::vector<Parity>& parity, int count,
                                        const std::string& label) {
  auto ws = e.NewWorkspace(count);
  std::vector<double> batch(static_cast<size_t>(count * kRobots)), single(kRobots);
  e.Evaluate(targets.data(), parity.data(), count, *ws, batch.data());
  std::vector<double> one_core(batch.size());
  ws->set_threads(1);
  e.Evaluate(targets.data(), parity.data(), count, *ws, one_core.data());
  for (size_t k = 0; k < batch.size(); ++k)
    EXPECT_EQ(batch[k], one_core[k]) << label << " one core, value " << k;
  auto ws1 = e.NewWorkspace(1);
  for (int c = 0; c < count; ++c) {
    e.Evaluate(&targets[static_cast<size_t>(c * kRobots)],
               &parity[static_cast<size_t>(c * kRobots)], 1, *ws1, single.data());
    for (int i = 0; i < kRobots; ++i) {
      EXPECT_EQ(batch[static_cast<size_t>(c * kRobots + i)], single[static_cast<size_t>(i)])
          << label << " " << c << " " << i;
    }
  }
  return batch;
}

// A batch whose candidates differ from the first in a few robots (a planner's variants), or are
// unrelated, gives for every candidate exactly what evaluating it alone gives.
TEST(FastEvaluator, BatchesEqualSingleQueriesBitForBit) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  const auto bundle = TrainBundle(plane, Scenario::kGeneralized, FeatureSet::kClearance);
  // Every instruction set: a single query's models go in pairs (AVX-512 and AVX2), a batch's
  // one at a time over its candidates, and the bits must agree.
  for (const EvaluatorIsa isa : {BestEvaluatorIsa(), Avx2OrPortable(), EvaluatorIsa::kPortable}) {
    SCOPED_TRACE(EvaluatorIsaName(isa));
    auto evaluator =
        FastEvaluator::Create(bundle, {.threads = 2, .isa = isa, .prefetch = std::nullopt});
    ASSERT_TRUE(evaluator.ok());
    const TargetSampler sampler = QuerySampler(plane, Scenario::kGeneralized);
    constexpr int kBatch = 8;
    std::vector<Vec2> targets;
    std::vector<Parity> parity;
    Rng rng(3);
    const Assignment base = *sampler.Sample(rng);
    for (int c = 0; c < kBatch; ++c) {
      Assignment a = base;
      const Assignment other = *sampler.Sample(rng);
      // Candidate c changes robots c and c + 7 (none for the first; the fourth repeats the third).
      const int k = c == 4 ? 3 : c;
      if (k > 0) {
        for (int r : {k, (k + 7) % kRobots}) {
          a.targets[static_cast<size_t>(r)] = other.targets[static_cast<size_t>(r)];
          a.parity[static_cast<size_t>(r)] = other.parity[static_cast<size_t>(r)];
        }
      }
      if (c == 4)
        a = Assignment{std::vector<Vec2>(targets.end() - kRobots, targets.end()),
                       std::vector<Parity>(parity.end() - kRobots, parity.end())};
      targets.insert(targets.end(), a.targets.begin(), a.targets.end());
      parity.insert(parity.end(), a.parity.begin(), a.parity.end());
    }
    BatchEqualToSingles(**evaluator, targets, parity, kBatch, "variants");
    // Unrelated candidates: every model is computed for every candidate, four at a time (the
    // AVX-512 loop's interleaved path and its joint reduction), and must still give each one's
    // bits.
    targets.clear();
    parity.clear();
    for (int c = 0; c < kBatch + 3; ++c) {
      const Assignment a = *sampler.Sample(rng);
      targets.insert(targets.end(), a.targets.begin(), a.targets.end());
      parity.insert(parity.end(), a.parity.begin(), a.parity.end());
    }
    BatchEqualToSingles(**evaluator, targets, parity, kBatch + 3, "unrelated");
  }
}

// 20 lone queries of `scenario` give the bits of one thread from evaluators of more, for each
// (evaluator's threads, workspace's threads) of `counts`; the one thread does not fetch blocks
// ahead, the others do (the same bits either way).
void ExpectOneThreadsBits(const std::shared_ptr<const ModelBundle>& bundle, const FocalPlane& plane,
                          Scenario scenario, std::initializer_list<std::pair<int, int>> counts) {
  auto one =
      FastEvaluator::Create(bundle, {.threads = 1, .isa = BestEvaluatorIsa(), .prefetch = false});
  ASSERT_TRUE(one.ok()) << one.status();
  auto ws1 = (*one)->NewWorkspace(1);
  const TargetSampler sampler = QuerySampler(plane, scenario);
  for (const auto& [threads, ws_threads] : counts) {
    auto many = FastEvaluator::Create(
        bundle, {.threads = threads, .isa = BestEvaluatorIsa(), .prefetch = true});
    ASSERT_TRUE(many.ok()) << many.status();
    auto ws = (*many)->NewWorkspace(1);
    ws->set_threads(ws_threads);
    std::vector<double> want(kRobots), got(kRobots);
    Rng rng(11);
    for (int q = 0; q < 20; ++q) {
      const Assignment a = *sampler.Sample(rng);
      (*one)->Evaluate(a.targets.data(), a.parity.data(), 1, *ws1, want.data());
      (*many)->Evaluate(a.targets.data(), a.parity.data(), 1, *ws, got.data());
      for (int i = 0; i < kRobots; ++i) {
        ASSERT_EQ(got[static_cast<size_t>(i)], want[static_cast<size_t>(i)])
            << threads << " threads (workspace " << ws_threads << "), query " << q << ", robot "
            << i;
      }
    }
  }
}

// Approach features shared out among the threads (with one helper the caller takes the pair
// chunks from the front and the helper from the back; with more, in turn, also when a workspace
// asks for fewer threads than the evaluator has) give the bits of one thread, query after query
// (the helpers' cached paths must not leak into the next query). A wrong split shows as stale
// values from the query before, in the queries where the helpers take part.
TEST(FastEvaluator, ApproachQueriesAreTheSameOnAnyThreadCount) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  const auto bundle = TrainBundle(plane, Scenario::kConstrained, FeatureSet::kApproach);
  ExpectOneThreadsBits(bundle, plane, Scenario::kConstrained, {{2, 2}, {3, 3}, {3, 2}});
}

// A bundle of more blocks of runs than the 16 chunks that hold its sums: the chunks shrink from
// the first to the last (Evaluator::ChunkBegin) and must cover every block once, whatever thread
// takes which: libsvm's values, and the same bits from one, two and three threads, fetching
// the next block ahead or not.
TEST(FastEvaluator, BundlesOfMoreBlocksThanChunksAreSummedWhole) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  // 1,600 runs: 25 blocks of 64 runs in 16 chunks of 1 to 3 blocks, the larger first.
  const auto bundle = TrainBundle(plane, Scenario::kConstrained, FeatureSet::kPaper, true, 1600);
  ASSERT_GT(bundle->stored_runs(), 16 * 64);
  ExpectLibsvmsValues(bundle, plane, Scenario::kConstrained, 200);
  ExpectOneThreadsBits(bundle, plane, Scenario::kConstrained, {{2, 2}, {3, 3}});
}

// A student whose tube holds every teacher value has no support vector, and its bundle no stored
// runs (so no block and no chunk with work): every decision value is the model's -rho, on one
// thread or two, alone or in a batch.
TEST(FastEvaluator, BundlesWithoutSupportVectorsGiveTheirOffsets) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  const auto teacher = TrainBundle(plane, Scenario::kConstrained, FeatureSet::kPaper);
  const auto flat = DistilSyntheticBundle(*teacher, plane, 50, 1.0, 1e3);
  ASSERT_EQ(flat->support_vectors(), 0);
  ASSERT_EQ(flat->stored_runs(), 0);
  const TargetSampler sampler = QuerySampler(plane, Scenario::kConstrained);
  Rng rng(5);
  const Assignment a = *sampler.Sample(rng), b = *sampler.Sample(rng);
  std::vector<Vec2> targets(a.targets);
  targets.insert(targets.end(), b.targets.begin(), b.targets.end());
  std::vector<Parity> parity(a.parity);
  parity.insert(parity.end(), b.parity.begin(), b.parity.end());
  for (const int threads : {1, 2}) {
    auto evaluator = FastEvaluator::Create(
        flat, {.threads = threads, .isa = BestEvaluatorIsa(), .prefetch = std::nullopt});
    ASSERT_TRUE(evaluator.ok()) << evaluator.status();
    auto ws = (*evaluator)->NewWorkspace(2);
    for (const int count : {1, 2}) {
      std::vector<double> out(static_cast<size_t>(count * kRobots));
      (*evaluator)->Evaluate(targets.data(), parity.data(), count, *ws, out.data());
      for (int k = 0; k < count * kRobots; ++k)
        ASSERT_EQ(out[static_cast<size_t>(k)], -flat->model(k % kRobots).svm.rho)
            << threads << " threads, " << count << " candidates, entry " << k;
    }
  }
}

// A query whose scaled values lie far outside the training range (an unreachable target: the
// evaluator does not validate) cannot use the fixed-point sums without overflow; it is evaluated
// in double, to libsvm's values within 1e-9, also inside a batch of ordinary candidates (which
// keep their own results, bit for bit).
TEST(FastEvaluator, FarOutQueriesAreEvaluatedInDouble) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  const auto bundle = TrainBundle(plane, Scenario::kGeneralized, FeatureSet::kPaper);
  for (const EvaluatorIsa isa : {BestEvaluatorIsa(), Avx2OrPortable(), EvaluatorIsa::kPortable}) {
    auto evaluator =
        FastEvaluator::Create(bundle, {.threads = 2, .isa = isa, .prefetch = std::nullopt});
    ASSERT_TRUE(evaluator.ok()) << evaluator.status();
    const TargetSampler sampler = QuerySampler(plane, Scenario::kGeneralized);
    constexpr int kBatch = 3;
    std::vector<Vec2> targets;
    std::vector<Parity> parity;
    Rng rng(5);
    for (int c = 0; c < kBatch; ++c) {
      Assignment a = *sampler.Sample(rng);
      // The middle candidate puts robot 4 300 mm from its base (about 14 in the scaled space).
      if (c == 1) a.targets[4] = plane.robot(4).base + Vec2{300.0, -40.0};
      targets.insert(targets.end(), a.targets.begin(), a.targets.end());
      parity.insert(parity.end(), a.parity.begin(), a.parity.end());
    }
    const std::vector<double> batch =
        BatchEqualToSingles(**evaluator, targets, parity, kBatch, EvaluatorIsaName(isa));
    const FeatureBuilder& fb = bundle->features();
    const std::string path = testing::TempDir("evaluator-far") + "/m.model";
    for (int i = 0; i < kRobots; ++i) {
      ASSERT_TRUE(WriteLibsvmModel(*bundle, i, path).ok());
      svm_model* model = svm_load_model(path.c_str());
      ASSERT_NE(model, nullptr);
      const RobotModel& m = bundle->model(i);
      std::vector<double> x(static_cast<size_t>(m.svm.dimension));
      fb.Raw(i, &targets[kRobots], &parity[kRobots], x.data());
      fb.Scale(i, m.scaling, x.data());
      std::vector<svm_node> nodes(x.size() + 1);
      for (size_t j = 0; j < x.size(); ++j) nodes[j] = {static_cast<int>(j + 1), x[j]};
      nodes[x.size()] = {-1, 0.0};
      double reference = 0.0;
      svm_predict_values(model, nodes.data(), &reference);
      svm_free_and_destroy_model(&model);
      EXPECT_NEAR(batch[static_cast<size_t>(kRobots + i)], reference,
                  1e-9 * std::max(1.0, std::abs(reference)))
          << EvaluatorIsaName(isa) << " robot " << i;
    }
  }
}

// The instruction set is an option of Create: named ones parse, others are refused by name, and
// an evaluator says which loops it runs.
TEST(FastEvaluator, InstructionSetIsAnOptionOfCreate) {
  for (const EvaluatorIsa isa :
       {EvaluatorIsa::kAvx512, EvaluatorIsa::kAvx2, EvaluatorIsa::kPortable}) {
    EXPECT_EQ(*ParseEvaluatorIsa(EvaluatorIsaName(isa)), isa);
  }
  const auto bad = ParseEvaluatorIsa("sse2");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(bad.status().message()).find("'sse2'"), std::string::npos);
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  const auto bundle = TrainBundle(plane, Scenario::kConstrained, FeatureSet::kPaper);
  auto best = FastEvaluator::Create(bundle);
  ASSERT_TRUE(best.ok()) << best.status();
  EXPECT_STREQ((*best)->isa(), EvaluatorIsaName(BestEvaluatorIsa()));
  auto portable = FastEvaluator::Create(
      bundle, {.threads = 1, .isa = EvaluatorIsa::kPortable, .prefetch = std::nullopt});
  ASSERT_TRUE(portable.ok());
  EXPECT_STREQ((*portable)->isa(), "portable");
  if (BestEvaluatorIsa() != EvaluatorIsa::kAvx512) {  // a CPU without AVX-512F refuses it by name
    const auto refused = FastEvaluator::Create(
        bundle, {.threads = 1, .isa = EvaluatorIsa::kAvx512, .prefetch = std::nullopt});
    EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_NE(std::string(refused.status().message()).find("AVX-512F"), std::string::npos);
  }
}

TEST(FastEvaluator, ProbabilitiesAreTheBundlesSigmoids) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  const auto bundle = TrainBundle(plane, Scenario::kConstrained, FeatureSet::kPaper);
  auto evaluator = FastEvaluator::Create(bundle);
  ASSERT_TRUE(evaluator.ok());
  for (double f : {-2.0, -0.1, 0.0, 0.7}) {
    EXPECT_EQ((*evaluator)->Probability(3, f), bundle->model(3).platt.Probability(f));
  }
}

TEST(FastEvaluator, RefusesModelsScaledFromDifferentRuns) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  const auto bundle =
      TrainBundle(plane, Scenario::kConstrained, FeatureSet::kPaper, /*same_runs=*/false);
  auto evaluator = FastEvaluator::Create(bundle);
  EXPECT_EQ(evaluator.status().code(), absl::StatusCode::kFailedPrecondition) << evaluator.status();
  EXPECT_NE(evaluator.status().message().find("scales robot"), std::string::npos)
      << evaluator.status();
}

// Issue 11 §2: a bundle trained on few runs, where a pair's clearance stays below the clip in
// every run, was refused ("models 9 and 4 scale their clearance differently"): the two robots'
// models computed the pair's clearance with the arms in opposite orders, and a segment distance
// can differ in its last bit. Every clearance bundle that training makes must be servable.
TEST(FastEvaluator, ClearanceBundlesOfFewRunsAreServable) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  for (Scenario scenario : {Scenario::kConstrained, Scenario::kGeneralized}) {
    for (int runs : {3, 7, 12, 40}) {
      for (double clip_mm : {1.0, 30.0}) {  // 30 mm: no clearance ever reaches the clip
        for (FeatureSet set : {FeatureSet::kClearance, FeatureSet::kApproach, FeatureSet::kRing}) {
          const auto bundle = TrainBundle(plane, scenario, set, true, runs, clip_mm);
          auto evaluator = FastEvaluator::Create(bundle);
          EXPECT_TRUE(evaluator.ok())
              << ScenarioName(scenario) << ", " << runs << " runs, clip " << clip_mm << ", "
              << FeatureSetName(set) << ": " << evaluator.status();
        }
      }
    }
  }
}

// EvaluateVariants (the optimizer's moves): each variant's values are those Evaluate gives it
// alone, bit for bit, on every instruction set, whether it moves one robot, two, none, or puts
// a target far out (evaluated in double); and a far-out reference is never copied from.
TEST(FastEvaluator, VariantsOfAKnownReferenceEqualSingleQueriesBitForBit) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  for (const auto& [scenario, set] : {std::pair{Scenario::kConstrained, FeatureSet::kClearance},
                                      std::pair{Scenario::kGeneralized, FeatureSet::kClearance},
                                      std::pair{Scenario::kGeneralized, FeatureSet::kApproach},
                                      std::pair{Scenario::kConstrained, FeatureSet::kRing},
                                      std::pair{Scenario::kConstrained, FeatureSet::kStacked},
                                      std::pair{Scenario::kGeneralized, FeatureSet::kStacked}}) {
    const auto bundle = TrainBundle(plane, scenario, set);
    for (const EvaluatorIsa isa : {BestEvaluatorIsa(), Avx2OrPortable(), EvaluatorIsa::kPortable}) {
      auto evaluator =
          FastEvaluator::Create(bundle, {.threads = 2, .isa = isa, .prefetch = std::nullopt});
      ASSERT_TRUE(evaluator.ok()) << evaluator.status();
      const TargetSampler sampler = QuerySampler(plane, scenario);
      Rng rng(9);
      for (const bool far_reference : {false, true}) {
        Assignment ref = *sampler.Sample(rng);
        if (far_reference) ref.targets[2] = plane.robot(2).base + Vec2{300.0, 0.0};
        constexpr int kVariants = 6;
        auto ws = (*evaluator)->NewWorkspace(kVariants + 1);
        std::vector<double> ref_values(kRobots);
        (*evaluator)->Evaluate(ref.targets.data(), ref.parity.data(), 1, *ws, ref_values.data());
        std::vector<Vec2> targets;
        std::vector<Parity> parity;
        for (int c = 0; c < kVariants; ++c) {
          Assignment a = ref;
          const Assignment other = *sampler.Sample(rng);
          // 0: no change; 1, 2: one robot; 3: two; 4: the same as 3; 5: a far-out target.
          std::vector<int> moved;
          if (c == 1 || c == 2) moved = {c + 4};
          if (c == 3 || c == 4) moved = {3, 11};
          for (int r : moved) {
            a.targets[static_cast<size_t>(r)] = c == 4
                                                    ? targets[static_cast<size_t>(3 * kRobots + r)]
                                                    : other.targets[static_cast<size_t>(r)];
            a.parity[static_cast<size_t>(r)] = c == 4 ? parity[static_cast<size_t>(3 * kRobots + r)]
                                                      : other.parity[static_cast<size_t>(r)];
          }
          if (c == 5) a.targets[7] = plane.robot(7).base + Vec2{-280.0, 50.0};
          targets.insert(targets.end(), a.targets.begin(), a.targets.end());
          parity.insert(parity.end(), a.parity.begin(), a.parity.end());
        }
        std::vector<double> out(kVariants * kRobots);
        (*evaluator)
            ->EvaluateVariants(ref.targets.data(), ref.parity.data(), ref_values.data(),
                               targets.data(), parity.data(), kVariants, *ws, out.data());
        auto ws1 = (*evaluator)->NewWorkspace(1);
        for (int c = 0; c < kVariants; ++c) {
          std::vector<double> alone(kRobots);
          (*evaluator)
              ->Evaluate(&targets[static_cast<size_t>(c * kRobots)],
                         &parity[static_cast<size_t>(c * kRobots)], 1, *ws1, alone.data());
          for (int i = 0; i < kRobots; ++i) {
            ASSERT_EQ(out[static_cast<size_t>(c * kRobots + i)], alone[static_cast<size_t>(i)])
                << EvaluatorIsaName(isa) << " variant " << c << " robot " << i
                << (far_reference ? " (far reference)" : "");
          }
        }
        // The workspace serves a plain Evaluate again afterwards.
        std::vector<double> again(kRobots);
        (*evaluator)->Evaluate(ref.targets.data(), ref.parity.data(), 1, *ws, again.data());
        EXPECT_EQ(again, ref_values);
      }
    }
  }
}

// A stacked bundle's one feature is the pooled MLP's logit: the evaluator computes every pooled
// row and logit of a query at once and each model's sum in double, and must give the bits of the
// bundle's own reference (each robot's row alone, its logit alone, DecisionValue), also after
// the bundle is saved and loaded again (format 6 keeps the MLP).
TEST(FastEvaluator, StackedBundlesGiveTheBundlesOwnDecisionBitForBit) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  for (Scenario scenario : {Scenario::kConstrained, Scenario::kGeneralized}) {
    SCOPED_TRACE(ScenarioName(scenario));
    const auto bundle = TrainBundle(plane, scenario, FeatureSet::kStacked);
    ASSERT_GT(bundle->support_vectors(), 0);
    const std::string dir = testing::TempDir("stacked");
    const std::string path = dir + "/stacked.bundle";
    ASSERT_TRUE(bundle->Save(path).ok());
    auto loaded = ModelBundle::Load(path);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_EQ(loaded->format_version(), kBundleFormatVersion);
    ASSERT_TRUE(IsStacked(loaded->info().features.set));
    EXPECT_EQ(loaded->info().features.stack->mlp.params, bundle->info().features.stack->mlp.params);
    EXPECT_EQ(loaded->info().features.stack->pool_checksum, "synthetic");
    auto evaluator = FastEvaluator::Create(bundle);
    auto reloaded = FastEvaluator::Create(std::make_shared<const ModelBundle>(*std::move(loaded)));
    ASSERT_TRUE(evaluator.ok()) << evaluator.status();
    ASSERT_TRUE(reloaded.ok()) << reloaded.status();
    auto ws = (*evaluator)->NewWorkspace(1);
    auto ws2 = (*reloaded)->NewWorkspace(1);
    const TargetSampler sampler = QuerySampler(plane, scenario);
    Rng rng(5);
    std::vector<double> fast(kRobots), again(kRobots);
    double spread = 0.0;
    for (int q = 0; q < 30; ++q) {
      const Assignment a = *sampler.Sample(rng);
      (*evaluator)->Evaluate(a.targets.data(), a.parity.data(), 1, *ws, fast.data());
      (*reloaded)->Evaluate(a.targets.data(), a.parity.data(), 1, *ws2, again.data());
      ASSERT_EQ(fast, again) << "query " << q;
      for (int i = 0; i < kRobots; ++i) {
        ASSERT_EQ(fast[static_cast<size_t>(i)],
                  bundle->Decision(i, a.targets.data(), a.parity.data()))
            << "query " << q << " robot " << i;
        spread = std::max(spread, std::abs(fast[static_cast<size_t>(i)] - fast[0]));
      }
    }
    EXPECT_GT(spread, 0.1);  // the values are not one constant
    // A query's steps shared among threads (paths, pairs, rows) give one thread's bits.
    ExpectOneThreadsBits(bundle, plane, scenario, {{2, 2}, {3, 3}, {3, 2}});
    std::filesystem::remove_all(dir);
  }
}

// A stacked bundle's MLP is checked on load by name: a stacked set in a file of an older format,
// layers and parameters that do not match, a parameter that is not a number, a stacked set
// without layers. Each file is the saved bundle with one field changed and its checksum made
// right again, so that the field's own check is what refuses it.
TEST(FastEvaluator, StackedBundleFilesAreCheckedFieldByField) {
  const FocalPlane plane = *FocalPlane::Hexagonal(kRobots);
  const auto bundle = TrainBundle(plane, Scenario::kConstrained, FeatureSet::kStacked, true, 60);
  const std::string dir = testing::TempDir("stacked-format");
  const std::string path = dir + "/good.bundle";
  ASSERT_TRUE(bundle->Save(path).ok());
  std::string good;
  {
    std::ifstream in(path, std::ios::binary);
    good.assign(std::istreambuf_iterator<char>(in), {});
  }
  // The MLP's fields follow its pool checksum, the string "synthetic" (u32 length first).
  const std::string key = std::string("\x09\x00\x00\x00", 4) + "synthetic";
  const size_t at = good.find(key);
  ASSERT_NE(at, std::string::npos);
  const size_t layers = at + key.size(), params = layers + 4 + 3 * 4, first = params + 4;
  auto put_u32 = [](std::string& b, size_t pos, std::uint32_t v) { std::memcpy(&b[pos], &v, 4); };
  auto load = [&](std::string bytes) {
    Fnv1a64 h;
    h.Update(bytes.data(), bytes.size() - 8);
    const std::uint64_t sum = h.value();
    std::memcpy(&bytes[bytes.size() - 8], &sum, 8);
    const std::string bad = dir + "/bad.bundle";
    std::ofstream(bad, std::ios::binary | std::ios::trunc) << bytes;
    return ModelBundle::Load(bad).status();
  };
  ASSERT_TRUE(load(good).ok()) << load(good);  // the rewrite alone changes nothing
  struct Case {
    const char* what;
    std::function<void(std::string&)> edit;
    const char* message;
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Case> cases = {
      {"format 5", [&](std::string& b) { put_u32(b, 8, 5); }, "bad feature set"},
      {"no layers", [&](std::string& b) { put_u32(b, layers, 0); }, "stacked MLP layers"},
      {"one parameter short",
       [&](std::string& b) {
         std::uint32_t n = 0;
         std::memcpy(&n, &b[params], 4);
         put_u32(b, params, n - 1);
       },
       "stacked MLP parameters do not match its layers"},
      {"a parameter not a number", [&](std::string& b) { std::memcpy(&b[first + 4 * 7], &nan, 4); },
       "a stacked MLP parameter is not finite"},
      {"a layer of width 0", [&](std::string& b) { put_u32(b, layers + 4 + 4, 0); },
       "bad stacked MLP layer width"},
  };
  for (const Case& c : cases) {
    std::string bytes = good;
    c.edit(bytes);
    const absl::Status st = load(bytes);
    EXPECT_EQ(st.code(), absl::StatusCode::kDataLoss) << c.what << ": " << st;
    EXPECT_NE(st.message().find(c.message), std::string::npos) << c.what << ": " << st;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace astroconv
