#include "core/model/features.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>

#include "absl/strings/str_format.h"
#include "core/base/check.h"
#include "core/model/pooled_rows.h"

namespace astroconv {

struct FeatureBuilder::Stack {
  std::unique_ptr<FeatureBuilder> approach;  // the pooled rows' approach features
  std::unique_ptr<PooledNeighbourhoods> pool;
  std::vector<int> slot;  // per robot: its index in pool->robots(), -1 none
};

std::string_view FeatureSetName(FeatureSet set) {
  switch (set) {
    case FeatureSet::kClearance:
      return "clearance";
    case FeatureSet::kApproach:
      return "approach";
    case FeatureSet::kRing:
      return "ring";
    case FeatureSet::kStacked:
      return "stacked";
    case FeatureSet::kPaper:
      break;
  }
  return "paper";
}

absl::StatusOr<FeatureSet> ParseFeatureSet(std::string_view name) {
  if (name == "paper") return FeatureSet::kPaper;
  if (name == "clearance") return FeatureSet::kClearance;
  if (name == "approach") return FeatureSet::kApproach;
  if (name == "ring") return FeatureSet::kRing;
  if (name == "stacked") return FeatureSet::kStacked;
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown feature set '%s' (expected paper, clearance, approach, ring or "
                      "stacked)",
                      std::string(name)));
}

namespace {

// (cos, sin) of k * kApproachStepDeg for k = 0..kSteps-1 (a free path's joint travels at most
// 180 degrees, 60 steps).
constexpr int kSteps = 64;
const Vec2* StepDirections() {
  static const std::array<Vec2, kSteps> table = [] {
    std::array<Vec2, kSteps> t{};
    for (int k = 0; k < kSteps; ++k) {
      const double r = k * kApproachStepDeg * std::numbers::pi / 180.0;
      t[static_cast<size_t>(k)] = {std::cos(r), std::sin(r)};
    }
    return t;
  }();
  return table.data();
}

// The direction of angle a + b from the directions of a and b.
Vec2 Compose(Vec2 a, Vec2 b) { return {a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x}; }

Vec2 Direction(double deg) {
  const double r = deg * std::numbers::pi / 180.0;
  return {std::cos(r), std::sin(r)};
}

// The farthest point of a beta arm from its base with the beta joint opened by t from folded
// (beta = 180 +- t), given cos t: max(l1, |l1 + l2 e(beta)|), |l1 + l2 e(beta)|^2 being
// l1^2 + l2^2 - 2 l1 l2 cos t.
double OpenedReach(const ArmLengths& arms, double cos_t) {
  const double l1 = arms.alpha_mm, l2 = arms.beta_mm;
  return std::max(l1, std::sqrt(std::max(0.0, l1 * l1 + l2 * l2 - 2.0 * l1 * l2 * cos_t)));
}

}  // namespace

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
  // The beta arm's farthest point from the base with the joint opened by k steps from folded.
  static_assert(std::tuple_size_v<decltype(step_reach_)> == kSteps);
  for (size_t k = 0; k < step_reach_.size(); ++k)
    step_reach_[k] = OpenedReach(options_.arms, StepDirections()[k].x);
  reads_.resize(hoods_.size());
  for (size_t i = 0; i < hoods_.size(); ++i) {
    std::vector<int>& reads = reads_[i];
    for (int j : hoods_[i]) {
      if (!HasRingFeatures(options_.set) || j == static_cast<int>(i)) {
        reads.push_back(j);
        continue;
      }
      const auto& hj = hoods_[static_cast<size_t>(j)];
      reads.insert(reads.end(), hj.begin(), hj.end());
    }
    std::sort(reads.begin(), reads.end());
    reads.erase(std::unique(reads.begin(), reads.end()), reads.end());
  }
  if (!IsStacked(options_.set)) return;
  auto stack = std::make_shared<Stack>();
  FeatureOptions approach = options_;
  approach.set = FeatureSet::kApproach;
  approach.stack = nullptr;
  stack->approach = std::make_unique<FeatureBuilder>(plane, with_parity, encoding, approach);
  stack->pool = std::make_unique<PooledNeighbourhoods>(plane, *stack->approach, PoolScope::kAll);
  stack->slot.assign(hoods_.size(), -1);
  for (size_t k = 0; k < stack->pool->robots().size(); ++k) {
    const int id = stack->pool->robots()[k];
    stack->slot[static_cast<size_t>(id)] = static_cast<int>(k);
    reads_[static_cast<size_t>(id)] = stack->pool->Reads(k);
  }
  stack_ = std::move(stack);
}

const PooledNeighbourhoods* FeatureBuilder::pooled_rows() const {
  return stack_ ? stack_->pool.get() : nullptr;
}

const Mlp* FeatureBuilder::stacked_mlp() const {
  return stack_ && options_.stack ? &options_.stack->mlp : nullptr;
}

int FeatureBuilder::StackedSlot(int robot) const {
  return stack_ ? stack_->slot[static_cast<size_t>(robot)] : -1;
}

double FeatureBuilder::StackedValue(float logit) {
  return std::clamp(static_cast<double>(logit), -kStackedLogitClip, kStackedLogitClip);
}

absl::Status FeatureBuilder::CheckStacked() const {
  if (!IsStacked(options_.set)) return absl::OkStatus();
  if (!options_.stack)
    return absl::FailedPreconditionError("the stacked feature set needs a pooled MLP");
  const Mlp& mlp = options_.stack->mlp;
  if (mlp.sizes.size() < 2 || mlp.sizes.back() != 1 ||
      *std::min_element(mlp.sizes.begin(), mlp.sizes.end()) < 1 ||
      mlp.params.size() != Mlp::ParamCount(mlp.sizes)) {
    return absl::FailedPreconditionError("the stacked set's MLP has malformed layers");
  }
  if (mlp.inputs() != stack_->pool->dimension()) {
    return absl::FailedPreconditionError(
        absl::StrFormat("the stacked set's MLP takes %d inputs; the pooled rows of all robots "
                        "(approach features%s) have %d",
                        mlp.inputs(), with_parity_ ? ", parity" : "", stack_->pool->dimension()));
  }
  for (size_t i = 0; i < stack_->slot.size(); ++i) {
    if (stack_->slot[i] < 0) {
      return absl::FailedPreconditionError(absl::StrFormat(
          "the stacked set needs every robot pooled; robot %d's neighbours do not sit one in a "
          "lattice direction each",
          i));
    }
  }
  return absl::OkStatus();
}

int FeatureBuilder::Dimension(int robot) const {
  const int n = static_cast<int>(Neighbourhood(robot).size());
  return FeatureDimension(options_.set, PerRobot(), n);
}

void FeatureBuilder::Raw(int robot, const Vec2* targets, const Parity* parity, double* out) const {
  if (IsStacked(options_.set)) {
    const Mlp* mlp = stacked_mlp();
    const int k = StackedSlot(robot);
    ASTROCONV_CHECK(mlp != nullptr && k >= 0);
    const PooledNeighbourhoods& pool = *stack_->pool;
    std::vector<double> row(static_cast<size_t>(pool.dimension()));
    pool.Row(static_cast<size_t>(k), targets, parity, row.data());
    std::vector<float> in(row.size()), activations;
    float logit = 0.0f;
    mlp->LogitsOfDoubleRows(BestMlpKernel(), row.data(), 1, in.data(), &logit, activations);
    out[0] = StackedValue(logit);
    return;
  }
  for (int id : Neighbourhood(robot)) {
    const Vec2 t = targets[id];
    *out++ = t.x;
    *out++ = t.y;
    if (with_parity_) *out++ = parity[id] == Parity::kClockwise ? 0.0 : 1.0;
  }
  if (!HasPairFeatures(options_.set)) return;
  const std::vector<int>& hood = Neighbourhood(robot);
  if (HasApproachFeatures(options_.set)) {
    const FreePath own = ApproachPath(robot, targets[robot], parity[robot]);
    for (size_t j = 1; j < hood.size(); ++j) {
      const FreePath other = ApproachPath(hood[j], targets[hood[j]], parity[hood[j]]);
      // The lower id's path first, as PairFeature and the fast evaluator take them.
      *out++ = robot < hood[j] ? ClippedApproach(own, other) : ClippedApproach(other, own);
    }
    if (!HasRingFeatures(options_.set)) return;
    for (size_t j = 1; j < hood.size(); ++j) *out++ = RingFeature(hood[j], robot, targets, parity);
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

double FeatureBuilder::PairFeature(int lo, int hi, const Vec2* targets,
                                   const Parity* parity) const {
  if (!HasApproachFeatures(options_.set)) {
    return ClippedClearance(TargetBetaArm(lo, targets[lo], parity[lo]),
                            TargetBetaArm(hi, targets[hi], parity[hi]));
  }
  return ClippedApproach(ApproachPath(lo, targets[lo], parity[lo]),
                         ApproachPath(hi, targets[hi], parity[hi]));
}

double FeatureBuilder::RingFeature(int id, int excluded, const Vec2* targets,
                                   const Parity* parity) const {
  double ring = options_.clearance_clip_mm;
  for (int k : Neighbourhood(id)) {
    if (k == id || k == excluded) continue;
    ring = std::min(ring, PairFeature(std::min(id, k), std::max(id, k), targets, parity));
  }
  return ring;
}

FeatureBuilder::FreePath FeatureBuilder::ApproachPath(int id, Vec2 target, Parity parity) const {
  FreePath path;
  ApproachPathInto(id, target, parity, path);
  return path;
}

void FeatureBuilder::ApproachPathInto(int id, Vec2 target, Parity parity, FreePath& path) const {
  path.arms_ = options_.arms;
  path.base_ = bases_[static_cast<size_t>(id)];
  path.samples_ = 0;
  auto pose = InverseKinematics(options_.arms, path.base_, target, parity);
  if (!pose.ok()) return;  // a query's unreachable target: no samples
  double da = std::fmod(pose->alpha_deg, 360.0);
  if (da > 180.0) da -= 360.0;
  const double db = pose->beta_deg - 180.0;
  path.alpha_span_ = std::abs(da);
  path.beta_span_ = std::abs(db);
  path.alpha_sign_ = da < 0.0 ? -1.0 : 1.0;
  path.beta_sign_ = db < 0.0 ? -1.0 : 1.0;
  path.alpha_end_ = Direction(da);
  path.beta_end_ = Direction(pose->beta_deg);
  const double span = std::max(path.alpha_span_, path.beta_span_);
  // Sample k at k steps; the one at or past the span is the target pose (each joint stops at its
  // target).
  path.samples_ = static_cast<int>(std::ceil(span / kApproachStepDeg)) + 1;
  path.arm_.resize(static_cast<size_t>(path.samples_));
  path.box_.resize(
      static_cast<size_t>((path.samples_ + FreePath::kBoxSamples - 1) / FreePath::kBoxSamples));
  // How far the arm can travel from one sample to the next: a point s along the beta arm moves
  // by at most r(s) d_alpha + s d_beta (radians), r(s) its distance from the base, at most
  // max(l1, |l1 + l2 e(beta)|) over the step. Beta opens from the folded 180 degrees, so that
  // reach grows along the path and its step's value is the step's end's: early samples, arm
  // folded over the alpha arm, move by 7.6 d_alpha rather than the full reach's 22.4 d_alpha.
  path.travel_.resize(static_cast<size_t>(path.samples_));
  const double l2 = options_.arms.beta_mm;
  const double full_reach = options_.arms.alpha_mm + l2;
  const bool opens = path.beta_span_ <= 180.0;  // else (not a reachable pose): the full reach
  // At the target the joint is opened by beta_span: cos of it is -cos(target beta).
  const double end_reach = opens ? OpenedReach(options_.arms, -path.beta_end_.x) : full_reach;
  const double rad = std::numbers::pi / 180.0;
  double travelled = 0.0;
  path.travel_[0] = 0.0;
  for (int k = 0; k + 1 < path.samples_; ++k) {
    const double t0 = k * kApproachStepDeg, t1 = t0 + kApproachStepDeg;
    const double d_alpha = std::clamp(path.alpha_span_ - t0, 0.0, kApproachStepDeg);
    const double d_beta = std::clamp(path.beta_span_ - t0, 0.0, kApproachStepDeg);
    const double r = !opens                 ? full_reach
                     : t1 < path.beta_span_ ? step_reach_[static_cast<size_t>(k) + 1]
                                            : end_reach;
    // With a relative margin far above the rounding of the samples' positions.
    travelled += (r * d_alpha + l2 * d_beta) * rad * (1.0 + 1e-9) + 1e-12;
    path.travel_[static_cast<size_t>(k) + 1] = travelled;
  }
  // The samples: alpha at min(t, span) in its direction; beta from the folded 180 likewise:
  // while moving, (cos, sin) of 180 + s t is (-cos t, -s sin t). And their boxes.
  const Vec2* steps = StepDirections();
  for (int k = 0; k < path.samples_; ++k) {
    const size_t i = static_cast<size_t>(k);
    const double t = k * kApproachStepDeg;
    const Vec2 a =
        t < path.alpha_span_ ? Vec2{steps[i].x, path.alpha_sign_ * steps[i].y} : path.alpha_end_;
    const Vec2 b =
        t < path.beta_span_ ? Vec2{-steps[i].x, -path.beta_sign_ * steps[i].y} : path.beta_end_;
    const Vec2 joint = path.base_ + Vec2{path.arms_.alpha_mm * a.x, path.arms_.alpha_mm * a.y};
    const Vec2 ab = Compose(a, b);
    const Segment arm{joint, joint + Vec2{path.arms_.beta_mm * ab.x, path.arms_.beta_mm * ab.y}};
    path.arm_[i] = arm;
    FreePath::Box& box = path.box_[i / FreePath::kBoxSamples];
    const FreePath::Box own{std::min(arm.a.x, arm.b.x), std::min(arm.a.y, arm.b.y),
                            std::max(arm.a.x, arm.b.x), std::max(arm.a.y, arm.b.y)};
    if (k % FreePath::kBoxSamples == 0) {
      box = own;
    } else {
      box = {std::min(box.lo_x, own.lo_x), std::min(box.lo_y, own.lo_y),
             std::max(box.hi_x, own.hi_x), std::max(box.hi_y, own.hi_y)};
    }
  }
}

double FeatureBuilder::ClippedApproach(const FreePath& a, const FreePath& b) const {
  const double clip = options_.clearance_clip_mm;
  if (a.samples() == 0 || b.samples() == 0) return clip;
  // From sample k to sample j the clearance changes by at most the two arms' travels between
  // them, so a sample that must lie above the clip is not computed (the clipped minimum is the
  // same: every sample at or below the clip is).
  const int na = a.samples() - 1, nb = b.samples() - 1;
  const int last = std::max(na, nb);
  auto travel = [&](int k) { return a.Travel(std::min(k, na)) + b.Travel(std::min(k, nb)); };
  constexpr double kMarginMm = 1e-9;
  constexpr int kBox = FreePath::kBoxSamples;
  // The samples of a box-sized stretch k in [kBox m, kBox (m + 1)) lie in a's box m (or, past
  // its end, in the box of its last sample, which it keeps) and b's: when the boxes are farther
  // apart than the clip, the stretch is skipped (each arm is in its box, so its clearance is at
  // least the boxes' distance less the buffers; the margin covers the rounding).
  const double box_limit = clip + kMarginMm + 2.0 * options_.collision.buffer_mm;
  const double box_limit_sq = box_limit * box_limit;
  auto box_at = [](const FreePath& p, int n, int m) -> const FreePath::Box& {
    return p.BoxOf(std::min(m, n / kBox));
  };
  int checked_box = -1;
  double closest = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= last;) {
    if (const int m = k / kBox; m != checked_box) {
      checked_box = m;
      const FreePath::Box& p = box_at(a, na, m);
      const FreePath::Box& q = box_at(b, nb, m);
      const double dx = std::max({0.0, q.lo_x - p.hi_x, p.lo_x - q.hi_x});
      const double dy = std::max({0.0, q.lo_y - p.hi_y, p.lo_y - q.hi_y});
      if (dx * dx + dy * dy > box_limit_sq) {
        k = kBox * (m + 1);
        continue;
      }
    }
    const double c =
        options_.collision.RobotClearance(a.At(std::min(k, na)), b.At(std::min(k, nb)));
    closest = std::min(closest, c);
    int j = k + 1;
    if (c > clip + kMarginMm) {
      // The next sample that could fall to the clip; none left when even the last cannot.
      const double reach = travel(k) + (c - clip - kMarginMm);
      while (j <= last && travel(j) < reach) ++j;
    }
    k = j;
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
