// Request validation: turns the API's assignments into the evaluator's arrays, or a clear
// INVALID_ARGUMENT naming the robot and the field. Pure functions of the request and the served
// layout (no gRPC server state), so the fuzzer (tests/fuzz) drives them directly.
//
// Rules (docs/SERVING.md):
// - an assignment gives every robot of the layout exactly once, in any order (no partial
//   assignments: a robot without a science target still gets a parking target);
// - coordinates are finite and the target lies in the robot's reach annulus;
// - parity: a generalized bundle needs CLOCKWISE or COUNTER_CLOCKWISE for every robot; a
//   constrained bundle takes UNSPECIFIED or the single parity it was trained with;
// - a robot is named by robot_id, or by positioner_id (then robot_id is 0) for bundles that
//   record SDSS-V's names;
// - offline robots (fixed obstacles) are taken by Predict only;
// - a label has at most kMaxLabelBytes bytes;
// - min_convergence_rate, when present, is in [0, 1]; RankAssignments takes 1..max_candidates
//   candidates and top_k >= 0.
#ifndef ASTROCONV_SERVER_VALIDATION_H_
#define ASTROCONV_SERVER_VALIDATION_H_

#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "astroconv/v1/convergence.pb.h"
#include "core/plan/field.h"
#include "core/plan/plan_geometry.h"
#include "core/plane/assignment.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"
#include "grpcpp/support/status.h"

namespace astroconv::server {

// The longest label an assignment may carry (a planner's candidate name, echoed back).
inline constexpr size_t kMaxLabelBytes = 256;

// The largest request a client can legitimately send to a server of `robots` robots that takes
// `max_candidates` candidates a call: a RankRequest of max_candidates assignments whose every
// target has the widest encoding (the largest robot id, nonzero coordinates, a parity) and a
// label of kMaxLabelBytes, a threshold and a top_k. Computed from the messages' encoded size,
// so it follows the .proto. The server's default message limit (docs/SERVING.md).
long long MaxLegitimateRequestBytes(int robots, int max_candidates);

// What validation needs to know of the served bundle.
struct LayoutRules {
  std::vector<Vec2> bases;
  ArmLengths arms;
  Scenario scenario = Scenario::kConstrained;
  Parity constrained_parity = Parity::kClockwise;
  int max_candidates = 1024;
  int max_field_targets = 20000;  // OptimizeAssignment
  // SDSS-V positioner id -> robot id (empty: the bundle does not name its robots).
  std::unordered_map<int, int> robot_of_positioner;
  double collision_buffer_mm = 2.0;  // of the training runs (a Configuration must match)

  int robots() const { return static_cast<int>(bases.size()); }
};

// Fills targets[robot] and parity[robot] (robots() entries each) from `assignment`. `where`
// prefixes the field names of messages ("assignment", "candidates[3]"). `offline` (robots()
// entries): set to 1 for the offline robots; null: an offline robot is an error.
grpc::Status ToTargets(const v1::Assignment& assignment, const LayoutRules& rules,
                       const std::string& where, Vec2* targets, Parity* parity,
                       std::uint8_t* offline = nullptr);

// A kaiju-style configuration as the assignment it stands for (docs/SERVING.md): each robot's
// target is its fibre at (alpha, beta) by the kinematics, its parity from beta (clockwise for
// beta < 180, counter-clockwise above, 180 the bundle's own); offline robots keep their
// pose. Errors (INVALID_ARGUMENT naming the robot): another collision buffer than the bundle's
// (the message says which it was trained with), angles not finite or out of range, a
// destination other than the folded pose, a beta of the other parity in a constrained bundle.
// The assignment is then checked by ToTargets.
grpc::Status ConfigurationToAssignment(const v1::Configuration& configuration,
                                       const LayoutRules& rules, v1::Assignment* assignment);

grpc::Status ValidateThreshold(bool has_threshold, double threshold);

// Checks the candidate count and top_k of a RankRequest (the assignments themselves are
// checked by ToTargets).
grpc::Status ValidateRank(const v1::RankRequest& request, const LayoutRules& rules);

// OptimizeAssignment's field: 1 .. rules.max_field_targets targets (more: RESOURCE_EXHAUSTED),
// priorities 1..100, finite coordinates, unique ids (INVALID_ARGUMENT naming the target).
grpc::Status ToField(const v1::OptimizeRequest& request, const LayoutRules& rules,
                     const FocalPlane& plane, std::optional<Field>* field);
// OptimizeAssignment's initial assignment: every robot once with Predict's rules, each
// target_id in the field at its position, and the static rules (PlanGeometry::Check).
grpc::Status ToPlanned(const v1::PlannedAssignment& assignment, const LayoutRules& rules,
                       const Field& field, const PlanGeometry& geometry, PlannedAssignment* out);
// OptimizeAssignment's mode, budget and repair list.
grpc::Status ValidateOptimize(const v1::OptimizeRequest& request, const LayoutRules& rules);

}  // namespace astroconv::server

#endif  // ASTROCONV_SERVER_VALIDATION_H_
