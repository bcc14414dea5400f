// The serving evaluator: exact RBF decision values of every robot of a bundle for whole
// assignments, fast (docs/BENCHMARKS.md "Fast evaluator" gives the floor and the figures).
//
// Why it is fast. Every model's support vectors are rows of the same training runs, and all of a
// bundle's models were scaled from the same runs, so the scaled coordinates of robot j in run r
// are the same numbers in every model whose neighbourhood holds j. The squared distance of a
// query to a support vector splits into per-source terms,
//   |x - sv_r|^2 = sum over the model's sources s of D_s[r],   D_s[r] = |q_s - V_s[r]|^2,
// where a source is one robot's (x, y[, parity]) or one pair's clearance feature. A query
// computes each D_s[r] once (not once per model: a robot is in ~7 neighbourhoods), then every
// model adds its ~7 terms, takes one exp and multiplies by its coefficient, in one fused pass
// over 16 runs at a time (no intermediate arrays). Runs are processed in blocks of 64 whose D
// values stay in L2 cache. Coefficients are stored as two values per model plus, per block, masks
// of the runs that have them (most sit at a bound of the C-SVC) and a list of the others: the
// bytes a query reads are the stored runs' features (int16) and 1/8 of the dense coefficients.
//
// Precision. Stored values are the bundle's served precision (model_bundle.h): features as
// int16 multiples of 2^-14, coefficients as float, both exactly what the libsvm export writes.
// The per-run arithmetic is 16 lanes a register: each D is computed in float and rounded to a
// fixed-point int32 (unit 2^-24 of the scaled feature space for SDSS-V's bundles), so that every
// model's sum of its ~7 terms is exact; the exp is 2^(n + f) with the sum converted to float
// (exact below 2^24 units, D < 1; beyond, its rounding moves a term by at most 0.37 * 2^-24 of
// its coefficient), f formed by FMA against a two-float scale and 2^f by a polynomial accurate
// to 2.5e-9; every block's sum is
// accumulated in double. Each term is so right to a few float roundings, and the roundings do
// not share a sign. The tolerance is the issue's, 1e-5 * max(1, |value|) against libsvm's
// svm_predict_values on the exported model (tests/evaluator_test.cc; docs/BENCHMARKS.md has the
// worst difference on the real 10,100-run bundle). A query whose scaled values are so far out of
// the training range that a D could overflow the fixed point is evaluated in double instead
// (slower, never seen with reachable targets).
//
// One model's pass over a block is a chain of dependent operations (sum, exp, accumulation, the
// reduction to double) longer than the core can look ahead, so the loops run independent chains
// side by side: a batch's candidates four at a time on each model, a single query's models in
// pairs, and a batch's models that one candidate needs in pairs (the same operations for each,
// so the same bits as alone). The next block's stored values are prefetched meanwhile.
//
// Batches (RankAssignments): a planner's candidates differ in a few robots' targets, and a
// model's decision depends only on its neighbourhood, so a model whose neighbourhood is the same
// as in the first or the previous candidate is not evaluated again but copied (bit-identical).
//
// Threads: a query may use up to `threads` cores (they take chunks of blocks in turn; the result
// has the same bits for any thread count) when no other query holds the helpers; Evaluate may be
// called concurrently on different Workspaces.
// No allocation per query: a Workspace holds every buffer.
#ifndef ASTROCONV_CORE_EVAL_FAST_EVALUATOR_H_
#define ASTROCONV_CORE_EVAL_FAST_EVALUATOR_H_

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/eval/internal/evaluator_avx512.h"
#include "core/model/model_bundle.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"

namespace astroconv {

class FastEvaluator {
 public:
  // Runs per block: the block's D values (sources x 64 runs x 4 bytes, ~125 KB for 487 robots)
  // stay in L2 while every model reads them.
  static constexpr int kBlockRuns = internal::kBlockRuns;

  // Errors: FAILED_PRECONDITION when two models scale the same robot's coordinates differently
  // (models trained on different runs cannot share terms; `astroconv train` never makes such a
  // bundle).
  // `threads`: cores one query may use (1: the caller's only).
  static absl::StatusOr<std::unique_ptr<FastEvaluator>> Create(std::shared_ptr<const ModelBundle> bundle,
                                                               int threads = 1);
  ~FastEvaluator();

  // Per-caller buffers for up to `max_batch` assignments at once.
  class Workspace {
   public:
    int max_batch() const { return max_batch_; }
    // The cores the next Evaluate calls may use, 1 to what the evaluator was created with (the
    // default): a server whose other workers are busy gives 1, so that a query's helper does not
    // compete with them for the cores.
    void set_threads(int n) { threads_ = n < 1 ? 1 : (n > max_threads_ ? max_threads_ : n); }

   private:
    friend class FastEvaluator;
    int max_batch_ = 0;
    int max_threads_ = 1;
    int threads_ = 1;
    std::vector<double> query;    // max_batch x components
    int group_ = 1;  // candidates evaluated together (internal::kMaxGroup at most)
    std::vector<std::int32_t> d;  // threads x group_ x sources x kBlockRuns
    std::vector<double> exact_d;  // sources x kBlockRuns (queries evaluated in double)
    std::vector<std::uint8_t> exact;  // max_batch: candidate c is evaluated in double
    std::vector<double> acc;      // chunks x max_batch x robots
    std::vector<std::optional<Segment>> arms;  // robots (clearance features)
    // Batches: the candidate whose result model i of candidate c copies (c: computed), and per
    // candidate the models and sources to compute.
    std::vector<int> copy_from;   // max_batch x robots
    std::vector<int> todo;        // max_batch x robots (first todo_count[c] used)
    std::vector<int> todo_count;  // max_batch
    std::vector<int> need;        // max_batch x sources (first need_count[c] used)
    std::vector<int> need_count;  // max_batch
    std::vector<std::uint8_t> mark;  // sources
    // Per group of candidates (g = c / group_): the sources and models any of them needs, each
    // with the mask of those that do (bit c % group_), the first *_count[g] of g's rows used.
    std::vector<int> group_need;            // groups x sources
    std::vector<std::uint8_t> group_need_mask;
    std::vector<int> group_need_count;      // groups
    std::vector<int> group_todo;            // groups x robots
    std::vector<std::uint8_t> group_todo_mask;
    std::vector<int> group_todo_count;      // groups
    std::vector<std::uint8_t> model_mark;   // robots
  };
  std::unique_ptr<Workspace> NewWorkspace(int max_batch) const;

  const ModelBundle& bundle() const { return *bundle_; }
  // The inner loops: AVX-512 where the CPU has it, else AVX2 (x86-64-v3 builds), else portable
  // C++; ASTROCONV_EVALUATOR_ISA=avx2|portable at Create chooses a lesser one (tests, benchmarks).
  enum class Isa { kAvx512, kAvx2, kPortable };
  // "avx512", "avx2" or "portable".
  const char* isa() const;
  int robots() const { return robots_; }

  // Decision values of every robot for `count` assignments: targets[c * robots + j] and
  // parity[c * robots + j] (ignored by constrained bundles), out[c * robots + i].
  // Requires count <= ws.max_batch(). Targets need not be reachable (the caller validates).
  void Evaluate(const Vec2* targets, const Parity* parity, int count, Workspace& ws, double* out) const;

  // The calibrated P(converge) of robot i for decision value f.
  double Probability(int robot, double decision) const;

 private:
  FastEvaluator() = default;
  absl::Status Init();
  // The scaled value of every component for one assignment (`arms`: robots entries, scratch).
  void ComponentValues(const Vec2* targets, const Parity* parity, std::vector<std::optional<Segment>>& arms,
                       double* out) const;
  // Writes the scaled query components of one assignment, in units of the feature quantum.
  void ScaleQuery(const Vec2* targets, const Parity* parity, Workspace& ws, double* q) const;
  // The chunks of blocks that Evaluate's threads take in turn: kMaxChunks (~9 blocks each for
  // SDSS-V's 10,100-run bundle), fewer for bundles of fewer blocks; each has its own sums.
  static constexpr int kMaxChunks = 16;
  int Chunks() const { return std::max(1, std::min(kMaxChunks, padded_runs_ / kBlockRuns)); }
  // Accumulates blocks [block_begin, block_end) of `count` scaled queries into acc: for
  // candidate c, the ws.todo models, from the ws.need sources, ws.group_ candidates at a time
  // (the ws.group_* lists) so that they share each block's stored values and coefficients.
  void RunBlocks(int block_begin, int block_end, int count, const Workspace& ws, std::int32_t* d, double* acc) const;
  // Whether scaled query q's squared distances all fit the fixed point (else EvaluateExactly).
  bool FitsFixedPoint(const double* q) const;
  // Every robot's decision value for scaled query q, in double throughout.
  void EvaluateExactly(const double* q, Workspace& ws, double* out) const;
  // Fills ws.copy_from, todo and need: a model whose neighbourhood's values are the same in
  // candidate c as in candidate 0 or c - 1 copies that result (exactly the same computation).
  void PlanBatch(int count, Workspace& ws) const;
  class Helpers;
  struct Model;
  // One model's sum over one block of runs, sum_r coef[r] * exp(-gamma * sum_s D_s[r]), for
  // `count` candidates whose D buffers are at bases[j], added to *out[j].
  void ModelBlocks(const Model& m, int count, const std::int32_t* const* bases, const internal::CoefBlock& cb,
                   double* const* out) const;
  // Models m0 and m1 over a block, each for one candidate (D buffers at base0, base1), at once
  // when the inner loop has a kernel for the pair (AVX-512, the same source count): the same sums
  // as ModelBlocks gives each, added to *out0 and *out1. False: nothing done.
  // The inner loops' view of model m over the block whose coefficients are cb.
  internal::ModelArgs Args(const Model& m, const internal::CoefBlock& cb) const;
  bool ModelPair(const Model& m0, const Model& m1, const std::int32_t* base0, const std::int32_t* base1,
                 const internal::CoefBlock& cb0, const internal::CoefBlock& cb1, double* out0, double* out1) const;

  struct Source {
    int first_component = 0;
    int components = 0;
  };
  struct Model {
    double neg_gamma = 0.0;        // -gamma in the squared feature quantum (EvaluateExactly)
    double neg_gamma_fixed = 0.0;  // -gamma in the fixed-point D unit
    float scale_hi = 0.0f, scale_lo = 0.0f;  // internal::ModelArgs
    float pos_value = 0.0f, neg_value = 0.0f;  // the model's most common coefficients (CoefBlock)
    double rho = 0.0;
    bool has_support_vectors = false;
    std::vector<int> sources;
    std::vector<int> offsets;  // sources[t] * kBlockRuns: the rows in a candidate's D buffer
  };
  // How a query component is made from the assignment.
  struct Component {
    enum Kind : std::uint8_t { kX, kY, kParity, kClearance } kind = kX;
    int robot = 0;  // kX, kY, kParity: the robot; kClearance: the first robot of the pair
    int other = 0;  // kClearance: the second robot
    double min = 0.0;
    double span = 0.0;
  };

  std::shared_ptr<const ModelBundle> bundle_;
  int robots_ = 0;
  int runs_ = 0;
  int padded_runs_ = 0;  // runs rounded up to a whole block
  bool clearance_ = false;
  std::vector<Source> sources_;
  std::vector<Component> components_;
  std::vector<Model> models_;
  // Block-major, so that one block's data is contiguous: value of component c in run r at
  // [(r / kBlockRuns) * components + c] * kBlockRuns + r % kBlockRuns.
  size_t ValueIndex(size_t c, int run) const {
    return ((static_cast<size_t>(run / kBlockRuns) * components_.size() + c) * kBlockRuns) + static_cast<size_t>(run % kBlockRuns);
  }
  // The support-vector runs' scaled values in units of kFeatureQuantum (ValueIndex): the
  // bundle's served features exactly. Queries are scaled to the same units (x 16384) and the
  // units' square folded into neg_gamma (a power of two: no rounding changes).
  std::vector<std::int16_t> values_;
  // Coefficients: coef_blocks_[block * robots + robot], and the coefficients the blocks list
  // (block-major, then robot, then run; 16 zeros after the last, for whole-register loads).
  std::vector<internal::CoefBlock> coef_blocks_;
  std::vector<float> other_coefs_;
  std::vector<int> active_;    // models with support vectors
  std::vector<double> max_abs_value_;  // components: the largest |stored value|, in quanta
  // The fixed-point D: D (squared quanta) * d_unit_ (a power of four; d_root_unit_ its root),
  // below d_limit_ / d_unit_ for every query FitsFixedPoint admits, so that the largest model's
  // sum of its sources stays below 2^31; fixed_point_ is false when that unit would be too
  // coarse (a bundle with very many sources per model), and every query goes in double.
  double d_unit_ = 1.0;
  double d_limit_ = 0.0;
  float d_root_unit_ = 1.0f;
  bool fixed_point_ = false;
  std::unique_ptr<Helpers> helpers_;
  Isa isa_ = Isa::kPortable;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_EVAL_FAST_EVALUATOR_H_
