#include "core/model/features.h"

#include <algorithm>
#include <limits>
#include <optional>
#include <string>

#include "absl/strings/str_format.h"

namespace astroconv {

std::string_view FeatureSetName(FeatureSet set) {
  return set == FeatureSet::kClearance ? "clearance" : "paper";
}

absl::StatusOr<FeatureSet> ParseFeatureSet(std::string_view name) {
  if (name == "paper") return FeatureSet::kPaper;
  if (name == "clearance") return FeatureSet::kClearance;
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown feature set '%s' (expected paper or clearance)", std::string(name)));
}

FeatureBuilder::FeatureBuilder(const FocalPlane& plane, bool with_parity, ParityEncoding encoding,
                               FeatureOptions options)
    : with_parity_(with_parity), encoding_(encoding), options_(options) {
  hoods_.resize(static_cast<size_t>(plane.robot_count()));
  bases_.resize(static_cast<size_t>(plane.robot_count()));
  for (const RobotSite& r : plane.robots()) {
    bases_[static_cast<size_t>(r.id)] = r.base;
    auto& h = hoods_[static_cast<size_t>(r.id)];
    h.push_back(r.id);
    h.insert(h.end(), r.neighbours.begin(), r.neighbours.end());  // already ascending
  }
}

int FeatureBuilder::Dimension(int robot) const {
  const int n = static_cast<int>(Neighbourhood(robot).size());
  return n * PerRobot() + (options_.set == FeatureSet::kClearance ? n - 1 : 0);
}

void FeatureBuilder::Raw(int robot, const Vec2* targets, const Parity* parity, double* out) const {
  for (int id : Neighbourhood(robot)) {
    const Vec2 t = targets[id];
    *out++ = t.x;
    *out++ = t.y;
    if (with_parity_) *out++ = parity[id] == Parity::kClockwise ? 0.0 : 1.0;
  }
  if (options_.set != FeatureSet::kClearance) return;
  const std::vector<int>& hood = Neighbourhood(robot);
  const std::optional<Segment> own = TargetBetaArm(robot, targets[robot], parity[robot]);
  for (size_t j = 1; j < hood.size(); ++j) {
    const std::optional<Segment> other = TargetBetaArm(hood[j], targets[hood[j]], parity[hood[j]]);
    // The lower id's arm first, as the fast evaluator does: a segment distance can differ in its
    // last bit with the arguments swapped, and the two robots' models must see the same value
    // (their scalings are one component when served).
    *out++ = robot < hood[j] ? ClippedClearance(own, other) : ClippedClearance(other, own);
  }
}

std::optional<Segment> FeatureBuilder::TargetBetaArm(int id, Vec2 target, Parity parity) const {
  const Vec2 base = bases_[static_cast<size_t>(id)];
  auto pose = InverseKinematics(options_.arms, base, target, parity);
  if (!pose.ok()) return std::nullopt;
  return BetaArm(options_.arms, base, *pose);
}

double FeatureBuilder::ClippedClearance(const std::optional<Segment>& a,
                                        const std::optional<Segment>& b) const {
  if (!a || !b) return options_.clearance_clip_mm;
  return std::clamp(options_.collision.RobotClearance(*a, *b), 0.0, options_.clearance_clip_mm);
}

FeatureScaling FeatureBuilder::FitScaling(int robot, const std::vector<double>& rows) const {
  const size_t d = static_cast<size_t>(Dimension(robot));
  FeatureScaling s;
  s.min.assign(d, std::numeric_limits<double>::infinity());
  s.max.assign(d, -std::numeric_limits<double>::infinity());
  for (size_t r = 0; r + d <= rows.size(); r += d) {
    for (size_t k = 0; k < d; ++k) {
      s.min[k] = std::min(s.min[k], rows[r + k]);
      s.max[k] = std::max(s.max[k], rows[r + k]);
    }
  }
  for (size_t k = 0; k < d; ++k) {
    if (IsParity(robot, static_cast<int>(k)) || rows.empty()) s.min[k] = s.max[k] = 0.0;
  }
  return s;
}

void FeatureBuilder::Scale(int robot, const FeatureScaling& scaling, double* f) const {
  const int d = Dimension(robot);
  for (int k = 0; k < d; ++k) {
    const size_t kk = static_cast<size_t>(k);
    if (IsParity(robot, k)) {
      f[k] = encoding_.Value(f[k] < 0.5 ? Parity::kClockwise : Parity::kCounterClockwise);
      continue;
    }
    f[k] = MinMaxScale(f[k], scaling.min[kk], scaling.max[kk] - scaling.min[kk]);
  }
}

}  // namespace astroconv
