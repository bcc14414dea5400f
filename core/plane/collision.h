// The collision model shared by the target sampler, the simulator and the tests.
//
// Only the beta arm can touch anything: it is the segment from the beta joint to the fibre,
// inflated by `buffer_mm` (a capsule). Two robots collide when their beta segments are closer
// than 2 * buffer_mm; a robot and a fiducial collide when the fiducial point is closer than
// buffer_mm + fiducial_radius_mm to the robot's beta segment. "Clearance" is the distance left
// before contact: negative means a collision. docs/SIMULATOR.md describes the model.
#ifndef ASTROCONV_CORE_PLANE_COLLISION_H_
#define ASTROCONV_CORE_PLANE_COLLISION_H_

#include <cmath>

#include "core/plane/geometry.h"
#include "core/plane/robot.h"

namespace astroconv {

struct CollisionModel {
  double buffer_mm = 2.0;
  double fiducial_radius_mm = 1.5;

  // Distance two beta capsules can still close before they touch (< 0: collision).
  double RobotClearance(const Segment& a, const Segment& b) const {
    return SegmentDistance(a, b) - 2.0 * buffer_mm;
  }
  // Distance a beta capsule can still close on a fiducial before it touches (< 0: collision).
  double FiducialClearance(Vec2 fiducial, const Segment& beta) const {
    return std::sqrt(PointSegmentDistanceSq(fiducial, beta)) - (buffer_mm + fiducial_radius_mm);
  }
  bool RobotsCollide(const Segment& a, const Segment& b) const {
    return RobotClearance(a, b) < 0.0;
  }
  bool FiducialCollides(Vec2 fiducial, const Segment& beta) const {
    return FiducialClearance(fiducial, beta) < 0.0;
  }
  // Bases farther apart than this can never collide, whatever their poses.
  double RobotPairRangeMm(const ArmLengths& arms) const {
    return 2.0 * arms.max_reach_mm() + 2.0 * buffer_mm;
  }
  // A fiducial farther than this from a base can never touch that robot.
  double FiducialRangeMm(const ArmLengths& arms) const {
    return arms.max_reach_mm() + buffer_mm + fiducial_radius_mm;
  }
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLANE_COLLISION_H_
