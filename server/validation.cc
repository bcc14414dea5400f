#include "server/validation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "absl/strings/str_format.h"

namespace astroconv::server {
namespace {

grpc::Status Invalid(const std::string& message) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message);
}

const char* ParityName(Parity p) {
  return p == Parity::kClockwise ? "PARITY_CLOCKWISE" : "PARITY_COUNTER_CLOCKWISE";
}

}  // namespace

grpc::Status ToTargets(const v1::Assignment& assignment, const LayoutRules& rules,
                       const std::string& where, Vec2* targets, Parity* parity) {
  const int n = rules.robots();
  if (assignment.label().size() > kMaxLabelBytes) {
    return Invalid(absl::StrFormat("%s.label: %d bytes; a label has at most %d", where,
                                   assignment.label().size(), kMaxLabelBytes));
  }
  const int given = assignment.targets_size();
  if (given == 0) {
    return Invalid(absl::StrFormat(
        "%s.targets: empty; give every robot of the layout (0..%d) exactly once", where, n - 1));
  }
  std::vector<int> seen(static_cast<size_t>(n), -1);
  for (int k = 0; k < given; ++k) {
    const v1::RobotTarget& t = assignment.targets(k);
    const int id = t.robot_id();
    const std::string field = absl::StrFormat("%s.targets[%d]", where, k);
    if (id < 0 || id >= n) {
      return Invalid(absl::StrFormat("%s.robot_id: unknown robot %d (the layout has robots 0..%d)",
                                     field, id, n - 1));
    }
    int& first = seen[static_cast<size_t>(id)];
    if (first >= 0) {
      return Invalid(absl::StrFormat("%s.robot_id: robot %d given twice (also %s.targets[%d])",
                                     field, id, where, first));
    }
    first = k;
    if (!std::isfinite(t.x_mm()))
      return Invalid(absl::StrFormat("%s (robot %d).x_mm: not a finite number", field, id));
    if (!std::isfinite(t.y_mm()))
      return Invalid(absl::StrFormat("%s (robot %d).y_mm: not a finite number", field, id));
    const Vec2 target{t.x_mm(), t.y_mm()};
    const Vec2 base = rules.bases[static_cast<size_t>(id)];
    if (!IsReachable(rules.arms, base, target)) {
      // %.7g and hypot: a coordinate of 1e308 prints as 1e+308, not 309 digits, and its
      // distance as a number rather than inf.
      return Invalid(absl::StrFormat(
          "%s (robot %d): target (%.7g, %.7g) is %.7g mm from the robot's base; its reach is "
          "%.1f..%.1f mm",
          field, id, target.x, target.y, std::hypot(target.x - base.x, target.y - base.y),
          rules.arms.min_reach_mm(), rules.arms.max_reach_mm()));
    }
    Parity p = rules.constrained_parity;
    switch (t.parity()) {
      case v1::PARITY_UNSPECIFIED:
        if (rules.scenario == Scenario::kGeneralized) {
          return Invalid(
              absl::StrFormat("%s (robot %d).parity: required by a generalized bundle "
                              "(PARITY_CLOCKWISE or PARITY_COUNTER_CLOCKWISE)",
                              field, id));
        }
        break;
      case v1::PARITY_CLOCKWISE:
        p = Parity::kClockwise;
        break;
      case v1::PARITY_COUNTER_CLOCKWISE:
        p = Parity::kCounterClockwise;
        break;
      default:
        return Invalid(absl::StrFormat("%s (robot %d).parity: invalid value %d", field, id,
                                       static_cast<int>(t.parity())));
    }
    if (rules.scenario == Scenario::kConstrained && p != rules.constrained_parity) {
      return Invalid(absl::StrFormat(
          "%s (robot %d).parity: the constrained bundle was trained with %s for every robot", field,
          id, ParityName(rules.constrained_parity)));
    }
    targets[id] = target;
    parity[id] = p;
  }
  if (given != n) {
    for (int id = 0; id < n; ++id) {
      if (seen[static_cast<size_t>(id)] < 0) {
        return Invalid(absl::StrFormat(
            "%s.targets: robot %d missing (%d of %d robots given; every robot exactly once)", where,
            id, given, n));
      }
    }
  }
  return grpc::Status::OK;
}

long long MaxLegitimateRequestBytes(int robots, int max_candidates) {
  v1::Assignment widest;
  widest.set_label(std::string(kMaxLabelBytes, 'x'));
  for (int k = 0; k < robots; ++k) {
    v1::RobotTarget* t = widest.add_targets();
    t->set_robot_id(robots - 1);
    t->set_x_mm(1.0);
    t->set_y_mm(1.0);
    t->set_parity(v1::PARITY_COUNTER_CLOCKWISE);
  }
  // RankRequest: one field header per candidate (tag and length) and the assignment itself.
  v1::RankRequest one;
  *one.add_candidates() = widest;
  const long long candidate = static_cast<long long>(one.ByteSizeLong());
  v1::RankRequest rest;
  rest.set_min_convergence_rate(0.5);
  rest.set_top_k(std::numeric_limits<int>::max());
  const long long rank =
      candidate * std::max(1, max_candidates) + static_cast<long long>(rest.ByteSizeLong());
  v1::PredictRequest predict;
  *predict.mutable_assignment() = widest;
  predict.set_min_convergence_rate(0.5);
  predict.set_omit_robots(true);
  return std::max(rank, static_cast<long long>(predict.ByteSizeLong()));
}

grpc::Status ValidateThreshold(bool has_threshold, double threshold) {
  if (has_threshold && !(threshold >= 0.0 && threshold <= 1.0)) {
    return Invalid(absl::StrFormat("min_convergence_rate: %g is not in [0, 1]", threshold));
  }
  return grpc::Status::OK;
}

grpc::Status ValidateRank(const v1::RankRequest& request, const LayoutRules& rules) {
  if (request.candidates_size() == 0)
    return Invalid("candidates: empty; give at least one assignment");
  if (request.candidates_size() > rules.max_candidates) {
    return Invalid(
        absl::StrFormat("candidates: %d assignments; this server takes at most %d per call",
                        request.candidates_size(), rules.max_candidates));
  }
  if (request.top_k() < 0)
    return Invalid(absl::StrFormat("top_k: %d is negative", request.top_k()));
  return ValidateThreshold(request.has_min_convergence_rate(), request.min_convergence_rate());
}

}  // namespace astroconv::server
