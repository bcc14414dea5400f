#include "core/fast_evaluator.h"

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <condition_variable>
#include <cmath>
#include <cstdlib>
#include <string>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include "absl/strings/str_format.h"
#include "core/internal/evaluator_avx512.h"

namespace astroconv {
namespace {

constexpr int kB = FastEvaluator::kBlockRuns;

static_assert(kB % 16 == 0, "blocks are processed 16 runs at a time");
#define AC_INLINE inline __attribute__((always_inline))

#if defined(__AVX2__) && defined(__FMA__)
// exp(z) for 4 lanes, z <= 0, relative error ~1e-11: z = n ln2 + r with |r| <= ln2 / 2
// (Cody-Waite split of ln2), exp(r) by its Taylor series to degree 9 (remainder < 8e-12),
// 2^n put into the exponent bits. Below -700 (exp < 1e-304: nothing to any sum) z is clamped.
AC_INLINE __m256d Exp4(__m256d z) {
  z = _mm256_max_pd(z, _mm256_set1_pd(-700.0));
  const __m256d shifter = _mm256_set1_pd(6755399441055744.0);  // 1.5 * 2^52: adding it rounds to an integer
  const __m256d big = _mm256_fmadd_pd(z, _mm256_set1_pd(1.4426950408889634), shifter);
  const __m256d n = _mm256_sub_pd(big, shifter);
  __m256d r = _mm256_fnmadd_pd(n, _mm256_set1_pd(0.693145751953125), z);
  r = _mm256_fnmadd_pd(n, _mm256_set1_pd(1.42860682030941723212e-6), r);
  __m256d p = _mm256_set1_pd(1.0 / 362880.0);
  p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(1.0 / 40320.0));
  p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(1.0 / 5040.0));
  p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(1.0 / 720.0));
  p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(1.0 / 120.0));
  p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(1.0 / 24.0));
  p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(1.0 / 6.0));
  p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(0.5));
  p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(1.0));
  p = _mm256_fmadd_pd(p, r, _mm256_set1_pd(1.0));
  // The low bits of `big` hold n + the shifter's: subtract them, add the exponent bias.
  const __m256i e = _mm256_slli_epi64(
      _mm256_sub_epi64(_mm256_castpd_si256(big), _mm256_set1_epi64x(0x4338000000000000LL - 1023)), 52);
  return _mm256_mul_pd(p, _mm256_castsi256_pd(e));
}

AC_INLINE __m256d LoadF4(const float* p) { return _mm256_cvtps_pd(_mm_loadu_ps(p)); }
AC_INLINE __m256d LoadI16x4(const std::int16_t* p) {
  std::int64_t four;
  std::memcpy(&four, p, sizeof(four));
  return _mm256_cvtepi32_pd(_mm_cvtepi16_epi32(_mm_cvtsi64_si128(four)));
}

AC_INLINE double Sum4(__m256d v) {
  const __m128d lo = _mm256_castpd256_pd128(v), hi = _mm256_extractf128_pd(v, 1);
  const __m128d s = _mm_add_pd(lo, hi);
  return _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)));
}
#endif

// Queries and stored values in units of the feature quantum; squared distances in these units
// times kUnits2 are the true ones, exactly.
constexpr double kUnits = 16384.0;
constexpr double kUnits2 = 1.0 / (16384.0 * 16384.0);

}  // namespace

// Fork-join helpers for one query at a time: job(k) runs on helper k (1..n) while the caller
// runs job(0). Taken with TryBegin; a busy pool means the caller works alone.
class FastEvaluator::Helpers {
 public:
  explicit Helpers(int n) {
    for (int k = 1; k <= n; ++k) threads_.emplace_back([this, k] { Loop(k); });
  }
  ~Helpers() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& t : threads_) t.join();
  }
  int size() const { return static_cast<int>(threads_.size()); }
  bool TryBegin() { return busy_.try_lock(); }
  // Requires TryBegin() == true; returns when every part has run.
  void Run(void (*job)(void*, int), void* arg) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      job_ = job;
      arg_ = arg;
      pending_ = size();
      ++generation_;
    }
    cv_.notify_all();
    job(arg, 0);
    std::unique_lock<std::mutex> lock(mu_);
    done_.wait(lock, [this] { return pending_ == 0; });
    busy_.unlock();
  }

 private:
  void Loop(int k) {
    std::uint64_t seen = 0;
    for (;;) {
      void (*job)(void*, int) = nullptr;
      void* arg = nullptr;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        job = job_;
        arg = arg_;
      }
      job(arg, k);
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (--pending_ == 0) done_.notify_one();
      }
    }
  }

  std::mutex busy_;
  std::mutex mu_;
  std::condition_variable cv_, done_;
  void (*job_)(void*, int) = nullptr;
  void* arg_ = nullptr;
  int pending_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

FastEvaluator::~FastEvaluator() = default;

absl::StatusOr<std::unique_ptr<FastEvaluator>> FastEvaluator::Create(std::shared_ptr<const ModelBundle> bundle,
                                                                     int threads) {
  std::unique_ptr<FastEvaluator> e(new FastEvaluator());
  e->bundle_ = std::move(bundle);
  if (auto s = e->Init(); !s.ok()) return s;
  if (threads > 1) e->helpers_ = std::make_unique<Helpers>(threads - 1);
  // The AVX-512 loop where the CPU has it, unless ASTROCONV_EVALUATOR_ISA=avx2 (benchmarks).
  const char* isa = std::getenv("ASTROCONV_EVALUATOR_ISA");
  e->avx512_ = internal::Avx512Built() && __builtin_cpu_supports("avx512f") &&
               !(isa != nullptr && std::string(isa) == "avx2");
  return e;
}

absl::Status FastEvaluator::Init() {
  const ModelBundle& b = *bundle_;
  const FeatureBuilder& fb = b.features();
  robots_ = b.robots();
  runs_ = b.stored_runs();
  padded_runs_ = (runs_ + kB - 1) / kB * kB;
  clearance_ = fb.options().set == FeatureSet::kClearance;
  const bool parity = fb.with_parity();
  const int per_robot = parity ? 3 : 2;

  // Register the sources: each robot's coordinates, and each pair's clearance, with the scaling
  // every model that uses them must share.
  std::vector<int> robot_source(static_cast<size_t>(robots_), -1);
  std::map<std::pair<int, int>, int> pair_source;
  auto add_component = [&](Component c) {
    components_.push_back(c);
    return static_cast<int>(components_.size()) - 1;
  };
  auto same = [](const Component& c, double min, double span) { return c.min == min && c.span == span; };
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
        const Component* c = &components_[static_cast<size_t>(sources_[static_cast<size_t>(src)].first_component)];
        if (!same(c[0], min_x, span_x) || !same(c[1], min_y, span_y)) {
          return absl::FailedPreconditionError(absl::StrFormat(
              "bundle: model %d scales robot %d's target differently from an earlier model (trained on different runs?)", i, j));
        }
      }
      out.sources.push_back(src);
    }
    if (!clearance_) continue;
    for (int k = 1; k < n; ++k) {
      const int j = hood[static_cast<size_t>(k)];
      const size_t f = static_cast<size_t>(n * per_robot + k - 1);
      const double min = m.scaling.min[f], span = m.scaling.max[f] - min;
      const auto key = std::minmax(i, j);
      auto it = pair_source.find(key);
      if (it == pair_source.end()) {
        Source s;
        s.first_component = add_component({Component::kClearance, key.first, key.second, min, span});
        s.components = 1;
        sources_.push_back(s);
        it = pair_source.emplace(key, static_cast<int>(sources_.size()) - 1).first;
      } else if (!same(components_[static_cast<size_t>(sources_[static_cast<size_t>(it->second)].first_component)], min, span)) {
        return absl::FailedPreconditionError(absl::StrFormat(
            "bundle: models %d and %d scale their clearance differently (trained on different runs?)", i, j));
      }
      out.sources.push_back(it->second);
    }
  }

  // The support-vector runs' scaled values, component-major, and the dense coefficients.
  const size_t pr = static_cast<size_t>(padded_runs_);
  values_.assign(components_.size() * pr, 0);
  std::vector<std::optional<Segment>> arms(static_cast<size_t>(robots_));
  std::vector<Vec2> targets(static_cast<size_t>(robots_));
  std::vector<Parity> parities(static_cast<size_t>(robots_));
  std::vector<double> v(components_.size());
  for (int r = 0; r < runs_; ++r) {
    for (int j = 0; j < robots_; ++j) {
      targets[static_cast<size_t>(j)] = b.run_target(r, j);
      parities[static_cast<size_t>(j)] = b.run_parity(r, j);
    }
    ComponentValues(targets.data(), parities.data(), arms, v.data());
    for (size_t c = 0; c < components_.size(); ++c) {
      const double units = std::nearbyint(v[c] * kUnits);  // == ServedFeature(v) * kUnits
      if (!(std::abs(units) <= 32767.0)) {
        return absl::FailedPreconditionError(absl::StrFormat(
            "bundle: run %d: a scaled feature (%g) is outside [-2, 2]; the bundle's scaling is broken", r, v[c]));
      }
      values_[ValueIndex(c, r)] = static_cast<std::int16_t>(units);
    }
  }
  for (int i = 0; i < robots_; ++i) {
    if (models_[static_cast<size_t>(i)].has_support_vectors) active_.push_back(i);
  }
  coef_.assign(static_cast<size_t>(robots_) * pr, 0.0f);
  for (int i = 0; i < robots_; ++i) {
    const RbfSvm& svm = b.model(i).svm;
    for (size_t k = 0; k < svm.sv_rows.size(); ++k) {
      coef_[CoefIndex(i, svm.sv_rows[k])] += static_cast<float>(svm.coef[k]);
    }
  }
  return absl::OkStatus();
}

std::unique_ptr<FastEvaluator::Workspace> FastEvaluator::NewWorkspace(int max_batch) const {
  auto ws = std::make_unique<Workspace>();
  ws->max_batch_ = std::max(1, max_batch);
  ws->threads_ = 1 + (helpers_ ? helpers_->size() : 0);
  const size_t t = static_cast<size_t>(ws->threads_);
  ws->query.assign(static_cast<size_t>(ws->max_batch_) * components_.size(), 0.0);
  ws->d.assign(t * sources_.size() * kB, 0.0);
  ws->acc.assign(t * static_cast<size_t>(ws->max_batch_) * static_cast<size_t>(robots_), 0.0);
  ws->arms.resize(static_cast<size_t>(robots_));
  const size_t b = static_cast<size_t>(ws->max_batch_);
  ws->copy_from.assign(b * static_cast<size_t>(robots_), 0);
  ws->todo.assign(b * static_cast<size_t>(robots_), 0);
  ws->todo_count.assign(b, 0);
  ws->need.assign(b * sources_.size(), 0);
  ws->need_count.assign(b, 0);
  ws->mark.assign(sources_.size(), 0);
  return ws;
}

void FastEvaluator::ComponentValues(const Vec2* targets, const Parity* parity, std::vector<std::optional<Segment>>& arms,
                                    double* out) const {
  const FeatureBuilder& fb = bundle_->features();
  if (clearance_) {
    for (int j = 0; j < robots_; ++j) arms[static_cast<size_t>(j)] = fb.TargetBetaArm(j, targets[j], parity[j]);
  }
  for (size_t c = 0; c < components_.size(); ++c) {
    const Component& k = components_[c];
    switch (k.kind) {
      case Component::kX: out[c] = MinMaxScale(targets[k.robot].x, k.min, k.span); break;
      case Component::kY: out[c] = MinMaxScale(targets[k.robot].y, k.min, k.span); break;
      case Component::kParity: out[c] = fb.encoding().Value(parity[k.robot]); break;
      case Component::kClearance:
        out[c] = MinMaxScale(fb.ClippedClearance(arms[static_cast<size_t>(k.robot)], arms[static_cast<size_t>(k.other)]),
                             k.min, k.span);
        break;
    }
  }
}

void FastEvaluator::ScaleQuery(const Vec2* targets, const Parity* parity, Workspace& ws, double* q) const {
  // The query is not rounded: the values FeatureBuilder::Scale gives, in units of the quantum.
  ComponentValues(targets, parity, ws.arms, q);
  for (size_t c = 0; c < components_.size(); ++c) q[c] *= kUnits;
}

#if defined(__AVX2__) && defined(__FMA__)
namespace {

// One source's squared distances over a block: NC components (rows kB apart, int16 units),
// 8 runs a step.
template <int NC>
void SourceD(const std::int16_t* v, const double* q, double* out) {
  __m256d qv[NC];
  for (int k = 0; k < NC; ++k) qv[k] = _mm256_set1_pd(q[k]);
  for (int r = 0; r < kB; r += 8) {
    __m256d a0 = _mm256_setzero_pd(), a1 = _mm256_setzero_pd();
    for (int k = 0; k < NC; ++k) {
      const __m256i w = _mm256_cvtepi16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(v + k * kB + r)));
      const __m256d d0 = _mm256_sub_pd(_mm256_cvtepi32_pd(_mm256_castsi256_si128(w)), qv[k]);
      const __m256d d1 = _mm256_sub_pd(_mm256_cvtepi32_pd(_mm256_extracti128_si256(w, 1)), qv[k]);
      a0 = _mm256_fmadd_pd(d0, d0, a0);
      a1 = _mm256_fmadd_pd(d1, d1, a1);
    }
    _mm256_storeu_pd(out + r, a0);
    _mm256_storeu_pd(out + r + 4, a1);
  }
}

// One model over one block with its source count NS known at compile time (the sum unrolled,
// the source rows addressed by pointers computed once): 8 runs a step in two independent chains.
template <int NS>
double ModelBlockN(const double* const* rows, const float* cf, double neg_gamma) {
  const __m256d ng = _mm256_set1_pd(neg_gamma);
  __m256d sum0 = _mm256_setzero_pd(), sum1 = _mm256_setzero_pd();
  for (int r = 0; r < kB; r += 8) {
    __m256d s0 = _mm256_loadu_pd(rows[0] + r), s1 = _mm256_loadu_pd(rows[0] + r + 4);
#pragma GCC unroll 16
    for (int t = 1; t < NS; ++t) {
      s0 = _mm256_add_pd(s0, _mm256_loadu_pd(rows[t] + r));
      s1 = _mm256_add_pd(s1, _mm256_loadu_pd(rows[t] + r + 4));
    }
    sum0 = _mm256_fmadd_pd(LoadF4(cf + r), Exp4(_mm256_mul_pd(s0, ng)), sum0);
    sum1 = _mm256_fmadd_pd(LoadF4(cf + r + 4), Exp4(_mm256_mul_pd(s1, ng)), sum1);
  }
  return Sum4(_mm256_add_pd(sum0, sum1));
}

// Any source count (none of SDSS-V's: the paper's features have 4-7, the clearance ones 7-13).
double ModelBlockAny(const double* const* rows, int ns, const float* cf, double neg_gamma) {
  const __m256d ng = _mm256_set1_pd(neg_gamma);
  __m256d sum0 = _mm256_setzero_pd();
  for (int r = 0; r < kB; r += 4) {
    __m256d s0 = _mm256_loadu_pd(rows[0] + r);
    for (int t = 1; t < ns; ++t) s0 = _mm256_add_pd(s0, _mm256_loadu_pd(rows[t] + r));
    sum0 = _mm256_fmadd_pd(LoadF4(cf + r), Exp4(_mm256_mul_pd(s0, ng)), sum0);
  }
  return Sum4(sum0);
}

}  // namespace
#endif

namespace {

// One source's squared distances over a block: `components` rows kB apart (int16 units) against
// the query's q[0..components).
void SourceBlock(const std::int16_t* v, int components, const double* q, double* out) {
#if defined(__AVX2__) && defined(__FMA__)
  switch (components) {
    case 1: return SourceD<1>(v, q, out);
    case 2: return SourceD<2>(v, q, out);
    case 3: return SourceD<3>(v, q, out);
    default: break;
  }
#endif
  for (int r = 0; r < kB; ++r) {
    double sum = 0.0;
    for (int k = 0; k < components; ++k) {
      const double diff = static_cast<double>(v[k * kB + r]) - q[k];
      sum += diff * diff;
    }
    out[r] = sum;
  }
}

}  // namespace

double FastEvaluator::ModelBlock(const Model& m, const double* d, const float* cf) const {
  const int ns = static_cast<int>(m.sources.size());
#if defined(__AVX2__) && defined(__FMA__)
  const double* rows[32];
  if (ns <= 32) {
    for (int t = 0; t < ns; ++t) rows[t] = d + static_cast<size_t>(m.sources[static_cast<size_t>(t)]) * kB;
    if (avx512_) return internal::ModelBlockAvx512(rows, ns, cf, m.neg_gamma, kB);
    switch (ns) {
      case 1: return ModelBlockN<1>(rows, cf, m.neg_gamma);
      case 2: return ModelBlockN<2>(rows, cf, m.neg_gamma);
      case 3: return ModelBlockN<3>(rows, cf, m.neg_gamma);
      case 4: return ModelBlockN<4>(rows, cf, m.neg_gamma);
      case 5: return ModelBlockN<5>(rows, cf, m.neg_gamma);
      case 6: return ModelBlockN<6>(rows, cf, m.neg_gamma);
      case 7: return ModelBlockN<7>(rows, cf, m.neg_gamma);
      case 9: return ModelBlockN<9>(rows, cf, m.neg_gamma);
      case 11: return ModelBlockN<11>(rows, cf, m.neg_gamma);
      case 13: return ModelBlockN<13>(rows, cf, m.neg_gamma);
      default: return ModelBlockAny(rows, ns, cf, m.neg_gamma);
    }
  }
#endif
  double sum = 0.0;
  for (int r = 0; r < kB; ++r) {
    double s = 0.0;
    for (int src : m.sources) s += d[static_cast<size_t>(src) * kB + static_cast<size_t>(r)];
    sum += static_cast<double>(cf[r]) * std::exp(s * m.neg_gamma);
  }
  return sum;
}

void FastEvaluator::PlanBatch(int count, Workspace& ws) const {
  const size_t nc = components_.size();
  const size_t nr = static_cast<size_t>(robots_);
  const size_t ns = sources_.size();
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
    for (int i : active_) {
      const Model& m = models_[static_cast<size_t>(i)];
      int from = c;
      if (c > 0 && same(c, 0, m)) {
        from = ws.copy_from[static_cast<size_t>(i)];
      } else if (c > 1 && same(c, c - 1, m)) {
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
}

void FastEvaluator::RunBlocks(int block_begin, int block_end, int count, const Workspace& ws, double* d,
                              double* acc) const {
  const size_t nc = components_.size();
  const size_t nr = static_cast<size_t>(robots_);
  const size_t ns = sources_.size();
  const double* queries = ws.query.data();
  for (int b = block_begin; b < block_end; ++b) {
    const std::int16_t* values = &values_[ValueIndex(0, b * kB)];  // this block: nc rows of kB
    const float* coefs = &coef_[CoefIndex(0, b * kB)];       // this block: nr rows of kB
    for (int c = 0; c < count; ++c) {
      const double* q = queries + static_cast<size_t>(c) * nc;
      double* a = acc + static_cast<size_t>(c) * nr;
      const int* todo = &ws.todo[static_cast<size_t>(c) * nr];
      const int nt = ws.todo_count[static_cast<size_t>(c)];
      const int* need = &ws.need[static_cast<size_t>(c) * ns];
      const int nn = ws.need_count[static_cast<size_t>(c)];
      // D_s over the block: each source's squared distance, once for all the models using it.
      for (int n = 0; n < nn; ++n) {
        const size_t src = static_cast<size_t>(need[n]);
        const Source& so = sources_[src];
        const size_t c0 = static_cast<size_t>(so.first_component);
        SourceBlock(values + c0 * kB, so.components, q + c0, d + src * kB);
      }
      // Every model: the sum of its sources' D, one exp, times the coefficient.
      for (int n = 0; n < nt; ++n) {
        const int i = todo[n];
        a[i] += ModelBlock(models_[static_cast<size_t>(i)], d, coefs + static_cast<size_t>(i) * kB);
      }
    }
  }
}

void FastEvaluator::Evaluate(const Vec2* targets, const Parity* parity, int count, Workspace& ws, double* out) const {
  const size_t nc = components_.size();
  const size_t nr = static_cast<size_t>(robots_);
  const size_t per_thread_acc = static_cast<size_t>(ws.max_batch_) * nr;
  for (int c = 0; c < count; ++c) {
    ScaleQuery(targets + static_cast<size_t>(c) * nr, parity + static_cast<size_t>(c) * nr, ws,
               &ws.query[static_cast<size_t>(c) * nc]);
  }
  PlanBatch(count, ws);
  const int blocks = padded_runs_ / kB;
  int parts = 1;
  if (helpers_ && ws.threads_ > 1 && blocks > 1 && helpers_->TryBegin()) parts = ws.threads_;
  for (int p = 0; p < parts; ++p) {
    std::fill_n(ws.acc.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(p) * per_thread_acc),
                static_cast<size_t>(count) * nr, 0.0);
  }
  struct Args {
    const FastEvaluator* self;
    Workspace* ws;
    int count, blocks, parts;
    size_t per_thread_acc;
  } args{this, &ws, count, blocks, parts, per_thread_acc};
  auto part = [](void* raw, int k) {
    const Args& x = *static_cast<const Args*>(raw);
    const int b0 = static_cast<int>(static_cast<long long>(x.blocks) * k / x.parts);
    const int b1 = static_cast<int>(static_cast<long long>(x.blocks) * (k + 1) / x.parts);
    x.self->RunBlocks(b0, b1, x.count, *x.ws,
                      x.ws->d.data() + static_cast<size_t>(k) * x.self->sources_.size() * kB,
                      x.ws->acc.data() + static_cast<size_t>(k) * x.per_thread_acc);
  };
  if (parts > 1) {
    helpers_->Run(part, &args);
  } else {
    part(&args, 0);
  }
  for (int c = 0; c < count; ++c) {
    const int* copy = &ws.copy_from[static_cast<size_t>(c) * nr];
    for (size_t i = 0; i < nr; ++i) {
      // Models without support vectors are not in any plan: their acc stays 0 in every candidate.
      const size_t from = models_[i].has_support_vectors ? static_cast<size_t>(copy[i]) : static_cast<size_t>(c);
      double v = 0.0;
      for (int p = 0; p < parts; ++p) v += ws.acc[static_cast<size_t>(p) * per_thread_acc + from * nr + i];
      out[static_cast<size_t>(c) * nr + i] = v - models_[i].rho;
    }
  }
}

const char* FastEvaluator::isa() const {
#if defined(__AVX2__) && defined(__FMA__)
  return avx512_ ? "avx512" : "avx2";
#else
  return "portable";
#endif
}

double FastEvaluator::Probability(int robot, double decision) const {
  return bundle_->model(robot).platt.Probability(decision);
}

}  // namespace astroconv
