// The fast evaluator's internals (core/eval/fast_evaluator.h gives the contract and explains the
// method): the bundle's models laid out for the inner loops (core/eval/internal/kernels.h), the
// per-caller buffers, and the steps of a query.
#ifndef ASTROCONV_CORE_EVAL_INTERNAL_EVALUATOR_H_
#define ASTROCONV_CORE_EVAL_INTERNAL_EVALUATOR_H_

#include <algorithm>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/eval/fast_evaluator.h"
#include "core/eval/internal/kernels.h"
#include "core/model/model_bundle.h"
#include "core/model/pooled_rows.h"
#include "core/model/svm.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"

namespace astroconv::internal {

// One caller's buffers for up to max_batch assignments (FastEvaluator::Workspace holds one).
// Per-robot parts of the pair features, computed once per assignment.
struct PairScratch {
  std::vector<std::optional<Segment>> arms;     // clearance: each robot's arm at its target
  std::vector<FeatureBuilder::FreePath> paths;  // approach: each robot's free path, when needed
  std::vector<std::uint32_t> path_stamp;        // paths[j] is this query's when == stamp
  std::uint32_t stamp = 0;
  std::vector<double> raw;  // ring: each component's unscaled value
  // A new query: every path is stale.
  void NextQuery() {
    if (++stamp == 0) {
      std::fill(path_stamp.begin(), path_stamp.end(), 0u);
      stamp = 1;
    }
  }
};

struct WorkspaceBuffers {
  int max_batch = 0;
  int max_threads = 1;
  int threads = 1;
  std::vector<double> query;                // max_batch x components
  int group = 1;                            // candidates evaluated together (kMaxGroup at most)
  std::vector<std::int32_t> d;              // threads x group x sources x kBlockRuns
  std::vector<double> exact_d;              // sources x kBlockRuns (queries evaluated in double)
  std::vector<std::uint8_t> exact;          // max_batch: candidate c is evaluated in double
  std::vector<double> acc;                  // chunks x max_batch x robots
  PairScratch pair_scratch;                 // robots' target arms or approach paths
  std::vector<PairScratch> helper_scratch;  // the helpers' paths (one query's pairs shared out)
  // Batches: the candidate whose result model i of candidate c copies (c: computed), and per
  // candidate the models and sources to compute.
  std::vector<int> copy_from;      // max_batch x robots
  std::vector<int> todo;           // max_batch x robots (first todo_count[c] used)
  std::vector<int> todo_count;     // max_batch
  std::vector<int> need;           // max_batch x sources (first need_count[c] used)
  std::vector<int> need_count;     // max_batch
  std::vector<std::uint8_t> mark;  // sources
  std::vector<int> changed;        // sources (a variant's plan: those differing from slot 0)
  std::vector<int> touched;        // robots (a variant's plan: the models reading them)
  // Per group of candidates (g = c / group): the sources and models any of them needs, each
  // with the mask of those that do (bit c % group), the first *_count[g] of g's rows used.
  std::vector<int> group_need;  // groups x sources
  std::vector<std::uint8_t> group_need_mask;
  std::vector<int> group_need_count;  // groups
  std::vector<int> group_todo;        // groups x robots
  std::vector<std::uint8_t> group_todo_mask;
  std::vector<int> group_todo_count;     // groups
  std::vector<std::uint8_t> model_mark;  // robots
  bool known_first = false;              // slot 0 holds a reference whose values the caller knows
  // The stacked set's query: the paths and pairs of the pooled rows, the rows (slots x
  // dimension), as floats, their logits, each thread's MLP activations, and a variant's slots to
  // compute with their marks.
  PooledNeighbourhoods::Scratch stacked_scratch;
  std::vector<double> stacked_rows;
  std::vector<float> stacked_inputs;
  std::vector<float> stacked_logits;
  std::vector<std::vector<float>> stacked_mlp;  // max_threads
  std::vector<int> stacked_slots;
  std::vector<std::uint8_t> stacked_mark;
};

class Evaluator {
 public:
  // `threads`: cores one query may use; `isa`: the inner loops (the caller checked the CPU has
  // them); `prefetch`: EvaluatorOptions::prefetch (none: MeasurePrefetch).
  static absl::StatusOr<std::unique_ptr<Evaluator>> Create(
      std::shared_ptr<const ModelBundle> bundle, int threads, EvaluatorIsa isa,
      std::optional<bool> prefetch);
  ~Evaluator();

  std::unique_ptr<WorkspaceBuffers> NewWorkspace(int max_batch) const;
  void Evaluate(const Vec2* targets, const Parity* parity, int count, WorkspaceBuffers& ws,
                double* out) const;
  // FastEvaluator::EvaluateVariants: the reference in slot 0 with its values known.
  void EvaluateVariants(const Vec2* reference_targets, const Parity* reference_parity,
                        const double* reference_values, const Vec2* targets, const Parity* parity,
                        int count, WorkspaceBuffers& ws, double* out) const;
  double Probability(int robot, double decision) const;
  const ModelBundle& bundle() const { return *bundle_; }
  int robots() const { return robots_; }
  EvaluatorIsa isa() const { return isa_; }
  bool prefetch() const { return prefetch_; }

 private:
  Evaluator() = default;
  // The layout of the stored values, in four steps. Errors: FAILED_PRECONDITION (Create's).
  absl::Status Init();
  // 1. The sources (each robot's coordinates, each pair's clearance) and the components they are
  //    made of, with the scaling every model using them must share.
  absl::Status RegisterSources();
  // 2. The support-vector runs' scaled values, in feature quanta (int16), block-major.
  absl::Status StoreSupportVectorValues();
  // 3. The fixed-point unit of the squared distances D.
  void ChooseFixedPointUnit();
  // 4. Each model's coefficients per block: its two most common values as masks, the rest listed.
  absl::Status StoreCoefficients();
  // The scaled value of every component for one assignment (`scratch`: per robot, its arm at
  // the target for clearance features, its free path for approach features).
  void ComponentValues(const Vec2* targets, const Parity* parity, PairScratch& scratch,
                       double* out) const;
  // Approach features: the pair components pair_components_[first..last) into out (and their
  // unscaled values into raw, for ring features), each robot's path made when first needed.
  void ApproachValues(const Vec2* targets, const Parity* parity, int first, int last,
                      PairScratch& scratch, double* raw, double* out) const;
  // The components made from one robot each (coordinates, parities).
  void RobotValues(const Vec2* targets, const Parity* parity, double* out) const;
  // The ring components from the pairs' unscaled values.
  void RingValues(const double* raw, double* out) const;
  // ComponentValues for one query of approach features, its pairs shared out among the helpers
  // (the same values: each is computed alone). Requires helpers_->TryBegin() == true.
  void SharedApproachQuery(const Vec2* targets, const Parity* parity, WorkspaceBuffers& ws,
                           double* out) const;
  // One component's value (unscaled by kUnits); `arm` and `other_arm`: the pair's beta arms at
  // their targets, for kClearance only.
  struct Component;
  double ComponentValue(const Component& k, const Vec2* targets, const Parity* parity,
                        const std::optional<Segment>& arm,
                        const std::optional<Segment>& other_arm) const;
  // A variant's scaled query from the reference's (q0; reference_fits: FitsFixedPoint(q0)),
  // computing again only the moved robots' components (the same bits as ScaleQuery). Returns
  // FitsFixedPoint(q). Uses ws.mark and ws.changed as scratch.
  bool ScaleVariant(const Vec2* reference_targets, const Parity* reference_parity, const double* q0,
                    bool reference_fits, const Vec2* targets, const Parity* parity,
                    WorkspaceBuffers& ws, double* q) const;
  struct Source;
  bool SourceFits(const Source& so, const double* q) const;
  // Writes the scaled query components of one assignment, in units of the feature quantum.
  void ScaleQuery(const Vec2* targets, const Parity* parity, WorkspaceBuffers& ws, double* q) const;
  // The chunks of blocks that Evaluate's threads take in turn: kMaxChunks, fewer for bundles of
  // fewer blocks; each has its own sums.
  static constexpr int kMaxChunks = 16;
  int Chunks() const { return std::max(1, std::min(kMaxChunks, padded_runs_ / kBlockRuns)); }
  // The first block of chunk ch (ChunkBegin(Chunks()): the number of blocks, 0 for a bundle of
  // no runs). The chunks shrink from first to last, give or take a block of rounding (chunk k
  // weighs 5C - 4k of C chunks, about 4:1), so that threads taking them in turn end within about
  // a block of each other; fixed for the bundle, whatever the thread count.
  int ChunkBegin(int ch) const;
  // Whether fetching the next block ahead makes a lone query's blocks faster here: each way 7
  // times, alternating; the lower median wins (off for a bundle of one block, no fixed point, or
  // whose run 0 does not fit it).
  bool MeasurePrefetch();
  // Accumulates blocks [block_begin, block_end) of `count` scaled queries into acc: for
  // candidate c, the ws.todo models, from the ws.need sources, ws.group candidates at a time
  // (the ws.group_* lists) so that they share each block's stored values and coefficients.
  void RunBlocks(int block_begin, int block_end, int count, const WorkspaceBuffers& ws,
                 std::int32_t* d, double* acc) const;
  // Whether scaled query q's squared distances all fit the fixed point (else EvaluateExactly).
  bool FitsFixedPoint(const double* q) const;
  // Every robot's decision value for scaled query q, in double throughout.
  void EvaluateExactly(const double* q, WorkspaceBuffers& ws, double* out) const;
  // Fills ws.copy_from, todo and need: a model whose neighbourhood's values are the same in
  // candidate c as in candidate 0 or c - 1 copies that result (exactly the same computation).
  void PlanBatch(int count, WorkspaceBuffers& ws) const;
  // The queries of slots 0..count-1 are scaled: plans, runs the blocks and writes slot c's values
  // to out + (c - first) * robots for c >= first; with `known` (first = 1), slot 0's values are
  // known[] and copied where a model's neighbourhood is the same as slot 0's.
  void Compute(int count, WorkspaceBuffers& ws, const double* known, double* out) const;
  class Helpers;
  struct Model;
  // One model's sum over one block of runs, sum_r coef[r] * exp(-gamma * sum_s D_s[r]), for
  // `count` candidates whose D buffers are at bases[j], added to *out[j].
  void ModelBlocks(const Model& m, int count, const std::int32_t* const* bases, const CoefBlock& cb,
                   double* const* out) const;
  // The inner loops' view of model m over the block whose coefficients are cb.
  ModelArgs Args(const Model& m, const CoefBlock& cb) const;
  // Models m0 and m1 over a block, each for one candidate (D buffers at base0, base1), at once
  // when the inner loop has a kernel for the pair (AVX-512 or AVX2, the same source count): the
  // same sums as ModelBlocks gives each, added to *out0 and *out1. False: nothing done.
  bool ModelPair(const Model& m0, const Model& m1, const std::int32_t* base0,
                 const std::int32_t* base1, const CoefBlock& cb0, const CoefBlock& cb1,
                 double* out0, double* out1) const;

  // The stacked set (FeatureSet::kStacked): a robot's one feature is the pooled MLP's logit of
  // its row, so a query computes the pooled rows and their logits once (a variant: only the rows
  // that read a moved robot) and each model's one-dimensional RBF sum in double, in
  // DecisionValue's order: the same bits as ModelBundle::Decision. The block layout above is not
  // built for it.
  struct StackedModel {
    const RbfSvm* svm = nullptr;   // the bundle's (gamma, rho, coefficients)
    double min = 0.0, span = 0.0;  // the feature's scaling
    std::vector<double> sv;        // the support vectors' served features
  };
  absl::Status InitStacked();
  // Model i's decision value for its logit.
  double StackedDecision(int robot, float logit) const;
  // One lone query in three steps (StackedStep), each split among ws.threads cores when the
  // helpers are free: the free paths, the pairs' values, then per slot its row, logit and
  // decision value into out[robot].
  struct StackedJob;
  void StackedStep(const StackedJob& job, int part) const;
  void StackedQuery(const Vec2* targets, const Parity* parity, WorkspaceBuffers& ws,
                    double* out) const;
  void EvaluateStacked(const Vec2* targets, const Parity* parity, int count, WorkspaceBuffers& ws,
                       double* out) const;
  void EvaluateStackedVariants(const Vec2* reference_targets, const Parity* reference_parity,
                               const double* reference_values, const Vec2* targets,
                               const Parity* parity, int count, WorkspaceBuffers& ws,
                               double* out) const;
  bool stacked_ = false;
  MlpKernel mlp_kernel_ = MlpKernel::kPortable;    // the MLP's loops (isa_'s)
  std::vector<StackedModel> stacked_models_;       // robots
  std::vector<std::vector<int>> stacked_readers_;  // robots: the slots whose rows read each

  struct Source {
    int first_component = 0;
    int components = 0;
  };
  struct Model {
    double neg_gamma = 0.0;        // -gamma in the squared feature quantum (EvaluateExactly)
    double neg_gamma_fixed = 0.0;  // -gamma in the fixed-point D unit
    float scale_hi = 0.0f, scale_lo = 0.0f;    // ModelArgs
    float pos_value = 0.0f, neg_value = 0.0f;  // the model's most common coefficients (CoefBlock)
    double rho = 0.0;
    bool has_support_vectors = false;
    std::vector<int> sources;
    std::vector<int> offsets;  // sources[t] * kBlockRuns: the rows in a candidate's D buffer
  };
  // How a query component is made from the assignment.
  struct Component {
    enum Kind : std::uint8_t { kX, kY, kParity, kClearance, kRing } kind = kX;
    // kX, kY, kParity: the robot; kClearance: the first robot of the pair; kRing: the neighbour
    // whose closest approach to its other neighbours it is
    int robot = 0;
    int other = 0;  // kClearance: the second robot; kRing: the robot left out (the model's)
    double min = 0.0;
    double span = 0.0;
  };

  std::shared_ptr<const ModelBundle> bundle_;
  int robots_ = 0;
  int runs_ = 0;
  int padded_runs_ = 0;         // runs rounded up to a whole block
  bool pair_features_ = false;  // clearance or approach features, one per neighbour pair
  bool approach_ = false;       // ... computed along the free paths (FeatureBuilder::PairFeature)
  bool ring_ = false;           // and second-ring features (FeatureBuilder::RingFeature)
  // kRing components: the kClearance components whose minimum each is (ring_pairs_[c]).
  std::vector<std::vector<int>> ring_pairs_;
  std::vector<int> pair_components_;  // the kClearance components, ascending
  std::vector<Source> sources_;
  std::vector<Component> components_;
  std::vector<Model> models_;
  // Block-major, so that one block's data is contiguous: value of component c in run r at
  // [(r / kBlockRuns) * components + c] * kBlockRuns + r % kBlockRuns.
  size_t ValueIndex(size_t c, int run) const {
    return ((static_cast<size_t>(run / kBlockRuns) * components_.size() + c) * kBlockRuns) +
           static_cast<size_t>(run % kBlockRuns);
  }
  // The support-vector runs' scaled values in units of kFeatureQuantum (ValueIndex): the
  // bundle's served features exactly. Queries are scaled to the same units (x 16384) and the
  // units' square folded into neg_gamma (a power of two: no rounding changes).
  std::vector<std::int16_t> values_;
  // Coefficients: coef_blocks_[block * robots + robot], and the coefficients the blocks list
  // (block-major, then robot, then run; 16 zeros after the last, for whole-register loads).
  std::vector<CoefBlock> coef_blocks_;
  std::vector<float> other_coefs_;
  std::vector<int> active_;                         // models with support vectors
  std::vector<int> component_source_;               // components: the source each belongs to
  std::vector<std::vector<int>> robot_components_;  // robots: the components each moves
  std::vector<std::vector<int>> source_models_;     // sources: the active models reading each
  // A lone query's sources (PlanBatch's need list when it computes every active model).
  std::vector<int> lone_need_;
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
  EvaluatorIsa isa_ = EvaluatorIsa::kPortable;
  // RunBlocks fetches the next block's stored values while a block's models run (Create).
  bool prefetch_ = false;
};

}  // namespace astroconv::internal

#endif  // ASTROCONV_CORE_EVAL_INTERNAL_EVALUATOR_H_
