#include "core/learn/bundle_builder.h"

#include <utility>

namespace astroconv {

absl::StatusOr<ModelBundle> BuildBundle(BundleInfo info, const Dataset& training,
                                        std::vector<RobotModel> models) {
  SupportVectorRuns runs;
  runs.bases = training.header().bases;
  runs.target = [&training](int run, int robot) { return training.target(run, robot); };
  runs.parity = [&training](int run, int robot) { return training.parity(run, robot); };
  return ModelBundle::Build(std::move(info), runs, std::move(models));
}

}  // namespace astroconv
