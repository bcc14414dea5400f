#include "core/model/pooled_rows.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "absl/strings/str_format.h"
#include "core/base/check.h"

namespace astroconv {
namespace {

double AngleDeg(Vec2 d) { return std::atan2(d.y, d.x) * 180.0 / std::numbers::pi; }

}  // namespace

std::string_view PoolScopeName(PoolScope s) { return s == PoolScope::kAll ? "all" : "interior"; }

absl::StatusOr<PoolScope> ParsePoolScope(std::string_view name) {
  if (name == "interior") return PoolScope::kInterior;
  if (name == "all") return PoolScope::kAll;
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown pooled robots '%s' (interior or all)", name));
}

PooledNeighbourhoods::PooledNeighbourhoods(const FocalPlane& plane, const FeatureBuilder& features,
                                           PoolScope scope)
    : features_(&features),
      scope_(scope),
      reach_(features.options().arms.alpha_mm + features.options().arms.beta_mm),
      per_robot_(features.with_parity() ? 3 : 2) {
  const int n = plane.robot_count();
  for (int i = 0; i < n; ++i) bases_.push_back(plane.robots()[static_cast<size_t>(i)].base);
  dimension_ = RowDimension(features.with_parity(), features.options().set, scope);
  auto six = [&](int i) { return features.Neighbourhood(i).size() == 7; };
  // The lattice axis: the phase of the neighbour directions modulo 60 degrees (their mean on the
  // circle of 6 * angle), so that rotated lattices are ordered as well as axis-aligned ones.
  double s = 0.0, c = 0.0;
  for (int i = 0; i < n; ++i) {
    for (int j : features.Neighbourhood(i)) {
      if (j == i) continue;
      const double a = 6.0 *
                       AngleDeg(bases_[static_cast<size_t>(j)] - bases_[static_cast<size_t>(i)]) *
                       std::numbers::pi / 180.0;
      s += std::sin(a);
      c += std::cos(a);
    }
  }
  const double phase = std::atan2(s, c) * 180.0 / std::numbers::pi / 6.0;
  for (int i = 0; i < n; ++i) {
    const auto& hood = features.Neighbourhood(i);
    bool interior = true;
    if (scope == PoolScope::kInterior) {
      if (!six(i)) continue;
      for (size_t j = 1; j < hood.size(); ++j) interior = interior && six(hood[j]);
      if (!interior) continue;
    }
    // One neighbour in each 60-degree sector around the axis, within 15 degrees of its centre.
    std::vector<int> slot(6, -1);
    for (size_t j = 1; j < hood.size() && interior; ++j) {
      const double a =
          AngleDeg(bases_[static_cast<size_t>(hood[j])] - bases_[static_cast<size_t>(i)]) - phase;
      const double sector = a / 60.0;
      const long k = std::lround(sector);
      if (std::abs(sector - static_cast<double>(k)) > 0.25) interior = false;
      const size_t m = static_cast<size_t>(((k % 6) + 6) % 6);
      if (slot[m] >= 0) interior = false;
      slot[m] = hood[j];
    }
    if (!interior) continue;
    std::vector<int> ordered = {i};
    ordered.insert(ordered.end(), slot.begin(), slot.end());
    std::vector<int> reads;
    for (int id : ordered)
      if (id >= 0) reads.push_back(id);
    if (HasRingFeatures(features.options().set)) {
      for (int j : slot) {
        if (j < 0) continue;
        reads.insert(reads.end(), features.Neighbourhood(j).begin(),
                     features.Neighbourhood(j).end());
      }
    }
    std::sort(reads.begin(), reads.end());  // ascending, as Reads() says
    reads.erase(std::unique(reads.begin(), reads.end()), reads.end());
    robots_.push_back(i);
    ordered_.push_back(std::move(ordered));
    reads_.push_back(std::move(reads));
  }
  // Every neighbour pair once (the rows of both robots read its approach).
  pair_of_.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    for (int j : features.Neighbourhood(i)) {
      if (j <= i) continue;
      const int index = static_cast<int>(pairs_.size());
      pairs_.emplace_back(i, j);
      pair_of_[static_cast<size_t>(i)].emplace_back(j, index);
      pair_of_[static_cast<size_t>(j)].emplace_back(i, index);
    }
  }
}

int PooledNeighbourhoods::PairIndex(int a, int b) const {
  for (const auto& [other, index] : pair_of_[static_cast<size_t>(a)])
    if (other == b) return index;
  ASTROCONV_CHECK(false);  // a and b are not neighbours
  return -1;
}

double PooledNeighbourhoods::PairValue(const std::vector<FeatureBuilder::FreePath>& paths,
                                       int p) const {
  // The lower id's path first, as the per-robot features take it (the same value both ways).
  const auto [lo, hi] = pairs_[static_cast<size_t>(p)];
  return features_->ClippedApproach(paths[static_cast<size_t>(lo)], paths[static_cast<size_t>(hi)]);
}

double PooledNeighbourhoods::Approach(double a) const {
  const double lo = kApproachFloorMm, hi = features_->options().clearance_clip_mm;
  return 2.0 * (a - lo) / (hi - lo) - 1.0;
}

void PooledNeighbourhoods::Fill(size_t k, const Vec2* targets, const Parity* parity,
                                const std::vector<double>& pair_values, double* out) const {
  const std::vector<int>& o = ordered_[k];
  for (int id : o) {
    if (id < 0) {  // no neighbour in this direction (PoolScope::kAll)
      for (int c = 0; c < per_robot_; ++c) *out++ = 0.0;
      continue;
    }
    const size_t u = static_cast<size_t>(id);
    *out++ = Coordinate(targets[u].x - bases_[u].x);
    *out++ = Coordinate(targets[u].y - bases_[u].y);
    if (per_robot_ == 3) *out++ = features_->encoding().Value(parity[u]);
  }
  auto pair = [&](int a, int b) { return pair_values[static_cast<size_t>(PairIndex(a, b))]; };
  const int i = o[0];
  const double clip = features_->options().clearance_clip_mm;
  for (size_t j = 1; j < o.size(); ++j) *out++ = Approach(o[j] < 0 ? clip : pair(i, o[j]));
  if (HasRingFeatures(features_->options().set)) {
    // The ring: each neighbour's closest approach to its other neighbours (not the robot).
    for (size_t j = 1; j < o.size(); ++j) {
      double ring = clip;
      if (o[j] >= 0) {
        for (int n : features_->Neighbourhood(o[j]))
          if (n != o[j] && n != i) ring = std::min(ring, pair(o[j], n));
      }
      *out++ = Approach(ring);
    }
  }
  if (scope_ != PoolScope::kAll) return;
  for (size_t j = 1; j < o.size(); ++j) *out++ = o[j] < 0 ? 0.0 : 1.0;
  for (size_t j = 1; j < o.size(); ++j) {
    *out++ = o[j] < 0 ? 0.0 : static_cast<double>(features_->Neighbourhood(o[j]).size() - 1) / 6.0;
  }
}

std::vector<int> PooledNeighbourhoods::OrderedIds() const {
  std::vector<int> ids;
  for (const std::vector<int>& o : ordered_) ids.insert(ids.end(), o.begin(), o.end());
  return ids;
}

void PooledNeighbourhoods::Row(size_t k, const Vec2* targets, const Parity* parity,
                               double* out) const {
  Scratch scratch;
  Prepare(scratch);
  Row(k, targets, parity, scratch, out);
}

void PooledNeighbourhoods::Row(size_t k, const Vec2* targets, const Parity* parity,
                               Scratch& scratch, double* out) const {
  const std::vector<int>& reads = reads_[k];
  for (int id : reads) {
    const size_t u = static_cast<size_t>(id);
    features_->ApproachPathInto(id, targets[u], parity[u], scratch.paths[u]);
  }
  // The pairs of the robots it reads (those its row takes, and a few more), each once: from
  // its lower robot.
  scratch.wanted.clear();
  for (int id : reads) {
    for (const auto& [other, index] : pair_of_[static_cast<size_t>(id)])
      if (other > id && std::binary_search(reads.begin(), reads.end(), other))
        scratch.wanted.push_back(index);
  }
  for (int p : scratch.wanted) scratch.values[static_cast<size_t>(p)] = PairValue(scratch.paths, p);
  Fill(k, targets, parity, scratch.values, out);
}

void PooledNeighbourhoods::RunRows(const Vec2* targets, const Parity* parity, double* out) const {
  Scratch scratch;
  Prepare(scratch);
  RunRows(targets, parity, scratch, out);
}

void PooledNeighbourhoods::Prepare(Scratch& scratch) const {
  scratch.paths.resize(bases_.size());
  scratch.values.resize(pairs_.size());
}

void PooledNeighbourhoods::RunRows(const Vec2* targets, const Parity* parity, Scratch& scratch,
                                   double* out) const {
  PathsPart(targets, parity, 0, robot_count(), scratch);
  PairsPart(0, pair_count(), scratch);
  RowsPart(targets, parity, 0, static_cast<int>(robots_.size()), scratch, out);
}

void PooledNeighbourhoods::PathsPart(const Vec2* targets, const Parity* parity, int first, int last,
                                     Scratch& scratch) const {
  for (int u = first; u < last; ++u) {
    const size_t i = static_cast<size_t>(u);
    features_->ApproachPathInto(u, targets[i], parity[i], scratch.paths[i]);
  }
}

void PooledNeighbourhoods::PairsPart(int first, int last, Scratch& scratch) const {
  for (int p = first; p < last; ++p)
    scratch.values[static_cast<size_t>(p)] = PairValue(scratch.paths, p);
}

void PooledNeighbourhoods::RowsPart(const Vec2* targets, const Parity* parity, int first, int last,
                                    const Scratch& scratch, double* out) const {
  for (int k = first; k < last; ++k) {
    Fill(static_cast<size_t>(k), targets, parity, scratch.values,
         out + static_cast<size_t>(k - first) * static_cast<size_t>(dimension_));
  }
}

int PooledNeighbourhoods::RowDimension(bool with_parity, FeatureSet set, PoolScope scope) {
  return 7 * (with_parity ? 3 : 2) + (HasRingFeatures(set) ? 12 : 6) +
         (scope == PoolScope::kAll ? 12 : 0);
}

}  // namespace astroconv
