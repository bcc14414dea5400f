#include "core/plan/field.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <unordered_map>
#include <utility>

#include "absl/strings/str_format.h"
#include "core/base/csv.h"
#include "core/base/random.h"
#include "core/base/status_macros.h"

namespace astroconv {
namespace {

// Robot bases bucketed in square cells of the largest reach: the robots that may reach a point
// are in its cell and the 8 around it.
class ReachIndex {
 public:
  ReachIndex(const FocalPlane& plane, const ArmLengths& arms)
      : plane_(plane), arms_(arms), cell_(arms.max_reach_mm()) {
    for (const RobotSite& r : plane.robots())
      cells_[Key(Cell(r.base.x), Cell(r.base.y))].push_back(r.id);
  }

  // The robots that reach `p`, ascending.
  std::vector<int> RobotsReaching(Vec2 p) const {
    std::vector<int> out;
    // Far beyond any focal plane (and beyond what a cell index holds): no robot reaches it.
    if (!(std::abs(p.x) < kFar && std::abs(p.y) < kFar)) return out;
    const long long cx = Cell(p.x), cy = Cell(p.y);
    for (long long dx = -1; dx <= 1; ++dx) {
      for (long long dy = -1; dy <= 1; ++dy) {
        auto it = cells_.find(Key(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (int id : it->second) {
          if (IsReachable(arms_, plane_.robot(id).base, p)) out.push_back(id);
        }
      }
    }
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  long long Cell(double v) const { return static_cast<long long>(std::floor(v / cell_)); }
  static long long Key(long long cx, long long cy) { return cx * 1'000'003LL + cy; }

  static constexpr double kFar = 1e9;  // mm

  const FocalPlane& plane_;
  ArmLengths arms_;
  double cell_;
  std::unordered_map<long long, std::vector<int>> cells_;
};

}  // namespace

absl::StatusOr<Field> Field::Generate(const FocalPlane& plane, const ArmLengths& arms,
                                      const FieldOptions& options, std::uint64_t seed) {
  if (!(options.targets_per_robot > 0.0 && options.targets_per_robot <= 1000.0)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("targets per robot: %g is not in (0, 1000]", options.targets_per_robot));
  }
  if (options.priorities < 1 || options.priorities > 100) {
    return absl::InvalidArgumentError(
        absl::StrFormat("priorities: %d is not in 1..100", options.priorities));
  }
  if (plane.robot_count() == 0) return absl::InvalidArgumentError("the layout has no robots");
  const ReachIndex index(plane, arms);
  const long long count = std::llround(options.targets_per_robot * plane.robot_count());
  const double radius = plane.MaxBaseRadiusMm() + arms.max_reach_mm();
  const int k = options.priorities;
  const double total_weight = 0.5 * k * (k + 1);
  Rng rng(seed);
  std::vector<FieldTarget> targets;
  targets.reserve(static_cast<size_t>(count));
  while (static_cast<long long>(targets.size()) < count) {
    // Uniform in the disk (r^2 uniform), kept where some robot reaches.
    const double r = radius * std::sqrt(rng.Uniform());
    const double phi = rng.Uniform(-M_PI, M_PI);
    // Rounded to the micrometre the CSV writes, so that a written field reads back the same.
    const Vec2 p{std::round(r * std::cos(phi) * 1e6) / 1e6,
                 std::round(r * std::sin(phi) * 1e6) / 1e6};
    if (index.RobotsReaching(p).empty()) continue;
    // Priority k with probability k / (K (K + 1) / 2).
    double u = rng.Uniform() * total_weight;
    int priority = 1;
    while (priority < k && u >= priority) {
      u -= priority;
      ++priority;
    }
    targets.push_back({static_cast<long long>(targets.size()), p, priority});
  }
  return FromTargets(plane, arms, std::move(targets));
}

absl::StatusOr<Field> Field::FromTargets(const FocalPlane& plane, const ArmLengths& arms,
                                         std::vector<FieldTarget> targets) {
  const ReachIndex index(plane, arms);
  Field f;
  f.targets_of_.resize(static_cast<size_t>(plane.robot_count()));
  std::map<long long, size_t> seen;
  for (size_t k = 0; k < targets.size(); ++k) {
    const FieldTarget& t = targets[k];
    if (!std::isfinite(t.position.x) || !std::isfinite(t.position.y)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("target %d: coordinates are not finite", t.id));
    }
    if (t.priority < 1) {
      return absl::InvalidArgumentError(
          absl::StrFormat("target %d: priority %d is below 1", t.id, t.priority));
    }
    if (auto [it, fresh] = seen.emplace(t.id, k); !fresh) {
      return absl::InvalidArgumentError(absl::StrFormat("target %d is given twice", t.id));
    }
    std::vector<int> robots = index.RobotsReaching(t.position);
    if (robots.empty()) {
      ++f.skipped_;
      continue;
    }
    const int at = static_cast<int>(f.targets_.size());
    for (int r : robots) f.targets_of_[static_cast<size_t>(r)].push_back(at);
    f.reachable_pairs_ += static_cast<long long>(robots.size());
    f.priorities_ = std::max(f.priorities_, t.priority);
    f.targets_.push_back(t);
    f.robots_reaching_.push_back(std::move(robots));
  }
  return f;
}

absl::StatusOr<Field> Field::ReadCsv(const std::string& path, const FocalPlane& plane,
                                     const ArmLengths& arms) {
  ASTROCONV_ASSIGN_OR_RETURN(auto table, internal::ReadCsv(path));
  int columns[4];
  const char* names[4] = {"target_id", "x_mm", "y_mm", "priority"};
  for (int c = 0; c < 4; ++c) {
    ASTROCONV_ASSIGN_OR_RETURN(auto col, table.Column(names[c]));
    columns[c] = col;
  }
  std::vector<FieldTarget> targets;
  std::map<long long, int> line_of;
  for (size_t r = 0; r < table.rows.size(); ++r) {
    const int line = table.line_numbers[r];
    ASTROCONV_ASSIGN_OR_RETURN(auto id, table.Integer(r, columns[0]));
    ASTROCONV_ASSIGN_OR_RETURN(auto x, table.Number(r, columns[1]));
    ASTROCONV_ASSIGN_OR_RETURN(auto y, table.Number(r, columns[2]));
    ASTROCONV_ASSIGN_OR_RETURN(auto priority, table.Integer(r, columns[3]));
    if (priority < 1 || priority > 1'000'000) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s:%d: column 'priority': %d is not in 1..1000000", path, line, priority));
    }
    if (auto [it, fresh] = line_of.emplace(id, line); !fresh) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s:%d: target_id %d is given twice (also line %d)", path, line, id, it->second));
    }
    targets.push_back({id, {x, y}, static_cast<int>(priority)});
  }
  return FromTargets(plane, arms, std::move(targets));
}

absl::Status Field::WriteCsv(const std::string& path) const {
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
  out << "target_id,x_mm,y_mm,priority\n";
  for (const FieldTarget& t : targets_) {
    out << absl::StrFormat("%d,%.6f,%.6f,%d\n", t.id, t.position.x, t.position.y, t.priority);
  }
  out.close();
  if (!out) return absl::DataLossError(absl::StrFormat("%s: write failed", path));
  return absl::OkStatus();
}

}  // namespace astroconv
