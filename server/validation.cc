#include "server/validation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>

#include "absl/strings/str_format.h"
#include "proto/parity.h"

namespace astroconv::server {
namespace {

constexpr int kWidestPositionerId = (1 << 21) - 1;  // a 3-byte varint

grpc::Status Invalid(const std::string& message) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message);
}

const char* ParityName(Parity p) {
  return p == Parity::kClockwise ? "PARITY_CLOCKWISE" : "PARITY_COUNTER_CLOCKWISE";
}

// The robot a target or configuration entry names (by robot_id, or by positioner_id).
grpc::Status RobotNamed(int robot_id, int positioner_id, const LayoutRules& rules,
                        const std::string& field, int* id) {
  const int n = rules.robots();
  if (positioner_id != 0) {
    if (rules.robot_of_positioner.empty()) {
      return Invalid(absl::StrFormat(
          "%s.positioner_id: this bundle does not name its robots by SDSS-V positioner ids "
          "(only sdss-v-apo bundles do); give robot_id (0..%d)",
          field, n - 1));
    }
    if (robot_id != 0) {
      return Invalid(absl::StrFormat("%s: both robot_id %d and positioner_id %d; give one of them",
                                     field, robot_id, positioner_id));
    }
    auto it = rules.robot_of_positioner.find(positioner_id);
    if (it == rules.robot_of_positioner.end()) {
      return Invalid(
          absl::StrFormat("%s.positioner_id: unknown positioner %d", field, positioner_id));
    }
    *id = it->second;
    return grpc::Status::OK;
  }
  if (robot_id < 0 || robot_id >= n) {
    return Invalid(absl::StrFormat("%s.robot_id: unknown robot %d (the layout has robots 0..%d)",
                                   field, robot_id, n - 1));
  }
  *id = robot_id;
  return grpc::Status::OK;
}

}  // namespace

grpc::Status ToTargets(const v1::Assignment& assignment, const LayoutRules& rules,
                       const std::string& where, Vec2* targets, Parity* parity,
                       std::uint8_t* offline) {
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
    const std::string field = absl::StrFormat("%s.targets[%d]", where, k);
    int id = 0;
    if (grpc::Status s = RobotNamed(t.robot_id(), t.positioner_id(), rules, field, &id); !s.ok())
      return s;
    int& first = seen[static_cast<size_t>(id)];
    if (first >= 0) {
      return Invalid(absl::StrFormat("%s.%s: robot %d given twice (also %s.targets[%d])", field,
                                     t.positioner_id() != 0 ? "positioner_id" : "robot_id", id,
                                     where, first));
    }
    first = k;
    if (t.offline() && offline == nullptr) {
      return Invalid(absl::StrFormat(
          "%s (robot %d).offline: offline robots are taken by Predict only", field, id));
    }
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
    // An offline robot stands where it is, in whichever parity.
    if (rules.scenario == Scenario::kConstrained && p != rules.constrained_parity && !t.offline()) {
      return Invalid(absl::StrFormat(
          "%s (robot %d).parity: the constrained bundle was trained with %s for every robot", field,
          id, ParityName(rules.constrained_parity)));
    }
    targets[id] = target;
    parity[id] = p;
    if (offline != nullptr) offline[id] = t.offline() ? 1 : 0;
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

grpc::Status ConfigurationToAssignment(const v1::Configuration& configuration,
                                       const LayoutRules& rules, v1::Assignment* assignment) {
  if (configuration.label().size() > kMaxLabelBytes) {
    return Invalid(absl::StrFormat("configuration.label: %d bytes; a label has at most %d",
                                   configuration.label().size(), kMaxLabelBytes));
  }
  const double buffer = configuration.collision_buffer_mm();
  if (!(std::abs(buffer - rules.collision_buffer_mm) <= 1e-9)) {
    return Invalid(absl::StrFormat(
        "configuration.collision_buffer_mm: %.7g mm, but the bundle was trained with a collision "
        "buffer of %.7g mm; its predictions hold for that buffer only",
        buffer, rules.collision_buffer_mm));
  }
  assignment->Clear();
  assignment->set_label(configuration.label());
  for (int k = 0; k < configuration.robots_size(); ++k) {
    const v1::RobotConfiguration& c = configuration.robots(k);
    const std::string field = absl::StrFormat("configuration.robots[%d]", k);
    int id = 0;
    if (grpc::Status s = RobotNamed(c.robot_id(), c.positioner_id(), rules, field, &id); !s.ok())
      return s;
    const double a = c.alpha_deg(), b = c.beta_deg();
    if (!(a >= 0.0 && a <= 360.0) || !(b >= 0.0 && b <= 360.0)) {
      return Invalid(absl::StrFormat(
          "%s (robot %d): alpha %.7g, beta %.7g deg; both must be in [0, 360]", field, id, a, b));
    }
    if (!c.is_offline()) {
      const double da = c.dest_alpha_deg(), db = c.dest_beta_deg();
      const bool folded =
          (std::abs(da) <= 1e-6 || std::abs(da - 360.0) <= 1e-6) && std::abs(db - 180.0) <= 1e-6;
      if (!folded) {
        return Invalid(absl::StrFormat(
            "%s (robot %d): destination (%.7g, %.7g) deg; astroconv predicts the coordination "
            "between the folded formation (0, 180) and the targets",
            field, id, da, db));
      }
    }
    // Beta 180 (folded) lies in both halves: a constrained bundle's own parity, else clockwise.
    Parity p = b < 180.0 ? Parity::kClockwise : Parity::kCounterClockwise;
    if (b == 180.0)
      p = rules.scenario == Scenario::kConstrained ? rules.constrained_parity : Parity::kClockwise;
    if (rules.scenario == Scenario::kConstrained && p != rules.constrained_parity &&
        !c.is_offline()) {
      return Invalid(absl::StrFormat(
          "%s (robot %d): beta %.7g deg is the %s parity; the constrained bundle was trained with "
          "%s for every robot",
          field, id, b, ParityName(p), ParityName(rules.constrained_parity)));
    }
    const Vec2 target =
        ForwardKinematics(rules.arms, rules.bases[static_cast<size_t>(id)], Pose{a, b});
    v1::RobotTarget* t = assignment->add_targets();
    t->set_robot_id(id);
    t->set_x_mm(target.x);
    t->set_y_mm(target.y);
    t->set_parity(ToProtoParity(p));
    t->set_offline(c.is_offline());
  }
  return grpc::Status::OK;
}

long long MaxLegitimateRequestBytes(int robots, int max_candidates) {
  v1::Assignment widest;
  widest.set_label(std::string(kMaxLabelBytes, 'x'));
  for (int k = 0; k < robots; ++k) {
    v1::RobotTarget* t = widest.add_targets();
    // Named by robot id or by positioner id, whichever encodes longer (positioner ids below
    // kWidestPositionerId, SDSS-V's are 4 digits).
    if (robots - 1 > kWidestPositionerId) {
      t->set_robot_id(robots - 1);
    } else {
      t->set_positioner_id(kWidestPositionerId);
    }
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
  for (v1::RobotTarget& t : *predict.mutable_assignment()->mutable_targets()) t.set_offline(true);
  predict.set_min_convergence_rate(0.5);
  predict.set_omit_robots(true);
  // A configuration instead: every robot by its widest positioner id, all angles set.
  v1::PredictRequest configured;
  v1::Configuration* c = configured.mutable_configuration();
  c->set_label(std::string(kMaxLabelBytes, 'x'));
  c->set_collision_buffer_mm(2.0);
  for (int k = 0; k < robots; ++k) {
    v1::RobotConfiguration* r = c->add_robots();
    r->set_positioner_id(kWidestPositionerId);
    r->set_alpha_deg(1.0);
    r->set_beta_deg(1.0);
    r->set_dest_alpha_deg(1.0);
    r->set_dest_beta_deg(1.0);
    r->set_is_offline(true);
  }
  configured.set_min_convergence_rate(0.5);
  configured.set_omit_robots(true);
  return std::max({rank, static_cast<long long>(predict.ByteSizeLong()),
                   static_cast<long long>(configured.ByteSizeLong())});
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

grpc::Status ToField(const v1::OptimizeRequest& request, const LayoutRules& rules,
                     const FocalPlane& plane, std::optional<Field>* field) {
  const int k = request.field_size();
  if (k == 0) return Invalid("field: empty; give the field's targets (1 or more)");
  if (k > rules.max_field_targets) {
    return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        absl::StrFormat("field: %d targets; this server takes at most %d a call "
                                        "(--max-field-targets)",
                                        k, rules.max_field_targets));
  }
  std::vector<FieldTarget> targets(static_cast<size_t>(k));
  for (int i = 0; i < k; ++i) {
    const v1::FieldTarget& t = request.field(i);
    if (t.priority() < 1 || t.priority() > 100) {
      return Invalid(absl::StrFormat("field[%d] (target %d).priority: %d; it must be 1..100", i,
                                     t.target_id(), t.priority()));
    }
    targets[static_cast<size_t>(i)] = {t.target_id(), {t.x_mm(), t.y_mm()}, t.priority()};
  }
  auto f = Field::FromTargets(plane, rules.arms, std::move(targets));
  if (!f.ok()) return Invalid("field: " + std::string(f.status().message()));
  if (f->targets().empty()) return Invalid("field: no target is in any robot's reach");
  field->emplace(*std::move(f));
  return grpc::Status::OK;
}

grpc::Status ToPlanned(const v1::PlannedAssignment& assignment, const LayoutRules& rules,
                       const Field& field, const PlanGeometry& geometry, PlannedAssignment* out) {
  v1::Assignment plain;
  for (const v1::PlannedRobot& r : assignment.robots()) {
    v1::RobotTarget* t = plain.add_targets();
    t->set_robot_id(r.robot_id());
    t->set_x_mm(r.x_mm());
    t->set_y_mm(r.y_mm());
    t->set_parity(r.parity());
  }
  const size_t n = static_cast<size_t>(rules.robots());
  Assignment a{std::vector<Vec2>(n), std::vector<Parity>(n)};
  if (grpc::Status s = ToTargets(plain, rules, "initial", a.targets.data(), a.parity.data());
      !s.ok())
    return s;
  std::vector<long long> ids(n, std::numeric_limits<long long>::min());
  for (const v1::PlannedRobot& r : assignment.robots())
    if (r.has_target_id()) ids[static_cast<size_t>(r.robot_id())] = r.target_id();
  std::unordered_map<long long, int> index;
  for (size_t k = 0; k < field.targets().size(); ++k)
    index[field.targets()[k].id] = static_cast<int>(k);
  PlannedAssignment p;
  p.target.assign(n, kSky);
  p.position = a.targets;
  p.parity = a.parity;
  for (size_t i = 0; i < n; ++i) {
    if (ids[i] == std::numeric_limits<long long>::min()) continue;
    const auto it = index.find(ids[i]);
    if (it == index.end()) {
      return Invalid(absl::StrFormat(
          "initial (robot %d).target_id: %d is not in the field (or no robot reaches it)", i,
          ids[i]));
    }
    const Vec2 t = field.targets()[static_cast<size_t>(it->second)].position;
    if (std::abs(t.x - p.position[i].x) > 1e-3 || std::abs(t.y - p.position[i].y) > 1e-3) {
      return Invalid(absl::StrFormat(
          "initial (robot %d): position (%.6f, %.6f) is not that of its target %d (%.6f, %.6f)", i,
          p.position[i].x, p.position[i].y, ids[i], t.x, t.y));
    }
    p.target[i] = it->second;
    p.position[i] = t;
  }
  if (absl::Status s = geometry.Check(p, field); !s.ok())
    return Invalid("initial: " + std::string(s.message()));
  *out = std::move(p);
  return grpc::Status::OK;
}

grpc::Status ValidateOptimize(const v1::OptimizeRequest& request, const LayoutRules& rules) {
  switch (request.mode()) {
    case v1::OPTIMIZE_MODE_UNSPECIFIED:
    case v1::OPTIMIZE_MODE_KEEP_COUNTS:
    case v1::OPTIMIZE_MODE_TRADE:
      if (request.budget_ms() < 1 || request.budget_ms() > 60000) {
        return Invalid(
            absl::StrFormat("budget_ms: %d; it must be 1..60000 ms", request.budget_ms()));
      }
      if (request.deadlocked_robots_size() > 0)
        return Invalid("deadlocked_robots: only for OPTIMIZE_MODE_REPAIR");
      break;
    case v1::OPTIMIZE_MODE_REPAIR:
      if (!request.has_initial())
        return Invalid("initial: required by OPTIMIZE_MODE_REPAIR (the assignment that was run)");
      if (request.deadlocked_robots_size() == 0)
        return Invalid(
            "deadlocked_robots: empty; OPTIMIZE_MODE_REPAIR needs the robots that "
            "deadlocked");
      for (int k = 0; k < request.deadlocked_robots_size(); ++k) {
        const int r = request.deadlocked_robots(k);
        if (r < 0 || r >= rules.robots()) {
          return Invalid(absl::StrFormat(
              "deadlocked_robots[%d]: unknown robot %d (the layout has robots 0..%d)", k, r,
              rules.robots() - 1));
        }
      }
      if (request.repair_changes() < 0 || request.repair_changes() > rules.robots()) {
        return Invalid(absl::StrFormat("repair_changes: %d; it must be 0..%d",
                                       request.repair_changes(), rules.robots()));
      }
      break;
    default:
      return Invalid(absl::StrFormat("mode: invalid value %d", static_cast<int>(request.mode())));
  }
  return grpc::Status::OK;
}

}  // namespace astroconv::server
