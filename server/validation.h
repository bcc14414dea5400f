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
// - a label has at most kMaxLabelBytes bytes;
// - min_convergence_rate, when present, is in [0, 1]; RankAssignments takes 1..max_candidates
//   candidates and top_k >= 0.
#ifndef ASTROCONV_SERVER_VALIDATION_H_
#define ASTROCONV_SERVER_VALIDATION_H_

#include <optional>
#include <string>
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

  int robots() const { return static_cast<int>(bases.size()); }
};

// Fills targets[robot] and parity[robot] (robots() entries each) from `assignment`. `where`
// prefixes the field names of messages ("assignment", "candidates[3]").
grpc::Status ToTargets(const v1::Assignment& assignment, const LayoutRules& rules,
                       const std::string& where, Vec2* targets, Parity* parity);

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
