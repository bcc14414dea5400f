// The pooled rows of equivalent robots (issue 14; docs/LEARNING.md, "Pooled teachers"): each
// robot's neighbourhood in relative coordinates and lattice-direction order, so that robots
// that share the planner's problem share one row layout, what a pooled teacher
// (core/learn/pooled_teacher.h) is fitted to and what its logits are computed from.
//
// Pooled row of an interior robot (dimension 7 * per_robot + 6; per_robot 2, or 3 with parity):
//   [dx_0, dy_0, (p_0), dx_1, dy_1, (p_1), ..., dx_6, dy_6, (p_6), a_1, ..., a_6]
// (a pool of all robots appends [s_1, ..., s_6, n_1, ..., n_6]: neighbour j there (1) or not (0),
// and its neighbour count / 6; see PoolScope)
// where 0 is the robot, 1..6 its neighbours counter-clockwise from the direction nearest the
// layout's lattice axis, d = (target - base) / (alpha + beta) (in [-1, 1]), p the parity encoding,
// and a_j the pair's approach feature mapped from [kApproachFloorMm, clip] to [-1, 1]. With the
// ring set, six more (dimension 7 * per_robot + 12): r_1, ..., r_6, each neighbour's closest
// approach to its neighbours other than the robot (FeatureBuilder::RingFeature's value), mapped
// alike.
#ifndef ASTROCONV_CORE_MODEL_POOLED_ROWS_H_
#define ASTROCONV_CORE_MODEL_POOLED_ROWS_H_

#include <cstddef>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/model/features.h"
#include "core/plane/focal_plane.h"
#include "core/plane/geometry.h"
#include "core/plane/robot.h"

namespace astroconv {

// Which robots share the pooled problem: the interior ones (six neighbours, each with six), or
// every robot whose neighbours sit one in a lattice direction each, the missing ones marked.
// All-robot rows append, per direction slot, whether a neighbour is there and its own neighbour
// count / 6 (12 columns); a missing neighbour's offsets (and parity) are 0 and its approach is
// the clip's (1 once mapped).
enum class PoolScope { kInterior, kAll };
std::string_view PoolScopeName(PoolScope s);
absl::StatusOr<PoolScope> ParsePoolScope(std::string_view name);

// The pooled robots of a plane and their rows.
class PooledNeighbourhoods {
 public:
  // `features` must have approach features (FeatureSet approach or ring; its pair features are
  // the approach ones).
  PooledNeighbourhoods(const FocalPlane& plane, const FeatureBuilder& features,
                       PoolScope scope = PoolScope::kInterior);

  // Pooled robots, ascending, and each one's neighbours in direction order (-1: no neighbour in
  // that direction; only with PoolScope::kAll).
  const std::vector<int>& robots() const { return robots_; }
  const std::vector<int>& Ordered(size_t k) const { return ordered_[k]; }
  PoolScope scope() const { return scope_; }
  // The dimension of a row (see the file comment).
  static int RowDimension(bool with_parity, FeatureSet set, PoolScope scope);
  // Every Ordered() in robots() order, 7 ids a robot (what a teacher file records).
  std::vector<int> OrderedIds() const;
  // The robots whose targets its row reads, ascending (with the ring: the neighbours' own).
  const std::vector<int>& Reads(size_t k) const { return reads_[k]; }
  int dimension() const { return dimension_; }
  // The pooled row of robots()[k] for one run (targets and parities indexed by robot id).
  void Row(size_t k, const Vec2* targets, const Parity* parity, double* out) const;
  // The rows of every interior robot for one run, robots() order (robots() x dimension()).
  void RunRows(const Vec2* targets, const Parity* parity, double* out) const;

  // A run's buffers: every robot's free path and every pair's value. Once Prepare has sized
  // them, RunRows and its parts below allocate nothing.
  struct Scratch {
    std::vector<FeatureBuilder::FreePath> paths;
    std::vector<double> values;
    std::vector<int> wanted;  // a row alone: its pairs
  };
  void Prepare(Scratch& scratch) const;
  // Row with a prepared scratch (its paths and pair values are overwritten).
  void Row(size_t k, const Vec2* targets, const Parity* parity, Scratch& scratch,
           double* out) const;
  void RunRows(const Vec2* targets, const Parity* parity, Scratch& scratch, double* out) const;
  // RunRows in three steps, each splittable among threads sharing one prepared scratch (each
  // step over its whole range before the next starts): the free paths of robots [first, last)
  // of the plane (robot_count()), the values of pairs [first, last) (pair_count()), and the rows
  // of pooled robots [first, last) into out (row k at out + (k - first) * dimension()). The
  // same values as RunRows, however split.
  int robot_count() const { return static_cast<int>(bases_.size()); }
  int pair_count() const { return static_cast<int>(pairs_.size()); }
  void PathsPart(const Vec2* targets, const Parity* parity, int first, int last,
                 Scratch& scratch) const;
  void PairsPart(int first, int last, Scratch& scratch) const;
  void RowsPart(const Vec2* targets, const Parity* parity, int first, int last,
                const Scratch& scratch, double* out) const;

 private:
  double Coordinate(double v) const { return v / reach_; }
  double Approach(double a) const;
  // The index in pairs_ of neighbours a and b (either order).
  int PairIndex(int a, int b) const;
  // Pair p's clipped closest approach (pairs_[p]), from the free paths of its robots.
  double PairValue(const std::vector<FeatureBuilder::FreePath>& paths, int p) const;
  void Fill(size_t k, const Vec2* targets, const Parity* parity,
            const std::vector<double>& pair_values, double* out) const;

  const FeatureBuilder* features_;
  PoolScope scope_;
  std::vector<Vec2> bases_;
  double reach_;
  int per_robot_;
  int dimension_;
  std::vector<int> robots_;
  std::vector<std::vector<int>> ordered_;  // robot first, then the six neighbours
  std::vector<std::vector<int>> reads_;
  // Every neighbour pair of the plane (lower id first), and per robot its (neighbour, pair)s.
  std::vector<std::pair<int, int>> pairs_;
  std::vector<std::vector<std::pair<int, int>>> pair_of_;
};

}  // namespace astroconv

#endif  // ASTROCONV_CORE_MODEL_POOLED_ROWS_H_
