#include "core/eval/fast_evaluator.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_format.h"
#include "core/base/cpu.h"
#include "core/base/status_macros.h"
#include "core/eval/internal/evaluator.h"
#include "core/eval/internal/kernels.h"

namespace astroconv {
namespace {

// Whether the CPU can run `isa`'s loops, and this build has them.
bool Available(EvaluatorIsa isa) {
  switch (isa) {
    // The files are built for x86-64-v4 and ASTROCONV_EVALUATOR_ARCH (x86-64-v3 by default).
    case EvaluatorIsa::kAvx512:
      return internal::Avx512Built() && CpuHasX86_64V4();
    case EvaluatorIsa::kAvx2:
      return internal::Avx2Built() && CpuHasX86_64V3();
    case EvaluatorIsa::kPortable:
      return true;
  }
  return false;
}

}  // namespace

const char* EvaluatorIsaName(EvaluatorIsa isa) {
  switch (isa) {
    case EvaluatorIsa::kAvx512:
      return "avx512";
    case EvaluatorIsa::kAvx2:
      return "avx2";
    case EvaluatorIsa::kPortable:
      break;
  }
  return "portable";
}

absl::StatusOr<EvaluatorIsa> ParseEvaluatorIsa(std::string_view name) {
  for (EvaluatorIsa isa : {EvaluatorIsa::kAvx512, EvaluatorIsa::kAvx2, EvaluatorIsa::kPortable}) {
    if (name == EvaluatorIsaName(isa)) return isa;
  }
  return absl::InvalidArgumentError(absl::StrFormat(
      "evaluator instruction set must be avx512, avx2 or portable, got '%s'", name));
}

EvaluatorIsa BestEvaluatorIsa() {
  for (EvaluatorIsa isa : {EvaluatorIsa::kAvx512, EvaluatorIsa::kAvx2}) {
    if (Available(isa)) return isa;
  }
  return EvaluatorIsa::kPortable;
}

FastEvaluator::FastEvaluator(std::unique_ptr<internal::Evaluator> impl) : impl_(std::move(impl)) {}
FastEvaluator::~FastEvaluator() = default;

absl::StatusOr<std::unique_ptr<FastEvaluator>> FastEvaluator::Create(
    std::shared_ptr<const ModelBundle> bundle, Options options) {
  const EvaluatorIsa isa = options.isa.value_or(BestEvaluatorIsa());
  if (!Available(isa)) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "the evaluator's %s loops need a CPU with %s and a build for x86-64", EvaluatorIsaName(isa),
        isa == EvaluatorIsa::kAvx512 ? "AVX-512F" : "AVX2 and FMA"));
  }
  ASTROCONV_ASSIGN_OR_RETURN(
      auto impl, internal::Evaluator::Create(std::move(bundle), std::max(1, options.threads), isa,
                                             options.prefetch));
  return std::unique_ptr<FastEvaluator>(new FastEvaluator(std::move(impl)));
}

FastEvaluator::Workspace::Workspace(std::unique_ptr<internal::WorkspaceBuffers> buffers)
    : buffers_(std::move(buffers)) {}
FastEvaluator::Workspace::~Workspace() = default;
int FastEvaluator::Workspace::max_batch() const { return buffers_->max_batch; }
void FastEvaluator::Workspace::set_threads(int n) {
  buffers_->threads = std::clamp(n, 1, buffers_->max_threads);
}

std::unique_ptr<FastEvaluator::Workspace> FastEvaluator::NewWorkspace(int max_batch) const {
  return std::unique_ptr<Workspace>(new Workspace(impl_->NewWorkspace(max_batch)));
}

const ModelBundle& FastEvaluator::bundle() const { return impl_->bundle(); }
const char* FastEvaluator::isa() const { return EvaluatorIsaName(impl_->isa()); }
bool FastEvaluator::prefetch() const { return impl_->prefetch(); }
int FastEvaluator::robots() const { return impl_->robots(); }

void FastEvaluator::Evaluate(const Vec2* targets, const Parity* parity, int count, Workspace& ws,
                             double* out) const {
  impl_->Evaluate(targets, parity, count, *ws.buffers_, out);
}

void FastEvaluator::EvaluateVariants(const Vec2* reference_targets, const Parity* reference_parity,
                                     const double* reference_values, const Vec2* targets,
                                     const Parity* parity, int count, Workspace& ws,
                                     double* out) const {
  impl_->EvaluateVariants(reference_targets, reference_parity, reference_values, targets, parity,
                          count, *ws.buffers_, out);
}

double FastEvaluator::Probability(int robot, double decision) const {
  return impl_->Probability(robot, decision);
}

}  // namespace astroconv
