#include "core/eval/internal/evaluator.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/strings/str_format.h"
#include "core/base/mutex.h"
#include "core/base/status_macros.h"
#include "core/model/pooled_rows.h"

namespace astroconv::internal {
namespace {

constexpr int kB = kBlockRuns;

// Queries and stored values in units of the feature quantum; squared distances in these units
// times kUnits2 are the true ones, exactly.
constexpr double kUnits = 16384.0;
constexpr double kUnits2 = 1.0 / (16384.0 * 16384.0);

// One source's squared distances over a block for `count` candidates, in the fixed point, by
// the loops of `isa`.
void SourceBlocks(EvaluatorIsa isa, const std::int16_t* v, int components, int count,
                  const double* const* q, float root_unit, std::int32_t* const* out) {
  if (components >= 1 && components <= 3 && isa == EvaluatorIsa::kAvx512) {
    return SourceBlocksAvx512(v, components, count, q, root_unit, out);
  }
  if (components >= 1 && components <= 3 && isa == EvaluatorIsa::kAvx2) {
    return SourceBlocksAvx2(v, components, count, q, root_unit, out);
  }
  SourceBlocksPortable(v, components, count, q, root_unit, out);
}

}  // namespace

// Fork-join helpers for one query at a time: job(k) runs on helper k (1..n) while the caller
// runs job(0). Taken with TryBegin; a busy pool means the caller works alone. Waking a sleeping
// thread costs tens of microseconds on a virtual machine (issue 15: two threads were 1.1-1.6x
// one on a Skylake-SP VM), so each side first spins a while (kSpin) on an atomic copy of what
// it waits for, and sleeps on the condition variable only after: back-to-back queries (a busy
// server, a planner) find the helpers awake.
class Evaluator::Helpers {
 public:
  static constexpr std::chrono::microseconds kSpin{50};

  explicit Helpers(int n) {
    for (int k = 1; k <= n; ++k) threads_.emplace_back([this, k] { Loop(k); });
  }
  ~Helpers() {
    {
      MutexLock lock(&mu_);
      stop_ = true;
      published_.store(~std::uint64_t{0}, std::memory_order_release);
    }
    cv_.SignalAll();
    for (auto& t : threads_) t.join();
  }
  int size() const { return static_cast<int>(threads_.size()); }
  // Takes the helpers for one query; false while another query holds them.
  bool TryBegin() {
    bool idle = false;
    return busy_.compare_exchange_strong(idle, true, std::memory_order_acquire);
  }
  // Requires TryBegin() == true; returns when every part has run, and gives the helpers back.
  void Run(void (*job)(void*, int), void* arg) {
    {
      MutexLock lock(&mu_);
      job_ = job;
      arg_ = arg;
      pending_ = size();
      remaining_.store(size(), std::memory_order_relaxed);
      ++generation_;
      published_.store(generation_, std::memory_order_release);
    }
    cv_.SignalAll();
    job(arg, 0);
    Spin([this] { return remaining_.load(std::memory_order_acquire) == 0; });
    {
      MutexLock lock(&mu_);
      while (pending_ != 0) done_.Wait(&mu_);
    }
    busy_.store(false, std::memory_order_release);
  }

 private:
  // Spins until `ready()` or kSpin has passed.
  template <typename Ready>
  static void Spin(Ready ready) {
    const auto until = std::chrono::steady_clock::now() + kSpin;
    while (!ready()) {
      for (int k = 0; k < 16; ++k) CpuRelax();
      if (std::chrono::steady_clock::now() >= until) return;
    }
  }
  static void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }

  void Loop(int k) {
    std::uint64_t seen = 0;
    for (;;) {
      Spin([this, &seen] { return published_.load(std::memory_order_acquire) != seen; });
      void (*job)(void*, int) = nullptr;
      void* arg = nullptr;
      {
        MutexLock lock(&mu_);
        while (!stop_ && generation_ == seen) cv_.Wait(&mu_);
        if (stop_) return;
        seen = generation_;
        job = job_;
        arg = arg_;
      }
      job(arg, k);
      {
        MutexLock lock(&mu_);
        remaining_.fetch_sub(1, std::memory_order_release);
        if (--pending_ == 0) done_.Signal();
      }
    }
  }

  std::atomic<bool> busy_{false};  // a query holds the helpers
  Mutex mu_;
  CondVar cv_, done_;
  void (*job_)(void*, int) ABSL_GUARDED_BY(mu_) = nullptr;
  void* arg_ ABSL_GUARDED_BY(mu_) = nullptr;
  int pending_ ABSL_GUARDED_BY(mu_) = 0;
  std::uint64_t generation_ ABSL_GUARDED_BY(mu_) = 0;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  // Atomic copies for the spins (the mutex-guarded values above decide).
  std::atomic<std::uint64_t> published_{0};
  std::atomic<int> remaining_{0};
  std::vector<std::thread> threads_;
};

Evaluator::~Evaluator() = default;

absl::StatusOr<std::unique_ptr<Evaluator>> Evaluator::Create(
    std::shared_ptr<const ModelBundle> bundle, int threads, EvaluatorIsa isa,
    std::optional<bool> prefetch) {
  std::unique_ptr<Evaluator> e(new Evaluator());
  e->bundle_ = std::move(bundle);
  e->isa_ = isa;
  ASTROCONV_RETURN_IF_ERROR(e->Init());
  e->prefetch_ = e->stacked_ ? false : prefetch.has_value() ? *prefetch : e->MeasurePrefetch();
  if (threads > 1) e->helpers_ = std::make_unique<Helpers>(threads - 1);
  return e;
}

absl::Status Evaluator::Init() {
  const ModelBundle& b = *bundle_;
  const FeatureBuilder& fb = b.features();
  robots_ = b.robots();
  runs_ = b.stored_runs();
  padded_runs_ = (runs_ + kB - 1) / kB * kB;
  pair_features_ = HasPairFeatures(fb.options().set);
  approach_ = HasApproachFeatures(fb.options().set);
  ring_ = HasRingFeatures(fb.options().set);
  if (IsStacked(fb.options().set)) return InitStacked();

  ASTROCONV_RETURN_IF_ERROR(RegisterSources());
  ASTROCONV_RETURN_IF_ERROR(StoreSupportVectorValues());
  ChooseFixedPointUnit();
  return StoreCoefficients();
}

absl::Status Evaluator::RegisterSources() {
  const ModelBundle& b = *bundle_;
  const bool parity = b.features().with_parity();
  const int per_robot = parity ? 3 : 2;
  // Register the sources: each robot's coordinates, and each pair's clearance, with the scaling
  // every model that uses them must share.
  std::vector<int> robot_source(static_cast<size_t>(robots_), -1);
  std::map<std::pair<int, int>, int> pair_source;
  auto add_component = [&](Component c) {
    components_.push_back(c);
    return static_cast<int>(components_.size()) - 1;
  };
  auto same = [](const Component& c, double min, double span) {
    return c.min == min && c.span == span;
  };
  models_.resize(static_cast<size_t>(robots_));
  for (int i = 0; i < robots_; ++i) {
    const RobotModel& m = b.model(i);
    const std::vector<int>& hood = m.neighbourhood;
    const int n = static_cast<int>(hood.size());
    Model& out = models_[static_cast<size_t>(i)];
    out.neg_gamma = -m.svm.gamma * kUnits2;
    out.rho = m.svm.rho;
    out.has_support_vectors = !m.svm.sv_rows.empty();
    for (int k = 0; k < n; ++k) {
      const int j = hood[static_cast<size_t>(k)];
      const size_t f = static_cast<size_t>(k * per_robot);
      const double min_x = m.scaling.min[f], span_x = m.scaling.max[f] - min_x;
      const double min_y = m.scaling.min[f + 1], span_y = m.scaling.max[f + 1] - min_y;
      int& src = robot_source[static_cast<size_t>(j)];
      if (src < 0) {
        Source s;
        s.first_component = add_component({Component::kX, j, 0, min_x, span_x});
        add_component({Component::kY, j, 0, min_y, span_y});
        if (parity) add_component({Component::kParity, j, 0, 0.0, 0.0});
        s.components = per_robot;
        sources_.push_back(s);
        src = static_cast<int>(sources_.size()) - 1;
      } else {
        const Component* c =
            &components_[static_cast<size_t>(sources_[static_cast<size_t>(src)].first_component)];
        if (!same(c[0], min_x, span_x) || !same(c[1], min_y, span_y)) {
          return absl::FailedPreconditionError(
              absl::StrFormat("bundle: model %d scales robot %d's target differently from an "
                              "earlier model (trained on different runs?)",
                              i, j));
        }
      }
      out.sources.push_back(src);
    }
    if (!pair_features_) continue;
    for (int k = 1; k < n; ++k) {
      const int j = hood[static_cast<size_t>(k)];
      const size_t f = static_cast<size_t>(n * per_robot + k - 1);
      const double min = m.scaling.min[f], span = m.scaling.max[f] - min;
      const auto key = std::minmax(i, j);
      auto it = pair_source.find(key);
      if (it == pair_source.end()) {
        Source s;
        s.first_component =
            add_component({Component::kClearance, key.first, key.second, min, span});
        s.components = 1;
        sources_.push_back(s);
        it = pair_source.emplace(key, static_cast<int>(sources_.size()) - 1).first;
      } else if (!same(components_[static_cast<size_t>(
                           sources_[static_cast<size_t>(it->second)].first_component)],
                       min, span)) {
        return absl::FailedPreconditionError(
            absl::StrFormat("bundle: models %d and %d scale their clearance differently (trained "
                            "on different runs?)",
                            i, j));
      }
      out.sources.push_back(it->second);
    }
    if (!ring_) continue;
    for (int k = 1; k < n; ++k) {
      // Model i's own: robot j's closest approach to its neighbours other than i.
      const int j = hood[static_cast<size_t>(k)];
      const size_t f = static_cast<size_t>(n * per_robot + (n - 1) + k - 1);
      Source s;
      s.first_component = add_component(
          {Component::kRing, j, i, m.scaling.min[f], m.scaling.max[f] - m.scaling.min[f]});
      s.components = 1;
      sources_.push_back(s);
      out.sources.push_back(static_cast<int>(sources_.size()) - 1);
    }
  }
  for (size_t c = 0; c < components_.size(); ++c)
    if (components_[c].kind == Component::kClearance)
      pair_components_.push_back(static_cast<int>(c));
  if (!ring_) return absl::OkStatus();
  // Each ring component's pairs, once every model's pairs are registered.
  ring_pairs_.assign(components_.size(), {});
  for (size_t c = 0; c < components_.size(); ++c) {
    const Component& k = components_[c];
    if (k.kind != Component::kRing) continue;
    for (int o : b.features().Neighbourhood(k.robot)) {
      if (o == k.robot || o == k.other) continue;
      auto it = pair_source.find(std::minmax(k.robot, o));
      if (it == pair_source.end()) {
        return absl::FailedPreconditionError(absl::StrFormat(
            "bundle: no model has the pair of robots %d and %d (the second ring of robot %d)",
            k.robot, o, k.other));
      }
      ring_pairs_[c].push_back(sources_[static_cast<size_t>(it->second)].first_component);
    }
  }
  return absl::OkStatus();
}

absl::Status Evaluator::StoreSupportVectorValues() {
  const ModelBundle& b = *bundle_;
  // The support-vector runs' scaled values, component-major, and the dense coefficients.
  const size_t pr = static_cast<size_t>(padded_runs_);
  values_.assign(components_.size() * pr, 0);
  max_abs_value_.assign(components_.size(), 0.0);  // for the fixed-point bound below
  // The runs' features are independent (approach features cost milliseconds a run): computed on
  // every core, each thread a contiguous range of runs, its own maxima, merged after.
  const int threads = std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1,
                                 std::max(1, std::min(8, runs_)));
  std::vector<std::vector<double>> max_abs(static_cast<size_t>(threads),
                                           std::vector<double>(components_.size(), 0.0));
  std::vector<int> bad_run(static_cast<size_t>(threads), -1);
  std::vector<double> bad_value(static_cast<size_t>(threads), 0.0);
  auto work = [&](int t) {
    PairScratch scratch;
    std::vector<Vec2> targets(static_cast<size_t>(robots_));
    std::vector<Parity> parities(static_cast<size_t>(robots_));
    std::vector<double> v(components_.size());
    const int first = static_cast<int>(static_cast<long>(runs_) * t / threads);
    const int last = static_cast<int>(static_cast<long>(runs_) * (t + 1) / threads);
    std::vector<double>& m = max_abs[static_cast<size_t>(t)];
    for (int r = first; r < last; ++r) {
      for (int j = 0; j < robots_; ++j) {
        targets[static_cast<size_t>(j)] = b.run_target(r, j);
        parities[static_cast<size_t>(j)] = b.run_parity(r, j);
      }
      ComponentValues(targets.data(), parities.data(), scratch, v.data());
      for (size_t c = 0; c < components_.size(); ++c) {
        const double units = std::nearbyint(v[c] * kUnits);  // == ServedFeature(v) * kUnits
        if (!(std::abs(units) <= 32767.0)) {
          bad_run[static_cast<size_t>(t)] = r;
          bad_value[static_cast<size_t>(t)] = v[c];
          return;
        }
        values_[ValueIndex(c, r)] = static_cast<std::int16_t>(units);
        m[c] = std::max(m[c], std::abs(units));
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& th : pool) th.join();
  for (int t = 0; t < threads; ++t) {  // the lowest run first: the same error whatever the cores
    if (bad_run[static_cast<size_t>(t)] >= 0) {
      return absl::FailedPreconditionError(
          absl::StrFormat("bundle: run %d: a scaled feature (%g) is outside [-2, 2]; the "
                          "bundle's scaling is broken",
                          bad_run[static_cast<size_t>(t)], bad_value[static_cast<size_t>(t)]));
    }
    for (size_t c = 0; c < components_.size(); ++c)
      max_abs_value_[c] = std::max(max_abs_value_[c], max_abs[static_cast<size_t>(t)][c]);
  }
  for (int i = 0; i < robots_; ++i) {
    if (models_[static_cast<size_t>(i)].has_support_vectors) active_.push_back(i);
  }
  // Variants' plans: which source a component belongs to, and the active models reading each
  // source (ascending, as active_).
  component_source_.assign(components_.size(), 0);
  for (size_t src = 0; src < sources_.size(); ++src) {
    for (int k = 0; k < sources_[src].components; ++k)
      component_source_[static_cast<size_t>(sources_[src].first_component + k)] =
          static_cast<int>(src);
  }
  robot_components_.assign(static_cast<size_t>(robots_), {});
  for (size_t c = 0; c < components_.size(); ++c) {
    const Component& k = components_[c];
    robot_components_[static_cast<size_t>(k.robot)].push_back(static_cast<int>(c));
    if (k.kind == Component::kClearance && k.other != k.robot)
      robot_components_[static_cast<size_t>(k.other)].push_back(static_cast<int>(c));
    if (k.kind != Component::kRing) continue;
    // A ring value moves with its robot's neighbours other than the model's own robot.
    for (int o : b.features().Neighbourhood(k.robot)) {
      if (o != k.robot && o != k.other)
        robot_components_[static_cast<size_t>(o)].push_back(static_cast<int>(c));
    }
  }
  source_models_.assign(sources_.size(), {});
  std::vector<char> read(sources_.size(), 0);
  for (int i : active_) {
    for (int src : models_[static_cast<size_t>(i)].sources) {
      source_models_[static_cast<size_t>(src)].push_back(i);
      if (!read[static_cast<size_t>(src)]) lone_need_.push_back(src);
      read[static_cast<size_t>(src)] = 1;
    }
  }

  return absl::OkStatus();
}

void Evaluator::ChooseFixedPointUnit() {
  // The fixed-point unit of D: the largest 2^-k (k <= 24 and even, in the scaled space) with
  // which the model with the most sources cannot overflow int32 for queries within 1.25 of the
  // scaled range; queries that could are evaluated in double (FitsFixedPoint).
  size_t max_sources = 1;
  for (const Model& m : models_) max_sources = std::max(max_sources, m.sources.size());
  double widest = 0.0;  // the largest D of a source for such queries, in squared quanta
  for (const Source& so : sources_) {
    double bound = 0.0;
    for (int k = 0; k < so.components; ++k) {
      const double reach =
          1.25 * kUnits + max_abs_value_[static_cast<size_t>(so.first_component + k)];
      bound += reach * reach;
    }
    widest = std::max(widest, bound);
  }
  d_limit_ = 2147483647.0 / static_cast<double>(max_sources) * (1.0 - 1e-5);  // fixed-point units
  int k = 24;
  while (k > 0 && widest * std::ldexp(kUnits2, k) > d_limit_) k -= 2;
  fixed_point_ = k >= 20;  // a unit of 2^-20 or finer keeps the sums' rounding below float's
  d_unit_ = std::ldexp(kUnits2, k);
  d_root_unit_ = static_cast<float>(std::ldexp(1.0 / kUnits, k / 2));
}

absl::Status Evaluator::StoreCoefficients() {
  const ModelBundle& b = *bundle_;
  const size_t pr = static_cast<size_t>(padded_runs_);
  // Coefficients: a dense row per model first (a run that is a support vector twice has the sum),
  // then each model's two most common values, and per block the masks and the list of the rest.
  const int blocks = padded_runs_ / kB;
  std::vector<float> dense(static_cast<size_t>(robots_) * pr, 0.0f);
  for (int i = 0; i < robots_; ++i) {
    const RbfSvm& svm = b.model(i).svm;
    float* row = dense.data() + static_cast<size_t>(i) * pr;  // (no runs: empty, not indexed)
    for (size_t j = 0; j < svm.sv_rows.size(); ++j)
      row[svm.sv_rows[j]] += static_cast<float>(svm.coef[j]);
    std::map<float, int> count;
    for (size_t r = 0; r < pr; ++r) {
      if (row[r] != 0.0f) ++count[row[r]];
    }
    Model& m = models_[static_cast<size_t>(i)];
    int best_pos = 0, best_neg = 0;
    for (const auto& [value, n] : count) {
      if (value > 0 && n > best_pos) best_pos = n, m.pos_value = value;
      if (value < 0 && n > best_neg) best_neg = n, m.neg_value = value;
    }
    // 2^(scale * s) = exp(-gamma * D) for s in fixed-point units; split as ModelArgs says.
    m.neg_gamma_fixed = m.neg_gamma / d_unit_;
    m.offsets.clear();
    for (int src : m.sources) m.offsets.push_back(src * kB);
    const double scale = m.neg_gamma_fixed * 1.4426950408889634;  // log2(e)
    m.scale_hi = static_cast<float>(scale);
    m.scale_lo = static_cast<float>(scale - static_cast<double>(m.scale_hi));
  }
  coef_blocks_.assign(static_cast<size_t>(blocks) * static_cast<size_t>(robots_), CoefBlock{});
  other_coefs_.clear();
  for (int blk = 0; blk < blocks; ++blk) {
    for (int i = 0; i < robots_; ++i) {
      if (other_coefs_.size() > size_t{0xFFFF0000u}) {
        return absl::FailedPreconditionError(
            "bundle: too many distinct coefficients for the evaluator's 32-bit index");
      }
      const Model& m = models_[static_cast<size_t>(i)];
      const float* row = dense.data() + static_cast<size_t>(i) * pr + static_cast<size_t>(blk) * kB;
      CoefBlock& cb = coef_blocks_[static_cast<size_t>(blk) * static_cast<size_t>(robots_) +
                                   static_cast<size_t>(i)];
      cb.first_other = static_cast<std::uint32_t>(other_coefs_.size());
      for (int r = 0; r < kB; ++r) {
        const std::uint64_t bit = std::uint64_t{1} << r;
        if (row[r] == 0.0f) continue;
        if (row[r] == m.pos_value) {
          cb.pos |= bit;
        } else if (row[r] == m.neg_value) {
          cb.neg |= bit;
        } else {
          cb.other |= bit;
          other_coefs_.push_back(row[r]);
        }
      }
    }
  }
  other_coefs_.resize(other_coefs_.size() + 16, 0.0f);
  return absl::OkStatus();
}

absl::Status Evaluator::InitStacked() {
  stacked_ = true;
  // The MLP's loops of the evaluator's instruction set (the same bits with any of them), the
  // next lesser where the CPU lacks what the MLP's AVX-512 file is built for.
  mlp_kernel_ = MlpKernel::kPortable;
  if (isa_ == EvaluatorIsa::kAvx512 && MlpKernelAvailable(MlpKernel::kAvx512)) {
    mlp_kernel_ = MlpKernel::kAvx512;
  } else if (isa_ != EvaluatorIsa::kPortable && MlpKernelAvailable(MlpKernel::kAvx2)) {
    mlp_kernel_ = MlpKernel::kAvx2;
  }
  const ModelBundle& b = *bundle_;
  const FeatureBuilder& fb = b.features();
  const PooledNeighbourhoods& pool = *fb.pooled_rows();  // InitFeatures checked CheckStacked()
  const Mlp& mlp = *fb.stacked_mlp();
  const size_t slots = pool.robots().size();
  const size_t dim = static_cast<size_t>(pool.dimension());
  stacked_readers_.assign(static_cast<size_t>(robots_), {});
  for (size_t k = 0; k < slots; ++k) {
    for (int j : pool.Reads(k))
      stacked_readers_[static_cast<size_t>(j)].push_back(static_cast<int>(k));
  }
  // Every stored run's logits (the same bits as a row computed alone, ModelBundle's way).
  std::vector<float> logits(static_cast<size_t>(runs_) * slots);
  PooledNeighbourhoods::Scratch scratch;
  pool.Prepare(scratch);
  std::vector<double> rows(slots * dim);
  std::vector<float> inputs(rows.size()), activations;
  std::vector<Vec2> targets(static_cast<size_t>(robots_));
  std::vector<Parity> parities(static_cast<size_t>(robots_));
  for (int r = 0; r < runs_; ++r) {
    for (int j = 0; j < robots_; ++j) {
      targets[static_cast<size_t>(j)] = b.run_target(r, j);
      parities[static_cast<size_t>(j)] = b.run_parity(r, j);
    }
    pool.RunRows(targets.data(), parities.data(), scratch, rows.data());
    mlp.LogitsOfDoubleRows(mlp_kernel_, rows.data(), slots, inputs.data(),
                           &logits[static_cast<size_t>(r) * slots], activations);
  }
  stacked_models_.resize(static_cast<size_t>(robots_));
  for (int i = 0; i < robots_; ++i) {
    const RobotModel& m = b.model(i);
    if (m.svm.dimension != 1) {
      return absl::InternalError(
          absl::StrFormat("robot %d: a stacked model has %d features, not 1", i, m.svm.dimension));
    }
    StackedModel& out = stacked_models_[static_cast<size_t>(i)];
    out.svm = &m.svm;
    out.min = m.scaling.min[0];
    out.span = m.scaling.max[0] - m.scaling.min[0];
    const size_t k = static_cast<size_t>(fb.StackedSlot(i));
    for (int run : m.svm.sv_rows) {
      const double v = FeatureBuilder::StackedValue(logits[static_cast<size_t>(run) * slots + k]);
      out.sv.push_back(ServedFeature(MinMaxScale(v, out.min, out.span)));
    }
  }
  return absl::OkStatus();
}

double Evaluator::StackedDecision(int robot, float logit) const {
  const StackedModel& m = stacked_models_[static_cast<size_t>(robot)];
  const double x = MinMaxScale(FeatureBuilder::StackedValue(logit), m.min, m.span);
  return DecisionValue(*m.svm, m.sv.data(), &x);
}

struct Evaluator::StackedJob {
  const Evaluator* evaluator;
  const Vec2* targets;
  const Parity* parity;
  WorkspaceBuffers* ws;
  double* out;
  int parts;
  int step;
};

void Evaluator::StackedStep(const StackedJob& job, int part) const {
  if (part >= job.parts) return;
  const FeatureBuilder& fb = bundle_->features();
  const PooledNeighbourhoods& pool = *fb.pooled_rows();
  WorkspaceBuffers& ws = *job.ws;
  auto range = [&](int n, int& first, int& last) {
    first = static_cast<int>(static_cast<long>(n) * part / job.parts);
    last = static_cast<int>(static_cast<long>(n) * (part + 1) / job.parts);
  };
  int first = 0, last = 0;
  if (job.step == 0) {
    range(pool.robot_count(), first, last);
    pool.PathsPart(job.targets, job.parity, first, last, ws.stacked_scratch);
    return;
  }
  if (job.step == 1) {
    range(pool.pair_count(), first, last);
    pool.PairsPart(first, last, ws.stacked_scratch);
    return;
  }
  range(static_cast<int>(pool.robots().size()), first, last);
  if (first == last) return;
  const size_t dim = static_cast<size_t>(pool.dimension());
  const size_t f = static_cast<size_t>(first), n = static_cast<size_t>(last - first);
  pool.RowsPart(job.targets, job.parity, first, last, ws.stacked_scratch,
                &ws.stacked_rows[f * dim]);
  fb.stacked_mlp()->LogitsOfDoubleRows(mlp_kernel_, &ws.stacked_rows[f * dim], n,
                                       &ws.stacked_inputs[f * dim], &ws.stacked_logits[f],
                                       ws.stacked_mlp[static_cast<size_t>(part)]);
  for (size_t k = f; k < f + n; ++k) {
    const int robot = pool.robots()[k];
    job.out[robot] = StackedDecision(robot, ws.stacked_logits[k]);
  }
}

void Evaluator::StackedQuery(const Vec2* targets, const Parity* parity, WorkspaceBuffers& ws,
                             double* out) const {
  StackedJob job{this, targets, parity, &ws, out, ws.threads, 0};
  for (job.step = 0; job.step < 3; ++job.step) {
    if (job.parts > 1 && helpers_ && helpers_->TryBegin()) {
      helpers_->Run(
          [](void* arg, int k) {
            const auto* j = static_cast<const StackedJob*>(arg);
            j->evaluator->StackedStep(*j, k);
          },
          &job);
    } else {
      for (int k = 0; k < job.parts; ++k) StackedStep(job, k);
    }
  }
}

void Evaluator::EvaluateStacked(const Vec2* targets, const Parity* parity, int count,
                                WorkspaceBuffers& ws, double* out) const {
  const size_t nr = static_cast<size_t>(robots_);
  for (int c = 0; c < count; ++c) {
    const size_t o = static_cast<size_t>(c) * nr;
    StackedQuery(targets + o, parity + o, ws, out + o);
  }
}

void Evaluator::EvaluateStackedVariants(const Vec2* reference_targets,
                                        const Parity* reference_parity,
                                        const double* reference_values, const Vec2* targets,
                                        const Parity* parity, int count, WorkspaceBuffers& ws,
                                        double* out) const {
  const FeatureBuilder& fb = bundle_->features();
  const PooledNeighbourhoods& pool = *fb.pooled_rows();
  const size_t dim = static_cast<size_t>(pool.dimension());
  const size_t nr = static_cast<size_t>(robots_);
  for (int c = 0; c < count; ++c) {
    const size_t o = static_cast<size_t>(c) * nr;
    const Vec2* t = targets + o;
    const Parity* p = parity + o;
    std::copy(reference_values, reference_values + nr, out + o);
    // The slots whose rows read a robot that moved or changed parity (the approach features
    // take the pose of its parity).
    size_t n = 0;
    for (size_t j = 0; j < nr; ++j) {
      const bool moved = t[j].x != reference_targets[j].x || t[j].y != reference_targets[j].y ||
                         p[j] != reference_parity[j];
      if (!moved) continue;
      for (int k : stacked_readers_[j]) {
        if (ws.stacked_mark[static_cast<size_t>(k)]) continue;
        ws.stacked_mark[static_cast<size_t>(k)] = 1;
        ws.stacked_slots[n++] = k;
      }
    }
    // Each such row alone (the bits of a whole run's), their logits in one batch.
    for (size_t r = 0; r < n; ++r) {
      const size_t k = static_cast<size_t>(ws.stacked_slots[r]);
      ws.stacked_mark[k] = 0;
      pool.Row(k, t, p, ws.stacked_scratch, &ws.stacked_rows[r * dim]);
    }
    if (n == 0) continue;
    fb.stacked_mlp()->LogitsOfDoubleRows(mlp_kernel_, ws.stacked_rows.data(), n,
                                         ws.stacked_inputs.data(), ws.stacked_logits.data(),
                                         ws.stacked_mlp[0]);
    for (size_t r = 0; r < n; ++r) {
      const int robot = pool.robots()[static_cast<size_t>(ws.stacked_slots[r])];
      out[o + static_cast<size_t>(robot)] = StackedDecision(robot, ws.stacked_logits[r]);
    }
  }
}

std::unique_ptr<WorkspaceBuffers> Evaluator::NewWorkspace(int max_batch) const {
  auto ws = std::make_unique<WorkspaceBuffers>();
  ws->max_batch = std::max(1, max_batch);
  ws->max_threads = ws->threads = 1 + (helpers_ ? helpers_->size() : 0);
  if (stacked_) {
    const PooledNeighbourhoods& pool = *bundle_->features().pooled_rows();
    const size_t slots = pool.robots().size();
    pool.Prepare(ws->stacked_scratch);
    ws->stacked_rows.assign(slots * static_cast<size_t>(pool.dimension()), 0.0);
    ws->stacked_inputs.assign(ws->stacked_rows.size(), 0.0f);
    ws->stacked_logits.assign(slots, 0.0f);
    // Each thread's activations, for as many rows as a query has (no allocation per query).
    ws->stacked_mlp.assign(
        static_cast<size_t>(ws->max_threads),
        std::vector<float>(bundle_->features().stacked_mlp()->ScratchFloats(slots)));
    ws->stacked_slots.assign(slots, 0);
    ws->stacked_mark.assign(slots, 0);
    return ws;
  }
  const size_t t = static_cast<size_t>(ws->max_threads);
  ws->query.assign(static_cast<size_t>(ws->max_batch) * components_.size(), 0.0);
  // As many candidates together as keep their D buffers within ~512 KB of L2.
  const size_t d_bytes = sources_.size() * kB * sizeof(std::int32_t);
  ws->group =
      static_cast<int>(std::clamp<size_t>(512 * 1024 / std::max<size_t>(d_bytes, 1), 1, kMaxGroup));
  ws->group = std::min(ws->group, ws->max_batch);
  ws->d.assign(t * static_cast<size_t>(ws->group) * sources_.size() * kB, 0);
  ws->exact_d.assign(sources_.size() * kB, 0.0);
  ws->exact.assign(static_cast<size_t>(ws->max_batch), 0);
  ws->acc.assign(static_cast<size_t>(Chunks()) * static_cast<size_t>(ws->max_batch) *
                     static_cast<size_t>(robots_),
                 0.0);
  ws->helper_scratch.resize(t - 1);
  const size_t b = static_cast<size_t>(ws->max_batch);
  ws->copy_from.assign(b * static_cast<size_t>(robots_), 0);
  ws->todo.assign(b * static_cast<size_t>(robots_), 0);
  ws->todo_count.assign(b, 0);
  ws->need.assign(b * sources_.size(), 0);
  ws->need_count.assign(b, 0);
  ws->mark.assign(sources_.size(), 0);
  ws->changed.assign(sources_.size(), 0);
  ws->touched.assign(static_cast<size_t>(robots_), 0);
  ws->group_need.assign(b * sources_.size(), 0);
  ws->group_need_mask.assign(b * sources_.size(), 0);
  ws->group_need_count.assign(b, 0);
  ws->group_todo.assign(b * static_cast<size_t>(robots_), 0);
  ws->group_todo_mask.assign(b * static_cast<size_t>(robots_), 0);
  ws->group_todo_count.assign(b, 0);
  ws->model_mark.assign(static_cast<size_t>(robots_), 0);
  return ws;
}

void Evaluator::ComponentValues(const Vec2* targets, const Parity* parity, PairScratch& scratch,
                                double* out) const {
  const FeatureBuilder& fb = bundle_->features();
  if (approach_) {
    if (ring_) scratch.raw.resize(components_.size());
    scratch.NextQuery();
    ApproachValues(targets, parity, 0, static_cast<int>(pair_components_.size()), scratch,
                   scratch.raw.data(), out);
  } else if (pair_features_) {
    scratch.arms.resize(static_cast<size_t>(robots_));
    for (int j = 0; j < robots_; ++j)
      scratch.arms[static_cast<size_t>(j)] = fb.TargetBetaArm(j, targets[j], parity[j]);
    for (int c : pair_components_) {
      const Component& k = components_[static_cast<size_t>(c)];
      out[c] = ComponentValue(k, targets, parity, scratch.arms[static_cast<size_t>(k.robot)],
                              scratch.arms[static_cast<size_t>(k.other)]);
    }
  }
  RobotValues(targets, parity, out);
  if (ring_) RingValues(scratch.raw.data(), out);
}

void Evaluator::RobotValues(const Vec2* targets, const Parity* parity, double* out) const {
  for (size_t c = 0; c < components_.size(); ++c) {
    const Component& k = components_[c];
    if (k.kind == Component::kX || k.kind == Component::kY || k.kind == Component::kParity)
      out[c] = ComponentValue(k, targets, parity, std::nullopt, std::nullopt);
  }
}

void Evaluator::ApproachValues(const Vec2* targets, const Parity* parity, int first, int last,
                               PairScratch& scratch, double* raw, double* out) const {
  const FeatureBuilder& fb = bundle_->features();
  const size_t n = static_cast<size_t>(robots_);
  if (scratch.paths.size() != n) {
    scratch.paths.resize(n);
    scratch.path_stamp.assign(n, 0);
  }
  auto path = [&](int j) -> const FeatureBuilder::FreePath& {
    const size_t jj = static_cast<size_t>(j);
    if (scratch.path_stamp[jj] != scratch.stamp) {
      fb.ApproachPathInto(j, targets[j], parity[j], scratch.paths[jj]);
      scratch.path_stamp[jj] = scratch.stamp;
    }
    return scratch.paths[jj];
  };
  for (int p = first; p < last; ++p) {
    const size_t c = static_cast<size_t>(pair_components_[static_cast<size_t>(p)]);
    const Component& k = components_[c];
    // The same value as FeatureBuilder::PairFeature (lower id first), each path made once.
    const double v = fb.ClippedApproach(path(k.robot), path(k.other));
    if (ring_) raw[c] = v;
    out[c] = MinMaxScale(v, k.min, k.span);
  }
}

void Evaluator::SharedApproachQuery(const Vec2* targets, const Parity* parity, WorkspaceBuffers& ws,
                                    double* out) const {
  if (ring_) ws.pair_scratch.raw.resize(components_.size());
  const int pairs = static_cast<int>(pair_components_.size());
  // Chunks of contiguous pairs, each taken by whichever thread is free. A thread makes the
  // paths of its chunks' robots, so a robot whose pairs fall in two threads' chunks has its path
  // made twice. With one helper (two threads) the caller takes the chunks from the front and the
  // helper from the back, so that each one's chunks are contiguous and only the robots where they
  // meet are made twice; with two or more helpers (all of them run the job, whatever ws.threads)
  // the chunks are taken in turn (which made the robots at the edges of half the chunks twice:
  // about 1.5x the paths' work in all, with two threads).
  struct Args {
    const Evaluator* self;
    const Vec2* targets;
    const Parity* parity;
    WorkspaceBuffers* ws;
    double* out;
    int pairs, chunks;
    bool two_ended;
    std::atomic<int> next{0};
  } args{this, targets, parity, &ws, out, pairs, 0, helpers_->size() == 1};
  // Two ends balance without cost, so smaller chunks: a slow core takes fewer.
  args.chunks = args.two_ended ? 16 : 4 * ws.threads;
  auto part = [](void* a, int k) {
    Args& x = *static_cast<Args*>(a);
    PairScratch& s = k == 0 ? x.ws->pair_scratch : x.ws->helper_scratch[static_cast<size_t>(k - 1)];
    s.NextQuery();
    for (int taken = x.next.fetch_add(1, std::memory_order_relaxed), mine = 0; taken < x.chunks;
         taken = x.next.fetch_add(1, std::memory_order_relaxed), ++mine) {
      // Two ends: the caller's chunks are 0, 1, ..., the helper's chunks - 1, chunks - 2, ...;
      // the chunks taken in all never exceed `chunks`, so the two never meet on one chunk.
      const int ch = !x.two_ended ? taken : (k == 0 ? mine : x.chunks - 1 - mine);
      x.self->ApproachValues(x.targets, x.parity, x.pairs * ch / x.chunks,
                             x.pairs * (ch + 1) / x.chunks, s, x.ws->pair_scratch.raw.data(),
                             x.out);
    }
  };
  helpers_->Run(part, &args);
  RobotValues(targets, parity, out);
  if (ring_) RingValues(ws.pair_scratch.raw.data(), out);
}

void Evaluator::RingValues(const double* raw, double* out) const {
  const double clip = bundle_->features().options().clearance_clip_mm;
  for (size_t c = 0; c < components_.size(); ++c) {
    const Component& k = components_[c];
    if (k.kind != Component::kRing) continue;
    // FeatureBuilder::RingFeature's minimum over the same pair values.
    double ring = clip;
    for (int p : ring_pairs_[c]) ring = std::min(ring, raw[static_cast<size_t>(p)]);
    out[c] = MinMaxScale(ring, k.min, k.span);
  }
}

double Evaluator::ComponentValue(const Component& k, const Vec2* targets, const Parity* parity,
                                 const std::optional<Segment>& arm,
                                 const std::optional<Segment>& other_arm) const {
  const FeatureBuilder& fb = bundle_->features();
  switch (k.kind) {
    case Component::kX:
      return MinMaxScale(targets[k.robot].x, k.min, k.span);
    case Component::kY:
      return MinMaxScale(targets[k.robot].y, k.min, k.span);
    case Component::kParity:
      return fb.encoding().Value(parity[k.robot]);
    case Component::kRing:
      return MinMaxScale(fb.RingFeature(k.robot, k.other, targets, parity), k.min, k.span);
    case Component::kClearance:
      break;
  }
  if (approach_)
    return MinMaxScale(fb.PairFeature(k.robot, k.other, targets, parity), k.min, k.span);
  return MinMaxScale(fb.ClippedClearance(arm, other_arm), k.min, k.span);
}

bool Evaluator::ScaleVariant(const Vec2* reference_targets, const Parity* reference_parity,
                             const double* q0, bool reference_fits, const Vec2* targets,
                             const Parity* parity, WorkspaceBuffers& ws, double* q) const {
  // A variant moves a few robots: the reference's scaled query with the components of the moved
  // robots computed again, by the same expressions as ScaleQuery (the same bits).
  const FeatureBuilder& fb = bundle_->features();
  std::copy(q0, q0 + components_.size(), q);
  std::fill(ws.mark.begin(), ws.mark.end(), 0);  // PlanBatch leaves its marks
  int nchanged = 0;
  for (int j = 0; j < robots_; ++j) {
    if (targets[j].x == reference_targets[j].x && targets[j].y == reference_targets[j].y &&
        parity[j] == reference_parity[j])
      continue;
    for (int c : robot_components_[static_cast<size_t>(j)]) {
      const Component& k = components_[static_cast<size_t>(c)];
      q[c] = (k.kind == Component::kClearance && !approach_
                  ? ComponentValue(k, targets, parity,
                                   fb.TargetBetaArm(k.robot, targets[k.robot], parity[k.robot]),
                                   fb.TargetBetaArm(k.other, targets[k.other], parity[k.other]))
                  : ComponentValue(k, targets, parity, std::nullopt, std::nullopt)) *
             kUnits;
      const int src = component_source_[static_cast<size_t>(c)];
      if (!ws.mark[static_cast<size_t>(src)]) {
        ws.mark[static_cast<size_t>(src)] = 1;
        ws.changed[static_cast<size_t>(nchanged++)] = src;
      }
    }
  }
  // Whether it fits the fixed point: the reference's sources did, so only the changed ones are
  // checked (FitsFixedPoint's bound, source by source).
  bool fits = reference_fits && fixed_point_;
  for (int k = 0; k < nchanged; ++k) {
    const int src = ws.changed[static_cast<size_t>(k)];
    ws.mark[static_cast<size_t>(src)] = 0;
    if (fits && !SourceFits(sources_[static_cast<size_t>(src)], q)) fits = false;
  }
  return reference_fits ? fits : FitsFixedPoint(q);
}

bool Evaluator::SourceFits(const Source& so, const double* q) const {
  // The largest D the source can give over the stored runs (d_limit_ leaves room for rounding).
  double bound = 0.0;
  for (int k = 0; k < so.components; ++k) {
    const size_t c = static_cast<size_t>(so.first_component + k);
    const double reach = std::abs(q[c]) + max_abs_value_[c];
    bound += reach * reach;
  }
  return bound <= d_limit_ / d_unit_;  // false for NaN
}

void Evaluator::ScaleQuery(const Vec2* targets, const Parity* parity, WorkspaceBuffers& ws,
                           double* q) const {
  // The query is not rounded: the values FeatureBuilder::Scale gives, in units of the quantum.
  if (approach_ && helpers_ && ws.threads > 1 && helpers_->TryBegin()) {
    SharedApproachQuery(targets, parity, ws, q);
  } else {
    ComponentValues(targets, parity, ws.pair_scratch, q);
  }
  for (size_t c = 0; c < components_.size(); ++c) q[c] *= kUnits;
}

void Evaluator::ModelBlocks(const Model& m, int count, const std::int32_t* const* bases,
                            const CoefBlock& cb, double* const* out) const {
  const ModelArgs args = Args(m, cb);
  if (args.ns <= 64 && isa_ == EvaluatorIsa::kAvx512)
    return ModelBlocksAvx512(args, count, bases, out);
  if (args.ns <= 64 && isa_ == EvaluatorIsa::kAvx2) return ModelBlocksAvx2(args, count, bases, out);
  ModelBlocksPortable(args, count, bases, out);
}

ModelArgs Evaluator::Args(const Model& m, const CoefBlock& cb) const {
  return {m.offsets.data(),
          static_cast<int>(m.offsets.size()),
          &cb,
          other_coefs_.data(),
          m.pos_value,
          m.neg_value,
          m.scale_hi,
          m.scale_lo,
          m.neg_gamma_fixed};
}

bool Evaluator::ModelPair(const Model& m0, const Model& m1, const std::int32_t* base0,
                          const std::int32_t* base1, const CoefBlock& cb0, const CoefBlock& cb1,
                          double* out0, double* out1) const {
  if (isa_ == EvaluatorIsa::kPortable || m0.offsets.size() != m1.offsets.size() ||
      m0.offsets.size() > 64)
    return false;
  if (isa_ == EvaluatorIsa::kAvx512) {
    ModelPairAvx512(Args(m0, cb0), Args(m1, cb1), base0, base1, out0, out1);
  } else {
    ModelPairAvx2(Args(m0, cb0), Args(m1, cb1), base0, base1, out0, out1);
  }
  return true;
}

bool Evaluator::FitsFixedPoint(const double* q) const {
  if (!fixed_point_) return false;
  for (const Source& so : sources_)
    if (!SourceFits(so, q)) return false;
  return true;
}

void Evaluator::EvaluateExactly(const double* q, WorkspaceBuffers& ws, double* out) const {
  std::fill(out, out + robots_, 0.0);
  double* d = ws.exact_d.data();
  const size_t nr = static_cast<size_t>(robots_);
  for (int b = 0; b < padded_runs_ / kB; ++b) {
    const std::int16_t* values = &values_[ValueIndex(0, b * kB)];
    for (size_t src = 0; src < sources_.size(); ++src) {
      const size_t c0 = static_cast<size_t>(sources_[src].first_component);
      SourceBlockExact(values + c0 * kB, sources_[src].components, q + c0, d + src * kB);
    }
    for (int i : active_) {
      const Model& m = models_[static_cast<size_t>(i)];
      const CoefBlock& cb = coef_blocks_[static_cast<size_t>(b) * nr + static_cast<size_t>(i)];
      const float* others = other_coefs_.data() + cb.first_other;
      double sum = 0.0;
      for (int r = 0; r < kB; ++r) {
        const float coef = CoefAt(cb, r, m.pos_value, m.neg_value, others);
        if (coef == 0.0f) continue;
        double s = 0.0;
        for (int src : m.sources) s += d[static_cast<size_t>(src) * kB + static_cast<size_t>(r)];
        sum += static_cast<double>(coef) * std::exp(s * m.neg_gamma);
      }
      out[i] += sum;
    }
  }
  for (size_t i = 0; i < nr; ++i) out[i] -= models_[i].rho;
}

void Evaluator::PlanBatch(int count, WorkspaceBuffers& ws) const {
  const size_t nc = components_.size();
  const size_t nr = static_cast<size_t>(robots_);
  const size_t ns = sources_.size();
  if (count == 1 && !ws.exact[0] && !ws.known_first) {
    // A lone query computes every active model, so its plan is the same every time (the lists
    // below would give it; made at load: ~12 us of a 1 ms query on two threads).
    std::fill_n(ws.copy_from.begin(), nr, 0);
    std::copy(active_.begin(), active_.end(), ws.todo.begin());
    std::copy(active_.begin(), active_.end(), ws.group_todo.begin());
    std::copy(lone_need_.begin(), lone_need_.end(), ws.need.begin());
    std::copy(lone_need_.begin(), lone_need_.end(), ws.group_need.begin());
    ws.todo_count[0] = ws.group_todo_count[0] = static_cast<int>(active_.size());
    ws.need_count[0] = ws.group_need_count[0] = static_cast<int>(lone_need_.size());
    std::fill_n(ws.group_todo_mask.begin(), active_.size(), std::uint8_t{1});
    std::fill_n(ws.group_need_mask.begin(), lone_need_.size(), std::uint8_t{1});
    return;
  }
  auto same = [&](int a, int b, const Model& m) {
    const double* qa = &ws.query[static_cast<size_t>(a) * nc];
    const double* qb = &ws.query[static_cast<size_t>(b) * nc];
    for (int src : m.sources) {
      const Source& so = sources_[static_cast<size_t>(src)];
      for (int k = 0; k < so.components; ++k) {
        const size_t c = static_cast<size_t>(so.first_component + k);
        if (qa[c] != qb[c]) return false;
      }
    }
    return true;
  };
  for (int c = 0; c < count; ++c) {
    int* copy = &ws.copy_from[static_cast<size_t>(c) * nr];
    int* todo = &ws.todo[static_cast<size_t>(c) * nr];
    int* need = &ws.need[static_cast<size_t>(c) * ns];
    int nt = 0, nn = 0;
    std::fill(ws.mark.begin(), ws.mark.end(), 0);
    if (ws.exact[static_cast<size_t>(c)] || (c == 0 && ws.known_first)) {
      // All of it in EvaluateExactly, or known.
      for (int i : active_) copy[i] = c;
      ws.todo_count[static_cast<size_t>(c)] = 0;
      ws.need_count[static_cast<size_t>(c)] = 0;
      continue;
    }
    // The models to plan: every active one, or for a variant of a known reference only those
    // reading a component that differs from the reference's (the others copy slot 0, as
    // same(c, 0, m) would find), so that a variant's plan costs its changed components.
    const int* models = active_.data();
    int nmodels = static_cast<int>(active_.size());
    bool vs_reference = c > 0 && !ws.exact[0];
    if (vs_reference && ws.known_first) {
      const double* q0 = ws.query.data();
      const double* qc = &ws.query[static_cast<size_t>(c) * nc];
      int nchanged = 0;
      for (size_t k = 0; k < nc; ++k) {
        if (qc[k] == q0[k]) continue;
        const int src = component_source_[k];
        if (ws.mark[static_cast<size_t>(src)]) continue;
        ws.mark[static_cast<size_t>(src)] = 1;
        ws.changed[static_cast<size_t>(nchanged++)] = src;
      }
      for (int i : active_) copy[i] = 0;
      nmodels = 0;
      for (int k = 0; k < nchanged; ++k) {
        for (int i : source_models_[static_cast<size_t>(ws.changed[static_cast<size_t>(k)])]) {
          if (copy[i] == c) continue;
          copy[i] = c;
          ws.touched[static_cast<size_t>(nmodels++)] = i;
        }
      }
      std::sort(ws.touched.begin(), ws.touched.begin() + nmodels);
      std::fill(ws.mark.begin(), ws.mark.end(), 0);
      models = ws.touched.data();
      vs_reference = false;
    }
    for (int k = 0; k < nmodels; ++k) {
      const int i = models[k];
      const Model& m = models_[static_cast<size_t>(i)];
      int from = c;
      if (vs_reference && same(c, 0, m)) {
        from = ws.copy_from[static_cast<size_t>(i)];
      } else if (c > 1 && !ws.exact[static_cast<size_t>(c - 1)] && same(c, c - 1, m)) {
        from = ws.copy_from[static_cast<size_t>(c - 1) * nr + static_cast<size_t>(i)];
      }
      copy[i] = from;
      if (from != c) continue;
      todo[nt++] = i;
      for (int src : m.sources) {
        if (!ws.mark[static_cast<size_t>(src)]) {
          ws.mark[static_cast<size_t>(src)] = 1;
          need[nn++] = src;
        }
      }
    }
    ws.todo_count[static_cast<size_t>(c)] = nt;
    ws.need_count[static_cast<size_t>(c)] = nn;
  }
  // The groups' unions of those lists, with the mask of the candidates that need each entry.
  const int gs = ws.group;
  for (int g = 0; g * gs < count; ++g) {
    const int c0 = g * gs, n = std::min(gs, count - c0);
    std::fill(ws.mark.begin(), ws.mark.end(), 0);
    std::fill(ws.model_mark.begin(), ws.model_mark.end(), 0);
    int* need = &ws.group_need[static_cast<size_t>(g) * ns];
    int* todo = &ws.group_todo[static_cast<size_t>(g) * nr];
    int nn = 0, nt = 0;
    for (int j = 0; j < n; ++j) {
      const size_t c = static_cast<size_t>(c0 + j);
      const std::uint8_t bit = static_cast<std::uint8_t>(1u << j);
      for (int k = 0; k < ws.need_count[c]; ++k) {
        const int src = ws.need[c * ns + static_cast<size_t>(k)];
        if (ws.mark[static_cast<size_t>(src)] == 0) need[nn++] = src;
        ws.mark[static_cast<size_t>(src)] |= bit;
      }
      for (int k = 0; k < ws.todo_count[c]; ++k) {
        const int i = ws.todo[c * nr + static_cast<size_t>(k)];
        if (ws.model_mark[static_cast<size_t>(i)] == 0) todo[nt++] = i;
        ws.model_mark[static_cast<size_t>(i)] |= bit;
      }
    }
    for (int k = 0; k < nn; ++k)
      ws.group_need_mask[static_cast<size_t>(g) * ns + static_cast<size_t>(k)] =
          ws.mark[static_cast<size_t>(need[k])];
    for (int k = 0; k < nt; ++k)
      ws.group_todo_mask[static_cast<size_t>(g) * nr + static_cast<size_t>(k)] =
          ws.model_mark[static_cast<size_t>(todo[k])];
    ws.group_need_count[static_cast<size_t>(g)] = nn;
    ws.group_todo_count[static_cast<size_t>(g)] = nt;
  }
}

void Evaluator::RunBlocks(int block_begin, int block_end, int count, const WorkspaceBuffers& ws,
                          std::int32_t* d, double* acc) const {
  const size_t nc = components_.size();
  const size_t nr = static_cast<size_t>(robots_);
  const size_t ns = sources_.size();
  const size_t per_candidate = ns * kB;  // a candidate's D buffer
  const double* queries = ws.query.data();
  const int gs = ws.group;
  const size_t block_lines =
      nc * kB * sizeof(std::int16_t) / 64;  // a block's stored values, in cache lines
  // The model calls a block makes (the same in every block), over which the next block's values
  // are fetched, per_call lines each; and the source rows a block needs. A planner's variants
  // need a few sources a block (a move: the ~20 around the moved robot), so fetching the whole
  // next block would move every stored value for them (the bundle's size per batch); then only
  // the needed sources' rows of the next block are fetched. Fetching the whole next block is
  // prefetch_'s choice: it saved the D pass's wait for L3 on Zen 4 (one core 2.16 -> 1.69 ms)
  // and costs more than it saves on Zen 5 (docs/BENCHMARKS.md), so Create measures it.
  size_t calls = 0, needed = 0;
  if (gs == 1) {
    for (int c = 0; c < count; ++c) {
      calls += static_cast<size_t>(ws.todo_count[static_cast<size_t>(c)]);
      needed += static_cast<size_t>(ws.need_count[static_cast<size_t>(c)]);
    }
  } else {
    for (int g = 0; g * gs < count; ++g) {
      calls += static_cast<size_t>(ws.group_todo_count[static_cast<size_t>(g)]);
      needed += static_cast<size_t>(ws.group_need_count[static_cast<size_t>(g)]);
    }
  }
  const bool sparse = 2 * needed < ns;
  const size_t per_call = calls > 0 && !sparse && prefetch_ ? (block_lines + calls - 1) / calls : 0;
  auto prefetch_needed = [&](const char* next_block) {
    auto rows = [&](int src) {
      const Source& so = sources_[static_cast<size_t>(src)];
      const char* row =
          next_block + static_cast<size_t>(so.first_component) * kB * sizeof(std::int16_t);
      for (size_t line = 0;
           line < static_cast<size_t>(so.components) * kB * sizeof(std::int16_t) / 64; ++line)
        __builtin_prefetch(row + line * 64, 0, 2);
    };
    if (gs == 1) {
      for (int c = 0; c < count; ++c)
        for (int k = 0; k < ws.need_count[static_cast<size_t>(c)]; ++k)
          rows(ws.need[static_cast<size_t>(c) * ns + static_cast<size_t>(k)]);
    } else {
      for (int g = 0; g * gs < count; ++g)
        for (int k = 0; k < ws.group_need_count[static_cast<size_t>(g)]; ++k)
          rows(ws.group_need[static_cast<size_t>(g) * ns + static_cast<size_t>(k)]);
    }
  };
  for (int b = block_begin; b < block_end; ++b) {
    const std::int16_t* values = &values_[ValueIndex(0, b * kB)];  // this block: nc rows of kB
    const CoefBlock* coefs = &coef_blocks_[static_cast<size_t>(b) * nr];  // this block: nr models
    // Where prefetch_ says so, the next block's stored values (contiguous after this one's) are
    // fetched into L2 while this block's models run, spread over the model calls, so that its D
    // pass does not wait for them (Zen 4, one core, same run: a single query 2.16 -> 1.69 ms, a
    // planner's variants 4.88 -> 4.38 ms; random batches, whose D passes are a smaller part,
    // neither gain nor lose).
    const char* next =
        b + 1 < padded_runs_ / kB ? reinterpret_cast<const char*>(values + nc * kB) : nullptr;
    if (sparse && next != nullptr) prefetch_needed(next);
    size_t fetched = 0;
    auto prefetch = [&](size_t lines) {
      if (next == nullptr) return;
      for (const size_t end = std::min(fetched + lines, block_lines); fetched < end; ++fetched) {
        __builtin_prefetch(next + fetched * 64, 0, 2);
      }
    };
    if (gs == 1) {  // one candidate at a time: its own lists, no masks
      for (int c = 0; c < count; ++c) {
        const double* qc = queries + static_cast<size_t>(c) * nc;
        double* ac = acc + static_cast<size_t>(c) * nr;
        for (int k = 0; k < ws.need_count[static_cast<size_t>(c)]; ++k) {
          const size_t src =
              static_cast<size_t>(ws.need[static_cast<size_t>(c) * ns + static_cast<size_t>(k)]);
          const Source& so = sources_[src];
          const size_t first = static_cast<size_t>(so.first_component);
          const double* q1 = qc + first;
          std::int32_t* out1 = d + src * kB;
          SourceBlocks(isa_, values + first * kB, so.components, 1, &q1, d_root_unit_, &out1);
        }
        const std::int32_t* base = d;
        const int* todo = &ws.todo[static_cast<size_t>(c) * nr];
        const int nt = ws.todo_count[static_cast<size_t>(c)];
        for (int k = 0; k < nt; ++k) {
          const int i = todo[k];
          const Model& m = models_[static_cast<size_t>(i)];
          prefetch(per_call);
          if (k + 1 < nt && ModelPair(m, models_[static_cast<size_t>(todo[k + 1])], base, base,
                                      coefs[i], coefs[todo[k + 1]], ac + i, ac + todo[k + 1])) {
            ++k;
            prefetch(per_call);
            continue;
          }
          double* target1 = ac + i;
          ModelBlocks(m, 1, &base, coefs[i], &target1);
        }
      }
      continue;
    }
    for (int g = 0; g * gs < count; ++g) {
      const int c0 = g * gs;
      // D_s over the block: each source's squared distances, once for all the models using it,
      // for the group's candidates that need it (the stored values read once for all of them).
      const double* q[kMaxGroup];
      std::int32_t* out[kMaxGroup];
      for (int k = 0; k < ws.group_need_count[static_cast<size_t>(g)]; ++k) {
        const size_t src = static_cast<size_t>(
            ws.group_need[static_cast<size_t>(g) * ns + static_cast<size_t>(k)]);
        const unsigned mask =
            ws.group_need_mask[static_cast<size_t>(g) * ns + static_cast<size_t>(k)];
        const Source& so = sources_[src];
        const size_t first = static_cast<size_t>(so.first_component);
        int m = 0;
        for (unsigned rest = mask; rest != 0; rest &= rest - 1) {
          const int j = __builtin_ctz(rest);
          q[m] = queries + static_cast<size_t>(c0 + j) * nc + first;
          out[m++] = d + static_cast<size_t>(j) * per_candidate + src * kB;
        }
        SourceBlocks(isa_, values + first * kB, so.components, m, q, d_root_unit_, out);
      }
      // Every model: the sum of its sources' D, one exp, times the coefficient.
      const std::int32_t* bases[kMaxGroup];
      double* target[kMaxGroup];
      const int nt = ws.group_todo_count[static_cast<size_t>(g)];
      const int* todo = &ws.group_todo[static_cast<size_t>(g) * nr];
      const std::uint8_t* todo_mask = &ws.group_todo_mask[static_cast<size_t>(g) * nr];
      for (int k = 0; k < nt; ++k) {
        prefetch(per_call);
        const int i = todo[k];
        const unsigned mask = todo_mask[k];
        // Two models each needed by one candidate (a planner's variants): side by side.
        if (k + 1 < nt && (mask & (mask - 1)) == 0 &&
            (todo_mask[k + 1] & (todo_mask[k + 1] - 1)) == 0) {
          const int i1 = todo[k + 1];
          const int j0 = __builtin_ctz(mask), j1 = __builtin_ctz(todo_mask[k + 1]);
          if (ModelPair(models_[static_cast<size_t>(i)], models_[static_cast<size_t>(i1)],
                        d + static_cast<size_t>(j0) * per_candidate,
                        d + static_cast<size_t>(j1) * per_candidate, coefs[i], coefs[i1],
                        acc + static_cast<size_t>(c0 + j0) * nr + static_cast<size_t>(i),
                        acc + static_cast<size_t>(c0 + j1) * nr + static_cast<size_t>(i1))) {
            ++k;
            prefetch(per_call);
            continue;
          }
        }
        int m = 0;
        for (unsigned rest = mask; rest != 0; rest &= rest - 1) {
          const int j = __builtin_ctz(rest);
          bases[m] = d + static_cast<size_t>(j) * per_candidate;
          target[m++] = acc + static_cast<size_t>(c0 + j) * nr + static_cast<size_t>(i);
        }
        ModelBlocks(models_[static_cast<size_t>(i)], m, bases, coefs[i], target);
      }
    }
  }
}

void Evaluator::Evaluate(const Vec2* targets, const Parity* parity, int count, WorkspaceBuffers& ws,
                         double* out) const {
  if (stacked_) return EvaluateStacked(targets, parity, count, ws, out);
  const size_t nc = components_.size();
  const size_t nr = static_cast<size_t>(robots_);
  ws.known_first = false;
  for (int c = 0; c < count; ++c) {
    double* q = &ws.query[static_cast<size_t>(c) * nc];
    ScaleQuery(targets + static_cast<size_t>(c) * nr, parity + static_cast<size_t>(c) * nr, ws, q);
    ws.exact[static_cast<size_t>(c)] = FitsFixedPoint(q) ? 0 : 1;
  }
  Compute(count, ws, nullptr, out);
}

void Evaluator::EvaluateVariants(const Vec2* reference_targets, const Parity* reference_parity,
                                 const double* reference_values, const Vec2* targets,
                                 const Parity* parity, int count, WorkspaceBuffers& ws,
                                 double* out) const {
  if (stacked_) {
    return EvaluateStackedVariants(reference_targets, reference_parity, reference_values, targets,
                                   parity, count, ws, out);
  }
  const size_t nc = components_.size();
  const size_t nr = static_cast<size_t>(robots_);
  ws.known_first = true;
  ScaleQuery(reference_targets, reference_parity, ws, ws.query.data());
  ws.exact[0] = FitsFixedPoint(ws.query.data()) ? 0 : 1;
  for (int c = 0; c < count; ++c) {
    double* q = &ws.query[static_cast<size_t>(c + 1) * nc];
    const bool fits = ScaleVariant(reference_targets, reference_parity, ws.query.data(),
                                   ws.exact[0] == 0, targets + static_cast<size_t>(c) * nr,
                                   parity + static_cast<size_t>(c) * nr, ws, q);
    ws.exact[static_cast<size_t>(c + 1)] = fits ? 0 : 1;
  }
  Compute(count + 1, ws, reference_values, out);
}

void Evaluator::Compute(int count, WorkspaceBuffers& ws, const double* known, double* out) const {
  const size_t nc = components_.size();
  const size_t nr = static_cast<size_t>(robots_);
  const int first = known != nullptr ? 1 : 0;
  PlanBatch(count, ws);
  // The blocks are cut into chunks, largest first (ChunkBegin), taken in turn by whichever thread
  // is free (a helper that wakes late or a core that the machine slows takes fewer, and the small
  // last ones even out the ends); each chunk has its own sums, added in
  // chunk order at the end, so the result has the same bits whatever thread ran what, and
  // whatever the thread count.
  const int blocks = padded_runs_ / kB;
  const int chunks = Chunks();
  const size_t per_chunk_acc = static_cast<size_t>(ws.max_batch) * nr;
  int parts = 1;
  if (helpers_ && ws.threads > 1 && blocks > 1 && helpers_->TryBegin()) parts = ws.threads;
  // Only the sums of the models computed (the plans' todo lists) are zeroed, merged and read: a
  // planner's variants compute a few models each.
  auto for_each_sum = [&](auto&& f) {
    for (int c = 0; c < count; ++c) {
      const int* todo = &ws.todo[static_cast<size_t>(c) * nr];
      for (int k = 0; k < ws.todo_count[static_cast<size_t>(c)]; ++k)
        f(static_cast<size_t>(c) * nr + static_cast<size_t>(todo[k]));
    }
  };
  for (int ch = 0; ch < chunks; ++ch) {
    double* sums = ws.acc.data() + static_cast<size_t>(ch) * per_chunk_acc;
    for_each_sum([&](size_t e) { sums[e] = 0.0; });
  }
  struct Args {
    const Evaluator* self;
    WorkspaceBuffers* ws;
    int count, chunks;
    size_t per_chunk_acc;
    std::atomic<int> next{0};
  } args{this, &ws, count, chunks, per_chunk_acc};
  auto part = [](void* raw, int k) {
    Args& x = *static_cast<Args*>(raw);
    std::int32_t* d = x.ws->d.data() + static_cast<size_t>(k) * static_cast<size_t>(x.ws->group) *
                                           x.self->sources_.size() * kB;
    for (int ch = x.next.fetch_add(1, std::memory_order_relaxed); ch < x.chunks;
         ch = x.next.fetch_add(1, std::memory_order_relaxed)) {
      x.self->RunBlocks(x.self->ChunkBegin(ch), x.self->ChunkBegin(ch + 1), x.count, *x.ws, d,
                        x.ws->acc.data() + static_cast<size_t>(ch) * x.per_chunk_acc);
    }
  };
  if (parts > 1) {
    helpers_->Run(part, &args);
  } else {
    part(&args, 0);
  }
  // The chunks' sums, added into the first chunk's in chunk order (the same bits for any threads).
  double* total = ws.acc.data();
  for (int ch = 1; ch < chunks; ++ch) {
    const double* part_sums = ws.acc.data() + static_cast<size_t>(ch) * per_chunk_acc;
    for_each_sum([&](size_t e) { total[e] += part_sums[e]; });
  }
  for (int c = first; c < count; ++c) {
    double* dest = out + static_cast<size_t>(c - first) * nr;
    if (ws.exact[static_cast<size_t>(c)]) {
      EvaluateExactly(&ws.query[static_cast<size_t>(c) * nc], ws, dest);
      continue;
    }
    const int* copy = &ws.copy_from[static_cast<size_t>(c) * nr];
    for (size_t i = 0; i < nr; ++i) {
      // Models without support vectors are not in any plan: their sum is 0 in every candidate.
      if (!models_[i].has_support_vectors) {
        dest[i] = 0.0 - models_[i].rho;
        continue;
      }
      const size_t from = static_cast<size_t>(copy[i]);
      dest[i] = from == 0 && known != nullptr ? known[i] : total[from * nr + i] - models_[i].rho;
    }
  }
}

bool Evaluator::MeasurePrefetch() {
  const int blocks = padded_runs_ / kB;
  if (blocks < 2 || !fixed_point_) return false;
  // Stored run 0's own values as the query: a lone query's work, whatever the values.
  auto ws = NewWorkspace(1);
  for (size_t c = 0; c < components_.size(); ++c) ws->query[c] = values_[ValueIndex(c, 0)];
  if (!FitsFixedPoint(ws->query.data())) return false;
  PlanBatch(1, *ws);
  std::vector<double> seconds[2];
  for (int k = 0; k < 15; ++k) {
    const int on = k % 2;
    prefetch_ = on == 1;
    const auto t0 = std::chrono::steady_clock::now();
    RunBlocks(0, blocks, 1, *ws, ws->d.data(), ws->acc.data());
    const std::chrono::duration<double> dt = std::chrono::steady_clock::now() - t0;
    if (k > 0) seconds[on].push_back(dt.count());  // the first one warms the caches
  }
  for (auto& s : seconds) std::nth_element(s.begin(), s.begin() + 3, s.end());
  return seconds[1][3] < seconds[0][3];
}

int Evaluator::ChunkBegin(int ch) const {
  const long long blocks = padded_runs_ / kB;
  const long long c = Chunks();
  if (blocks <= c) return static_cast<int>(std::min<long long>(ch, blocks));  // a block each
  // Chunks 0..k-1 weigh sum_j (5c - 4j) = 5kc - 2k(k - 1) of 5c^2 - 2c(c - 1).
  const long long k = ch;
  return static_cast<int>(blocks * (5 * k * c - 2 * k * (k - 1)) / (5 * c * c - 2 * c * (c - 1)));
}

double Evaluator::Probability(int robot, double decision) const {
  return bundle_->model(robot).platt.Probability(decision);
}

}  // namespace astroconv::internal
