#include "core/model/features.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>

#include "absl/strings/str_format.h"

namespace astroconv {

std::string_view FeatureSetName(FeatureSet set) {
  switch (set) {
    case FeatureSet::kClearance:
      return "clearance";
    case FeatureSet::kApproach:
      return "approach";
    case FeatureSet::kPaper:
      break;
  }
  return "paper";
}

absl::StatusOr<FeatureSet> ParseFeatureSet(std::string_view name) {
  if (name == "paper") return FeatureSet::kPaper;
  if (name == "clearance") return FeatureSet::kClearance;
  if (name == "approach") return FeatureSet::kApproach;
  return absl::InvalidArgumentError(absl::StrFormat(
      "unknown feature set '%s' (expected paper, clearance or approach)", std::string(name)));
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
  return n * PerRobot() + (HasPairFeatures(options_.set) ? n - 1 : 0);
}

void FeatureBuilder::Raw(int robot, const Vec2* targets, const Parity* parity, double* out) const {
  for (int id : Neighbourhood(robot)) {
    const Vec2 t = targets[id];
    *out++ = t.x;
    *out++ = t.y;
    if (with_parity_) *out++ = parity[id] == Parity::kClockwise ? 0.0 : 1.0;
  }
  if (!HasPairFeatures(options_.set)) return;
  const std::vector<int>& hood = Neighbourhood(robot);
  if (options_.set == FeatureSet::kApproach) {
    const FreePath own = ApproachPath(robot, targets[robot], parity[robot]);
    for (size_t j = 1; j < hood.size(); ++j) {
      const FreePath other = ApproachPath(hood[j], targets[hood[j]], parity[hood[j]]);
      // The lower id's path first, as PairFeature and the fast evaluator take them.
      *out++ = robot < hood[j] ? ClippedApproach(own, other) : ClippedApproach(other, own);
    }
    return;
  }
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

namespace {

// A robot's pose after `t` degrees of its free path: each joint one step a tick toward the
// target by its signed travel (alpha the short way from 0, beta from the folded 180).
Pose FreePathPose(double alpha_travel, double beta_travel, double t) {
  const double a = std::copysign(std::min(t, std::abs(alpha_travel)), alpha_travel);
  const double b = 180.0 + std::copysign(std::min(t, std::abs(beta_travel)), beta_travel);
  return {a < 0.0 ? a + 360.0 : a, b};
}

}  // namespace

double FeatureBuilder::PairFeature(int lo, int hi, const Vec2* targets,
                                   const Parity* parity) const {
  if (options_.set != FeatureSet::kApproach) {
    return ClippedClearance(TargetBetaArm(lo, targets[lo], parity[lo]),
                            TargetBetaArm(hi, targets[hi], parity[hi]));
  }
  return ClippedApproach(ApproachPath(lo, targets[lo], parity[lo]),
                         ApproachPath(hi, targets[hi], parity[hi]));
}

FeatureBuilder::FreePath FeatureBuilder::ApproachPath(int id, Vec2 target, Parity parity) const {
  FreePath path;
  path.arms_ = options_.arms;
  path.base_ = bases_[static_cast<size_t>(id)];
  auto pose = InverseKinematics(options_.arms, path.base_, target, parity);
  if (!pose.ok()) return path;  // a query's unreachable target: no samples
  double da = std::fmod(pose->alpha_deg, 360.0);
  if (da > 180.0) da -= 360.0;
  path.alpha_travel_ = da;
  path.beta_travel_ = pose->beta_deg - 180.0;
  const double span = std::max(std::abs(da), std::abs(path.beta_travel_));
  // Sample k at k steps; the one at or past the span is the target pose (FreePathPose clamps each
  // joint at its target).
  path.samples_ = static_cast<int>(std::ceil(span / kApproachStepDeg)) + 1;
  path.arm_.resize(static_cast<size_t>(path.samples_));
  path.have_.assign(static_cast<size_t>(path.samples_), 0);
  return path;
}

const Segment& FeatureBuilder::FreePath::At(int k) const {
  const size_t i = static_cast<size_t>(k);
  if (!have_[i]) {
    arm_[i] =
        BetaArm(arms_, base_, FreePathPose(alpha_travel_, beta_travel_, k * kApproachStepDeg));
    have_[i] = 1;
  }
  return arm_[i];
}

double FeatureBuilder::ClippedApproach(const FreePath& a, const FreePath& b) const {
  const double clip = options_.clearance_clip_mm;
  if (a.samples() == 0 || b.samples() == 0) return clip;
  // From one sample to the next every point of either arm moves at most (l1 + l2) da + l2 db
  // (radians), so the clearance changes by at most twice that: a sample that must lie at or
  // above the clip is not computed (the clipped minimum is the same).
  const double step_rad = kApproachStepDeg * std::numbers::pi / 180.0;
  const double per_step =
      2.0 * ((options_.arms.alpha_mm + options_.arms.beta_mm) + options_.arms.beta_mm) * step_rad +
      1e-9;
  const int na = a.samples() - 1, nb = b.samples() - 1;
  const int last = std::max(na, nb);
  double closest = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= last;) {
    const double c =
        options_.collision.RobotClearance(a.At(std::min(k, na)), b.At(std::min(k, nb)));
    closest = std::min(closest, c);
    if (k == last) break;
    // The next sample that could fall below the clip (the last one is always looked at).
    const int skip = c > clip ? static_cast<int>((c - clip) / per_step) : 0;
    k = std::min(last, k + 1 + skip);
  }
  return std::clamp(closest, kApproachFloorMm, clip);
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
