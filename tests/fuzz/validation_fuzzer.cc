// libFuzzer target: request validation (server/validation.h) on arbitrary bytes parsed as the
// API's requests (Predict with an assignment or a configuration, RankAssignments,
// OptimizeAssignment). Whatever the bytes, validation
// must return a status (no crash, no UB, no leak) and accept only complete, finite, reachable
// assignments. Built by scripts/fuzz.sh.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <vector>

#include "astroconv/v1/convergence.pb.h"
#include "core/plan/field.h"
#include "core/plan/plan_geometry.h"
#include "core/plane/focal_plane.h"
#include "google/protobuf/stubs/logging.h"
#include "server/validation.h"

namespace {

using astroconv::Parity;
using astroconv::Vec2;
using astroconv::server::LayoutRules;

const LayoutRules& Rules(bool generalized) {
  static const LayoutRules* rules[2] = {nullptr, nullptr};
  if (rules[generalized] == nullptr) {
    auto* r = new LayoutRules();
    const astroconv::FocalPlane plane = *astroconv::FocalPlane::Hexagonal(19);
    for (const auto& site : plane.robots()) r->bases.push_back(site.base);
    r->scenario =
        generalized ? astroconv::Scenario::kGeneralized : astroconv::Scenario::kConstrained;
    r->max_candidates = 16;
    r->max_field_targets = 64;
    // Positioner ids 100 + 3 k, as a bundle of the real wok names its robots.
    for (int k = 0; k < plane.robot_count(); ++k) r->robot_of_positioner.emplace(100 + 3 * k, k);
    rules[generalized] = r;
  }
  return *rules[generalized];
}

const astroconv::FocalPlane& Plane() {
  static const astroconv::FocalPlane* plane =
      new astroconv::FocalPlane(*astroconv::FocalPlane::Hexagonal(19));
  return *plane;
}

const astroconv::PlanGeometry& Geometry() {
  static const astroconv::PlanGeometry* geometry =
      new astroconv::PlanGeometry(Plane(), astroconv::ArmLengths{}, astroconv::CollisionModel{});
  return *geometry;
}

void CheckAccepted(const astroconv::v1::Assignment& a, const LayoutRules& rules,
                   const std::vector<Vec2>& targets) {
  // Accepted: every robot exactly once, finite, reachable.
  if (a.targets_size() != rules.robots()) std::abort();
  for (int i = 0; i < rules.robots(); ++i) {
    const Vec2 t = targets[static_cast<size_t>(i)];
    if (!std::isfinite(t.x) || !std::isfinite(t.y) ||
        !astroconv::IsReachable(rules.arms, rules.bases[static_cast<size_t>(i)], t)) {
      std::abort();
    }
  }
}

}  // namespace

// Protobuf logs every string field with invalid UTF-8 it parses: quiet, the fuzzer makes many.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool generalized = (data[0] & 1) != 0;
  const LayoutRules& rules = Rules(generalized);
  std::vector<Vec2> targets(static_cast<size_t>(rules.robots()));
  std::vector<Parity> parity(static_cast<size_t>(rules.robots()));
  astroconv::v1::RankRequest rank;
  if (rank.ParseFromArray(data + 1, static_cast<int>(size - 1))) {
    if (astroconv::server::ValidateRank(rank, rules).ok()) {
      for (int k = 0; k < rank.candidates_size(); ++k) {
        if (astroconv::server::ToTargets(rank.candidates(k), rules, "candidates", targets.data(),
                                         parity.data())
                .ok()) {
          CheckAccepted(rank.candidates(k), rules, targets);
        }
      }
    }
  }
  astroconv::v1::PredictRequest predict;
  if (predict.ParseFromArray(data + 1, static_cast<int>(size - 1))) {
    (void)astroconv::server::ValidateThreshold(predict.has_min_convergence_rate(),
                                               predict.min_convergence_rate());
    std::vector<std::uint8_t> offline(static_cast<size_t>(rules.robots()));
    if (astroconv::server::ToTargets(predict.assignment(), rules, "assignment", targets.data(),
                                     parity.data(), offline.data())
            .ok()) {
      CheckAccepted(predict.assignment(), rules, targets);
    }
    // A kaiju-style configuration: converted, then checked as an assignment.
    astroconv::v1::Assignment converted;
    if (astroconv::server::ConfigurationToAssignment(predict.configuration(), rules, &converted)
            .ok() &&
        astroconv::server::ToTargets(converted, rules, "configuration", targets.data(),
                                     parity.data(), offline.data())
            .ok()) {
      CheckAccepted(converted, rules, targets);
    }
  }
  // OptimizeAssignment: the field and the initial assignment. Accepted: a field of 1..max
  // targets, and an initial assignment that keeps every static rule.
  astroconv::v1::OptimizeRequest optimize;
  if (optimize.ParseFromArray(data + 1, static_cast<int>(size - 1))) {
    (void)astroconv::server::ValidateOptimize(optimize, rules);
    std::optional<astroconv::Field> field;
    if (astroconv::server::ToField(optimize, rules, Plane(), &field).ok()) {
      if (!field || field->targets().empty() ||
          static_cast<int>(field->targets().size()) > rules.max_field_targets)
        std::abort();
      astroconv::PlannedAssignment planned;
      if (astroconv::server::ToPlanned(optimize.initial(), rules, *field, Geometry(), &planned)
              .ok() &&
          !Geometry().Check(planned, *field).ok())
        std::abort();
    }
  }
  return 0;
}
