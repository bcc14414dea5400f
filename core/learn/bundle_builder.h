// A model bundle from models trained on a dataset: the bundle keeps the targets and parities of
// the dataset runs its support vectors refer to (core/model/model_bundle.h).
#ifndef ASTROCONV_CORE_LEARN_BUNDLE_BUILDER_H_
#define ASTROCONV_CORE_LEARN_BUNDLE_BUILDER_H_

#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/model/model_bundle.h"
#include "core/model/robot_model.h"

namespace astroconv {

// Error: INVALID_ARGUMENT unless there is one model per robot of `training`, in robot order.
absl::StatusOr<ModelBundle> BuildBundle(BundleInfo info, const Dataset& training,
                                        std::vector<RobotModel> models);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_BUNDLE_BUILDER_H_
