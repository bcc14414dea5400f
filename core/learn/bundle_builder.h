// A model bundle from models trained on a dataset: the bundle keeps the targets and parities of
// the dataset runs its support vectors refer to (core/model/model_bundle.h), the dataset's
// fiducials, and the names of a real focal plane's robots.
#ifndef ASTROCONV_CORE_LEARN_BUNDLE_BUILDER_H_
#define ASTROCONV_CORE_LEARN_BUNDLE_BUILDER_H_

#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/model/model_bundle.h"
#include "core/model/robot_model.h"
#include "core/plane/focal_plane.h"

namespace astroconv {

// `plane` (optional): the focal plane the dataset was simulated on, read from SDSS-V's tables;
// the bundle then records its positioner and hole ids and its fiducials' names.
// Error: INVALID_ARGUMENT unless there is one model per robot of `training`, in robot order, and
// `plane`'s bases and fiducials are the dataset's (within 1e-6 mm).
absl::StatusOr<ModelBundle> BuildBundle(BundleInfo info, const Dataset& training,
                                        std::vector<RobotModel> models,
                                        const FocalPlane* plane = nullptr);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_LEARN_BUNDLE_BUILDER_H_
