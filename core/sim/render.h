// Pictures of one coordination run: every robot's final pose (alpha arm thin, beta arm drawn as
// its collision capsule, green when the robot converged, red when it did not), its target, and
// for robots short of their target a line from the fibre to the target; fiducials in black.
// What a person looks at to see where and why a deadlock formed.
#ifndef ASTROCONV_CORE_SIM_RENDER_H_
#define ASTROCONV_CORE_SIM_RENDER_H_

#include <string>

#include "absl/status/status.h"
#include "core/plane/collision.h"
#include "core/plane/focal_plane.h"
#include "core/plane/robot.h"
#include "core/sim/image.h"
#include "core/sim/run_record.h"

namespace astroconv {

struct RenderOptions {
  int size_px = 1600;
  std::string title;
  ArmLengths arms;
  CollisionModel collision;
};

// The run as an SVG document.
std::string RenderRunSvg(const FocalPlane& plane, const RunRecord& run,
                         const RenderOptions& options);
// The run as a raster image (no text).
Image RenderRunImage(const FocalPlane& plane, const RunRecord& run, const RenderOptions& options);

// Writes a .png or .svg file, chosen by the extension. Error: INVALID_ARGUMENT for another
// extension, or the file system's error.
absl::Status RenderRunToFile(const FocalPlane& plane, const RunRecord& run,
                             const RenderOptions& options, const std::string& path);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_SIM_RENDER_H_
