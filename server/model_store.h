// The bundle being served, and its atomic replacement on reload.
//
// A ServedModel is immutable once loaded: requests take a shared_ptr snapshot and use it to the
// end, so a reload (load beside the old one, then swap) can never show a request a half-loaded
// bundle, and the old bundle is freed when its last request finishes.
#ifndef ASTROCONV_SERVER_MODEL_STORE_H_
#define ASTROCONV_SERVER_MODEL_STORE_H_

#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "astroconv/v1/convergence.pb.h"
#include "core/base/mutex.h"
#include "core/eval/fast_evaluator.h"
#include "core/model/model_bundle.h"
#include "core/plan/plan_geometry.h"
#include "core/plane/focal_plane.h"
#include "server/validation.h"

namespace astroconv::server {

struct ServedModel {
  std::shared_ptr<const ModelBundle> bundle;
  std::unique_ptr<FastEvaluator> evaluator;
  LayoutRules rules;
  // The layout rebuilt from the bundle's name, for OptimizeAssignment's static rules (fiducials
  // included); null when it cannot be rebuilt here (sdss-v-apo needs its wok tables) or its
  // bases differ from the bundle's: OptimizeAssignment then answers FAILED_PRECONDITION.
  std::unique_ptr<const FocalPlane> plane;
  std::unique_ptr<const PlanGeometry> geometry;
  std::string plane_error;
  v1::BundleRef ref;
  std::string loaded_utc;
  double load_seconds = 0.0;
};

// Loads and checks `path` (the bundle's own checksum, then the evaluator's build).
// Errors: those of ModelBundle::Load and FastEvaluator::Create.
// `query_threads`: cores one query may use (FastEvaluator::Create).
absl::StatusOr<std::shared_ptr<const ServedModel>> LoadServedModel(const std::string& path,
                                                                   int max_candidates,
                                                                   int query_threads = 1,
                                                                   int max_field_targets = 20000);

// The model info a GetModelInfo call returns.
v1::ModelInfo ModelInfoOf(const ServedModel& model);

class ModelStore {
 public:
  std::shared_ptr<const ServedModel> Get() const {
    MutexLock lock(&mu_);
    return current_;
  }
  void Set(std::shared_ptr<const ServedModel> model) {
    MutexLock lock(&mu_);
    current_.swap(model);
    // The old model (now in `model`) is released outside the lock, or by its last request.
  }

 private:
  mutable Mutex mu_;
  std::shared_ptr<const ServedModel> current_ ABSL_GUARDED_BY(mu_);
};

}  // namespace astroconv::server

#endif  // ASTROCONV_SERVER_MODEL_STORE_H_
