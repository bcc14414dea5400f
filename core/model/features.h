// The feature vectors of the paper (eq. cons and eq. gen), built the same way for training and
// serving: for robot i, the targets of i and of its neighbours in ascending id order,
//   constrained: [x_i, y_i, x_n1, y_n1, ..., x_nk, y_nk]
//   generalized: [x_i, y_i, p_i, x_n1, y_n1, p_n1, ...]  (parity after each robot's coordinates)
// Coordinates are min-max scaled to [-1, 1] with ranges taken from the training data; parity is
// encoded as (low, high) = (-0.5, +0.5) by default, as the paper argues from explained variance.
//
// Optional feature set "clearance" (not in the paper; issue 3 §7): after the paper's features,
// one per neighbour n_j in the same order: the clearance between the robot's beta arm and n_j's
// beta arm when both stand at their targets (distance - 2 * buffer), clipped to [0, clip]. The
// default clip is the simulator's repulsion range (1 mm): a pair whose final poses lie closer
// than that still pushes each other when both arrive, which is where deadlocks form. Scaled to
// [-1, 1] like the coordinates. A target out of reach (only a query can have one) counts as clear.
//
// Optional feature set "approach" (issue 14 §2): the same places, but each pair's value is the
// closest the two beta arms come along their free paths, each robot's joints turning one step a
// tick from the folded pose toward its target pose (alpha the short way), sampled every
// kApproachStepDeg and at the end, as clearance (distance - 2 * buffer) clipped to
// [kApproachFloorMm, clip]: where the paths cross, not only where they end.
//
// Optional feature set "ring" (issue 14 §2, the second ring): the approach features, then one
// more per neighbour n_j in the same order: the closest n_j comes to any of its own neighbours
// other than robot i along the free paths (the minimum of those pairs' approach features; the
// clip when n_j has no other neighbour). A neighbour blocked by a third robot stands in i's way.
//
// Optional feature set "stacked" (issue 14 §2, docs/LEARNING.md "Stacking"): one feature, the
// logit of an all-robot pooled MLP (core/model/pooled_rows.h, core/model/mlp.h; `astroconv pool
// train --model mlp --robots all`) for the robot's pooled row, clipped to [-kStackedLogitClip,
// kStackedLogitClip]. The row's approach features use the set's clip. The MLP sees every robot's
// neighbourhood in the same frame and carries the swarm signal; the robot's RBF SVM on its value
// calibrates and corrects it for that robot. The feature reads the robots the pooled row reads.
#ifndef ASTROCONV_CORE_MODEL_FEATURES_H_
#define ASTROCONV_CORE_MODEL_FEATURES_H_

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/model/mlp.h"
#include "core/plane/collision.h"
#include "core/plane/focal_plane.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"

namespace astroconv {

struct ParityEncoding {
  double clockwise = -0.5;         // parity 0
  double counter_clockwise = 0.5;  // parity 1

  double Value(Parity p) const { return p == Parity::kClockwise ? clockwise : counter_clockwise; }
};

// Min-max scaling of one coordinate feature to [-1, 1] (0 where the range is empty): the one
// formula training, the bundle and the serving evaluator all use, so their values agree bit for
// bit.
inline double MinMaxScale(double value, double min, double span) {
  return span > 0.0 ? 2.0 * (value - min) / span - 1.0 : 0.0;
}

enum class FeatureSet { kPaper = 0, kClearance = 1, kApproach = 2, kRing = 3, kStacked = 4 };
inline constexpr double kApproachStepDeg = 3.0;
inline constexpr double kApproachFloorMm = -4.0;
inline constexpr double kStackedLogitClip = 8.0;
// Whether its pair features are closest approaches along the free paths (approach, ring).
inline bool HasApproachFeatures(FeatureSet set) {
  return set == FeatureSet::kApproach || set == FeatureSet::kRing;
}
// Whether the set adds one feature per neighbour pair (clearance, approach, ring).
inline bool HasPairFeatures(FeatureSet set) {
  return set == FeatureSet::kClearance || HasApproachFeatures(set);
}
// Whether it adds one second-ring feature per neighbour (ring).
inline bool HasRingFeatures(FeatureSet set) { return set == FeatureSet::kRing; }
// Whether its one feature is a pooled MLP's logit (stacked).
inline bool IsStacked(FeatureSet set) { return set == FeatureSet::kStacked; }
// Features a robot of `hood` robots (itself included) has beyond the targets (and parities).
inline int ExtraFeatures(FeatureSet set, int hood) {
  return (HasPairFeatures(set) ? hood - 1 : 0) + (HasRingFeatures(set) ? hood - 1 : 0);
}
// A robot's feature count: per_robot (2, or 3 with parity) per robot of its `hood` and the extra
// ones; 1 for the stacked set.
inline int FeatureDimension(FeatureSet set, int per_robot, int hood) {
  return IsStacked(set) ? 1 : per_robot * hood + ExtraFeatures(set, hood);
}

// "paper", "clearance", "approach", "ring", "stacked"
std::string_view FeatureSetName(FeatureSet set);
// Error: INVALID_ARGUMENT naming the accepted values.
absl::StatusOr<FeatureSet> ParseFeatureSet(std::string_view name);

// The stacked set's MLP: an all-robot pooled MLP's forward pass (PooledTeacher::mlp), and the
// checksum of the pool file it came from (provenance).
struct StackedMlp {
  Mlp mlp;
  std::string pool_checksum;
};

struct FeatureOptions {
  FeatureSet set = FeatureSet::kPaper;
  // Clearance, approach and ring features; the stacked set's pooled rows' approach features.
  double clearance_clip_mm = 1.0;
  ArmLengths arms;
  CollisionModel collision;
  // The stacked set's MLP (null for the others).
  std::shared_ptr<const StackedMlp> stack;
};

class PooledNeighbourhoods;

// Per-feature min-max ranges of one robot (parity features keep min = max = 0: not scaled).
struct FeatureScaling {
  std::vector<double> min;
  std::vector<double> max;
};

class FeatureBuilder {
 public:
  FeatureBuilder(const FocalPlane& plane, bool with_parity, ParityEncoding encoding = {},
                 FeatureOptions options = {});

  bool with_parity() const { return with_parity_; }
  const ParityEncoding& encoding() const { return encoding_; }
  const FeatureOptions& options() const { return options_; }
  // Robot i first, then its neighbours ascending.
  const std::vector<int>& Neighbourhood(int robot) const {
    return hoods_[static_cast<size_t>(robot)];
  }
  int Dimension(int robot) const;
  // The robots whose targets (and parities) a robot's features read, ascending: its
  // neighbourhood, and for the ring set its neighbours' neighbourhoods too.
  const std::vector<int>& Reads(int robot) const { return reads_[static_cast<size_t>(robot)]; }

  // Unscaled features of `robot` for one run (targets and parities indexed by robot id).
  // Stacked set: requires CheckStacked().ok().
  void Raw(int robot, const Vec2* targets, const Parity* parity, double* out) const;

  // The stacked set's parts (null, -1 for the others): the pooled rows its MLP reads (every
  // robot's, PoolScope::kAll, with the approach features of the set's clip), the MLP, and the
  // index of each robot's row in pooled_rows()->robots() (-1: not pooled).
  const PooledNeighbourhoods* pooled_rows() const;
  const Mlp* stacked_mlp() const;
  int StackedSlot(int robot) const;
  // The stacked feature of an MLP logit: clipped to [-kStackedLogitClip, kStackedLogitClip].
  static double StackedValue(float logit);
  // OK for the other sets. Stacked: FAILED_PRECONDITION when there is no MLP, its layers are
  // malformed, its inputs are not the pooled rows' dimension, or a robot is not pooled (its
  // neighbours do not sit one in a lattice direction each).
  absl::Status CheckStacked() const;

  // The clearance features' parts, shared with the fast evaluator: robot `id`'s beta arm at
  // `target` (none when out of reach), and the clipped clearance of two such arms.
  std::optional<Segment> TargetBetaArm(int id, Vec2 target, Parity parity) const;
  double ClippedClearance(const std::optional<Segment>& a, const std::optional<Segment>& b) const;
  // The pair feature of robots lo < hi for the set's kind (clearance: ClippedClearance of the
  // target arms; approach: the clipped closest approach along the free paths).
  double PairFeature(int lo, int hi, const Vec2* targets, const Parity* parity) const;
  // The approach feature's parts: robot `id`'s free path to `target` (its beta arm at samples
  // kApproachStepDeg apart, the last at the target; no samples when out of reach), and the
  // clipped closest approach of two such paths (the shorter one waits at its end).
  class FreePath {
   public:
    // Samples a box bounds (kBoxSamples consecutive ones, from a multiple of it).
    static constexpr int kBoxSamples = 4;
    struct Box {
      double lo_x, lo_y, hi_x, hi_y;
    };
    int samples() const { return samples_; }
    const Segment& At(int k) const { return arm_[static_cast<size_t>(k)]; }  // 0 <= k < samples()
    // The bounding box of samples [kBoxSamples m, kBoxSamples (m + 1)) that exist (both ends of
    // each arm), 0 <= kBoxSamples m < samples().
    const Box& BoxOf(int m) const { return box_[static_cast<size_t>(m)]; }
    // An upper bound of how far any point of the beta arm travels from sample 0 to sample k
    // (0 <= k < samples()), in mm: nondecreasing, constant once both joints stop.
    double Travel(int k) const { return travel_[static_cast<size_t>(k)]; }

   private:
    friend class FeatureBuilder;
    ArmLengths arms_;
    Vec2 base_;
    // Each joint's travel from the folded pose (alpha the short way, in (-180, 180]): its size
    // and direction (+1, -1), and the target angles' (cos, sin). A sample's angles are whole
    // steps while a joint moves (a table's cos and sin) and its target once it stops.
    double alpha_span_ = 0.0, beta_span_ = 0.0;
    double alpha_sign_ = 1.0, beta_sign_ = 1.0;
    Vec2 alpha_end_, beta_end_;
    int samples_ = 0;
    std::vector<Segment> arm_;
    std::vector<Box> box_;
    std::vector<double> travel_;
  };
  FreePath ApproachPath(int id, Vec2 target, Parity parity) const;
  // The same into `path`, reusing its buffers (the fast evaluator's per-query paths).
  void ApproachPathInto(int id, Vec2 target, Parity parity, FreePath& path) const;
  double ClippedApproach(const FreePath& a, const FreePath& b) const;
  // The ring feature of neighbour `id` seen from robot `excluded`: the minimum of the approach
  // features of `id` with its neighbours other than `excluded` (each pair's lower id first, as
  // PairFeature), the clip when there is none.
  double RingFeature(int id, int excluded, const Vec2* targets, const Parity* parity) const;

  // Ranges of the coordinate features over `rows` (row-major, Dimension(robot) wide).
  FeatureScaling FitScaling(int robot, const std::vector<double>& rows) const;
  // Scales one raw feature vector in place: coordinates to [-1, 1] (0 where the range is
  // empty), parities to the encoding.
  void Scale(int robot, const FeatureScaling& scaling, double* features) const;

 private:
  int PerRobot() const { return with_parity_ ? 3 : 2; }
  bool IsParity(int robot, int index) const {
    return with_parity_ && !IsStacked(options_.set) && index % 3 == 2 &&
           index < PerRobot() * static_cast<int>(Neighbourhood(robot).size());
  }

  bool with_parity_;
  ParityEncoding encoding_;
  FeatureOptions options_;
  std::vector<Vec2> bases_;
  std::vector<std::vector<int>> hoods_;
  std::vector<std::vector<int>> reads_;
  // max(l1, |l1 + l2 e(180 + k kApproachStepDeg)|): the reach of a beta arm opened k steps.
  std::array<double, 64> step_reach_{};
  // The stacked set's pooled rows and MLP (immutable, shared by copies).
  struct Stack;
  std::shared_ptr<const Stack> stack_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_MODEL_FEATURES_H_
