#include "core/learn/bundle_builder.h"

#include <utility>

#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"

namespace astroconv {
namespace {

constexpr double kSameMm = 1e-6;

absl::StatusOr<LayoutNames> NamesOf(const DatasetHeader& header, const FocalPlane* plane) {
  LayoutNames names;
  if (plane == nullptr) {
    for (size_t k = 0; k < header.fiducials.size(); ++k) {
      names.fiducials.push_back({static_cast<int>(k), header.fiducials[k], ""});
    }
    return names;
  }
  if (plane->robot_count() != header.robots() ||
      plane->fiducials().size() != header.fiducials.size()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "layout %s has %d robots and %d fiducials; the dataset %d and %d", plane->name(),
        plane->robot_count(), plane->fiducials().size(), header.robots(), header.fiducials.size()));
  }
  for (const RobotSite& r : plane->robots()) {
    if (Norm(r.base - header.bases[static_cast<size_t>(r.id)]) > kSameMm) {
      return absl::InvalidArgumentError(
          absl::StrFormat("layout %s: robot %d (hole %s) is not where the dataset has it",
                          plane->name(), r.id, r.hole_id));
    }
    if (r.positioner_id > 0) {
      names.positioner_ids.push_back(r.positioner_id);
      names.hole_ids.push_back(r.hole_id);
    }
  }
  for (const Fiducial& f : plane->fiducials()) {
    if (Norm(f.position - header.fiducials[static_cast<size_t>(f.id)]) > kSameMm) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "layout %s: fiducial %s is not where the dataset has it", plane->name(), f.name));
    }
    names.fiducials.push_back(f);
  }
  return names;
}

}  // namespace

absl::StatusOr<ModelBundle> BuildBundle(BundleInfo info, const Dataset& training,
                                        std::vector<RobotModel> models, const FocalPlane* plane) {
  ASTROCONV_ASSIGN_OR_RETURN(auto names, NamesOf(training.header(), plane));
  SupportVectorRuns runs;
  runs.bases = training.header().bases;
  runs.target = [&training](int run, int robot) { return training.target(run, robot); };
  runs.parity = [&training](int run, int robot) { return training.parity(run, robot); };
  return ModelBundle::Build(std::move(info), runs, std::move(models), std::move(names));
}

}  // namespace astroconv
