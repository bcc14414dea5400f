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
// bytes a query reads are the stored runs' features (int16) and 1/8 of the dense coefficients
// (more for distilled bundles, whose SVR coefficients are mostly listed).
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
// svm_predict_values on the exported model (tests/core/eval/evaluator_test.cc; docs/BENCHMARKS.md
// has the worst difference on the real 10,100-run bundle). A query whose scaled values are so far
// out of the training range that a D could overflow the fixed point is evaluated in double instead
// (slower, never seen with reachable targets).
//
// One model's pass over a block is a chain of dependent operations (sum, exp, accumulation, the
// reduction to double) longer than the core can look ahead, so the loops run independent chains
// side by side: a batch's candidates four at a time on each model, a single query's models in
// pairs, and a batch's models that one candidate needs in pairs (the same operations for each,
// so the same bits as alone). The next block's stored values are prefetched meanwhile where that
// is faster (Options::prefetch).
//
// Batches (RankAssignments): a planner's candidates differ in a few robots' targets, and a
// model's decision depends only on its neighbourhood, so a model whose neighbourhood is the same
// as in the first or the previous candidate is not evaluated again but copied (bit-identical).
//
// Instruction sets: the inner loops are built once per instruction set (core/eval/internal/,
// one file each, each with its own -march) and the rest for the compiler's baseline, so the same
// binary runs on any x86-64 CPU; Create takes the best the CPU has, or the one Options names.
//
// Threads: a query may use up to `threads` cores (they take chunks of blocks in turn; the result
// has the same bits for any thread count) when no other query holds the helpers; Evaluate may be
// called concurrently on different Workspaces.
// No allocation per query: a Workspace holds every buffer.
#ifndef ASTROCONV_CORE_EVAL_FAST_EVALUATOR_H_
#define ASTROCONV_CORE_EVAL_FAST_EVALUATOR_H_

#include <memory>
#include <optional>
#include <string_view>

#include "absl/status/statusor.h"
#include "core/model/model_bundle.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"

namespace astroconv {

namespace internal {
class Evaluator;
struct WorkspaceBuffers;
}  // namespace internal

// The inner loops: AVX-512F, AVX2 + FMA, or portable C++.
enum class EvaluatorIsa { kAvx512, kAvx2, kPortable };
// "avx512", "avx2" or "portable".
const char* EvaluatorIsaName(EvaluatorIsa isa);
// Error: INVALID_ARGUMENT for another name.
absl::StatusOr<EvaluatorIsa> ParseEvaluatorIsa(std::string_view name);
// The best this CPU and this build have.
EvaluatorIsa BestEvaluatorIsa();

struct EvaluatorOptions {
  int threads = 1;                  // cores one query may use (1: the caller's only)
  std::optional<EvaluatorIsa> isa;  // none: BestEvaluatorIsa()
  // Fetch the next block's stored values while a block's models run (lone queries and batches
  // that read most sources; a planner's few-robot variants fetch only the rows they need either
  // way). It saves the wait for L3 on some CPUs (Zen 4) and costs more than it saves on others
  // (Zen 5); none: Create times a query's blocks both ways (~15 passes, a few ms to ~0.1 s) and
  // keeps the faster. The bits are the same.
  std::optional<bool> prefetch;
};

class FastEvaluator {
 public:
  using Isa = EvaluatorIsa;
  using Options = EvaluatorOptions;

  // Errors: FAILED_PRECONDITION when two models scale the same robot's coordinates differently
  // (models trained on different runs cannot share terms; `astroconv train` never makes such a
  // bundle), or when options.isa is one this CPU or build lacks (naming it).
  static absl::StatusOr<std::unique_ptr<FastEvaluator>> Create(
      std::shared_ptr<const ModelBundle> bundle, Options options = {});
  ~FastEvaluator();

  // Per-caller buffers for up to `max_batch` assignments at once.
  class Workspace {
   public:
    ~Workspace();
    int max_batch() const;
    // The cores the next Evaluate calls may use, 1 to what the evaluator was created with (the
    // default): a server whose other workers are busy gives 1, so that a query's helper does not
    // compete with them for the cores.
    void set_threads(int n);

   private:
    friend class FastEvaluator;
    explicit Workspace(std::unique_ptr<internal::WorkspaceBuffers> buffers);
    std::unique_ptr<internal::WorkspaceBuffers> buffers_;
  };
  std::unique_ptr<Workspace> NewWorkspace(int max_batch) const;

  const ModelBundle& bundle() const;
  // "avx512", "avx2" or "portable": the loops Create chose.
  const char* isa() const;
  // Whether the next block is fetched ahead (Options::prefetch, or what Create measured).
  bool prefetch() const;
  int robots() const;

  // Decision values of every robot for `count` assignments: targets[c * robots + j] and
  // parity[c * robots + j] (ignored by constrained bundles), out[c * robots + i].
  // Requires count <= ws.max_batch(). Targets need not be reachable (the caller validates).
  void Evaluate(const Vec2* targets, const Parity* parity, int count, Workspace& ws,
                double* out) const;

  // Decision values of `count` variants of a reference assignment whose values the caller has
  // (from Evaluate or an earlier EvaluateVariants of the same evaluator): a model whose
  // neighbourhood is the same in a variant as in the reference copies reference_values, so a
  // variant that moves a few robots costs only the ~7 models around each (an optimizer's move).
  // The same bits as Evaluate of each variant alone. Requires count + 1 <= ws.max_batch().
  void EvaluateVariants(const Vec2* reference_targets, const Parity* reference_parity,
                        const double* reference_values, const Vec2* targets, const Parity* parity,
                        int count, Workspace& ws, double* out) const;

  // The calibrated P(converge) of robot i for decision value f.
  double Probability(int robot, double decision) const;

 private:
  explicit FastEvaluator(std::unique_ptr<internal::Evaluator> impl);
  std::unique_ptr<internal::Evaluator> impl_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_EVAL_FAST_EVALUATOR_H_
