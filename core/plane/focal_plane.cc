#include "core/plane/focal_plane.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <unordered_map>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "core/base/csv.h"
#include "core/base/status_macros.h"

namespace astroconv {
namespace {

// Buckets points into square cells of side `cell_mm` so that range queries look only at the
// 3x3 cells around a point: O(n) pair searches for layouts of 20,000 robots.
class Grid {
 public:
  Grid(const std::vector<Vec2>& points, double cell_mm) : cell_mm_(cell_mm) {
    for (size_t i = 0; i < points.size(); ++i)
      cells_[Key(Cell(points[i].x), Cell(points[i].y))].push_back(static_cast<int>(i));
  }

  // Calls f(index) for every point within the 3x3 cells around p.
  template <typename F>
  void ForNear(Vec2 p, F&& f) const {
    const std::int64_t cx = Cell(p.x);
    const std::int64_t cy = Cell(p.y);
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        auto it = cells_.find(Key(cx + dx, cy + dy));
        if (it == cells_.end()) continue;
        for (int i : it->second) f(i);
      }
    }
  }

 private:
  std::int64_t Cell(double v) const { return static_cast<std::int64_t>(std::floor(v / cell_mm_)); }
  static std::int64_t Key(std::int64_t cx, std::int64_t cy) { return cx * 2000003 + cy; }

  double cell_mm_;
  std::unordered_map<std::int64_t, std::vector<int>> cells_;
};

constexpr double kMaxCoordinateMm = 1e6;

std::vector<Vec2> Bases(const std::vector<RobotSite>& robots) {
  std::vector<Vec2> bases;
  bases.reserve(robots.size());
  for (const auto& r : robots) bases.push_back(r.base);
  return bases;
}

}  // namespace

absl::StatusOr<FocalPlane> FocalPlane::FromSites(std::string name, double pitch_mm,
                                                 std::vector<RobotSite> robots,
                                                 std::vector<Fiducial> fiducials) {
  if (robots.empty()) return absl::InvalidArgumentError("a focal plane needs at least one robot");
  if (!(pitch_mm > 0.0) || !std::isfinite(pitch_mm)) {
    return absl::InvalidArgumentError(absl::StrFormat("pitch must be positive, got %g", pitch_mm));
  }
  for (size_t i = 0; i < robots.size(); ++i) {
    robots[i].id = static_cast<int>(i);
    robots[i].neighbours.clear();
    // Finite and within a kilometre (no focal plane is larger; the neighbour grid's integer
    // cells need the bound).
    if (!(std::abs(robots[i].base.x) <= kMaxCoordinateMm) ||
        !(std::abs(robots[i].base.y) <= kMaxCoordinateMm)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "robot %d: base is not finite or beyond %g mm of the origin", i, kMaxCoordinateMm));
    }
  }
  for (size_t i = 0; i < fiducials.size(); ++i) {
    fiducials[i].id = static_cast<int>(i);
    if (!(std::abs(fiducials[i].position.x) <= kMaxCoordinateMm) ||
        !(std::abs(fiducials[i].position.y) <= kMaxCoordinateMm)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("fiducial %d: position is not finite or beyond %g mm of the origin", i,
                          kMaxCoordinateMm));
    }
  }
  const std::vector<Vec2> bases = Bases(robots);
  const Grid grid(bases, pitch_mm + 2.0 * kNeighbourToleranceMm);
  for (size_t i = 0; i < robots.size(); ++i) {
    absl::Status status;
    grid.ForNear(bases[i], [&](int j) {
      if (static_cast<size_t>(j) == i) return;
      const double d = Norm(bases[static_cast<size_t>(j)] - bases[i]);
      if (d < 1.0 && status.ok()) {
        status = absl::InvalidArgumentError(
            absl::StrFormat("robots %d and %d have bases %.3f mm apart",
                            std::min<size_t>(i, static_cast<size_t>(j)),
                            std::max<size_t>(i, static_cast<size_t>(j)), d));
      }
      if (std::abs(d - pitch_mm) <= kNeighbourToleranceMm) robots[i].neighbours.push_back(j);
    });
    if (!status.ok()) return status;
    std::sort(robots[i].neighbours.begin(), robots[i].neighbours.end());
  }
  FocalPlane plane;
  plane.name_ = std::move(name);
  plane.pitch_mm_ = pitch_mm;
  plane.robots_ = std::move(robots);
  plane.fiducials_ = std::move(fiducials);
  return plane;
}

absl::StatusOr<FocalPlane> FocalPlane::FromBases(std::string name, const std::vector<Vec2>& bases,
                                                 const std::vector<Vec2>& fiducials,
                                                 double pitch_mm) {
  std::vector<RobotSite> sites(bases.size());
  for (size_t i = 0; i < bases.size(); ++i) sites[i].base = bases[i];
  std::vector<Fiducial> fids(fiducials.size());
  for (size_t i = 0; i < fiducials.size(); ++i) fids[i].position = fiducials[i];
  return FromSites(std::move(name), pitch_mm, std::move(sites), std::move(fids));
}

absl::StatusOr<FocalPlane> FocalPlane::Hexagonal(int robots, double pitch_mm, std::string name) {
  if (robots < 1 || robots > 1'000'000) {
    return absl::InvalidArgumentError(
        absl::StrFormat("robot count must be in [1, 1000000], got %d", robots));
  }
  // A hexagon of k rings holds 1 + 3k(k+1) sites; two extra rings leave room for the
  // distance ordering to reach past the hexagon's corners.
  int rings = 0;
  while (1 + 3LL * rings * (rings + 1) < robots) ++rings;
  rings += 2;
  struct Site {
    std::int64_t dist_key;
    std::int64_t angle_key;
    Vec2 p;
  };
  std::vector<Site> sites;
  const double row_mm = pitch_mm * std::sqrt(3.0) / 2.0;
  for (int j = -rings; j <= rings; ++j) {
    for (int i = -rings; i <= rings; ++i) {
      // Axial coordinates: the hexagon of `rings` rings.
      if (std::max({std::abs(i), std::abs(j), std::abs(i + j)}) > rings) continue;
      const Vec2 p{(i + 0.5 * j) * pitch_mm, j * row_mm};
      double angle = std::atan2(p.y, p.x) * 180.0 / std::numbers::pi;
      if (angle < 0.0) angle += 360.0;
      if (i == 0 && j == 0) angle = 0.0;
      // Integer keys (1e-6 mm, 1e-6 deg) make the order exact despite rounding.
      sites.push_back({std::llround(Norm(p) * 1e6), std::llround(angle * 1e6) % 360000000, p});
    }
  }
  std::sort(sites.begin(), sites.end(), [](const Site& a, const Site& b) {
    return a.dist_key != b.dist_key ? a.dist_key < b.dist_key : a.angle_key < b.angle_key;
  });
  std::vector<RobotSite> out(static_cast<size_t>(robots));
  for (int k = 0; k < robots; ++k)
    out[static_cast<size_t>(k)].base = sites[static_cast<size_t>(k)].p;
  if (name.empty()) name = absl::StrFormat("hex-%d", robots);
  return FromSites(std::move(name), pitch_mm, std::move(out), {});
}

FocalPlane FocalPlane::SdssV487() {
  auto plane = Hexagonal(kSdssV487Robots, kDefaultPitchMm, "sdss-v-487");
  return *std::move(plane);
}

absl::StatusOr<FocalPlane> FocalPlane::LoadSdssWok(const std::string& wok_dir, std::string name) {
  ASTROCONV_ASSIGN_OR_RETURN(auto wok, internal::ReadCsv(wok_dir + "/wokCoords.csv"));
  ASTROCONV_ASSIGN_OR_RETURN(auto positioners, internal::ReadCsv(wok_dir + "/positionerTable.csv"));
  ASTROCONV_ASSIGN_OR_RETURN(auto fids, internal::ReadCsv(wok_dir + "/fiducialCoords.csv"));

  auto hole_col = wok.Column("holeID");
  auto x_col = wok.Column("xWok");
  auto y_col = wok.Column("yWok");
  for (const auto* s : {&hole_col, &x_col, &y_col}) {
    if (!s->ok()) return s->status();
  }
  std::unordered_map<std::string, Vec2> holes;
  for (size_t r = 0; r < wok.rows.size(); ++r) {
    ASTROCONV_ASSIGN_OR_RETURN(auto x, wok.Number(r, *x_col));
    ASTROCONV_ASSIGN_OR_RETURN(auto y, wok.Number(r, *y_col));
    const std::string& hole = wok.rows[r][static_cast<size_t>(*hole_col)];
    if (!holes.emplace(hole, Vec2{x, y}).second) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s:%d: hole '%s' appears twice", wok.path, wok.line_numbers[r], hole));
    }
  }

  ASTROCONV_ASSIGN_OR_RETURN(auto p_hole, positioners.Column("holeID"));
  ASTROCONV_ASSIGN_OR_RETURN(auto p_id, positioners.Column("positionerID"));
  std::unordered_map<int, int> seen_ids;
  std::vector<RobotSite> robots;
  for (size_t r = 0; r < positioners.rows.size(); ++r) {
    const std::string& hole = positioners.rows[r][static_cast<size_t>(p_hole)];
    auto it = holes.find(hole);
    if (it == holes.end()) {
      return absl::InvalidArgumentError(absl::StrFormat("%s:%d: hole '%s' is not in wokCoords.csv",
                                                        positioners.path,
                                                        positioners.line_numbers[r], hole));
    }
    ASTROCONV_ASSIGN_OR_RETURN(auto pid, positioners.Number(r, p_id));
    if (!(pid >= 1 && pid <= 1e9) || pid != std::floor(pid)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s:%d: positionerID %g is not a positive integer", positioners.path,
                          positioners.line_numbers[r], pid));
    }
    if (!seen_ids.emplace(static_cast<int>(pid), 0).second) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s:%d: positionerID %d appears twice", positioners.path,
                          positioners.line_numbers[r], static_cast<int>(pid)));
    }
    RobotSite site;
    site.base = it->second;
    site.hole_id = hole;
    site.positioner_id = static_cast<int>(pid);
    robots.push_back(std::move(site));
  }

  ASTROCONV_ASSIGN_OR_RETURN(auto f_x, fids.Column("xWok"));
  ASTROCONV_ASSIGN_OR_RETURN(auto f_y, fids.Column("yWok"));
  ASTROCONV_ASSIGN_OR_RETURN(auto f_name, fids.Column("id"));
  std::vector<Fiducial> fiducials;
  for (size_t r = 0; r < fids.rows.size(); ++r) {
    ASTROCONV_ASSIGN_OR_RETURN(auto x, fids.Number(r, f_x));
    ASTROCONV_ASSIGN_OR_RETURN(auto y, fids.Number(r, f_y));
    fiducials.push_back({0, {x, y}, fids.rows[r][static_cast<size_t>(f_name)]});
  }
  return FromSites(std::move(name), kDefaultPitchMm, std::move(robots), std::move(fiducials));
}

std::map<int, int> FocalPlane::NeighbourhoodTypeCounts() const {
  std::map<int, int> counts;
  for (const auto& r : robots_) ++counts[static_cast<int>(r.neighbours.size())];
  return counts;
}

double FocalPlane::MaxBaseRadiusMm() const {
  double m = 0.0;
  for (const auto& r : robots_) m = std::max(m, Norm(r.base));
  return m;
}

std::vector<std::pair<int, int>> FocalPlane::RobotPairsWithin(double range_mm) const {
  const std::vector<Vec2> bases = Bases(robots_);
  const Grid grid(bases, range_mm);
  std::vector<std::pair<int, int>> pairs;
  for (size_t i = 0; i < bases.size(); ++i) {
    grid.ForNear(bases[i], [&](int j) {
      if (static_cast<size_t>(j) > i && Norm(bases[static_cast<size_t>(j)] - bases[i]) < range_mm) {
        pairs.emplace_back(static_cast<int>(i), j);
      }
    });
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

std::vector<std::pair<int, int>> FocalPlane::FiducialPairsWithin(double range_mm) const {
  std::vector<Vec2> points;
  for (const auto& f : fiducials_) points.push_back(f.position);
  std::vector<std::pair<int, int>> pairs;
  if (points.empty()) return pairs;
  const Grid grid(points, range_mm);
  for (const auto& r : robots_) {
    grid.ForNear(r.base, [&](int f) {
      if (Norm(points[static_cast<size_t>(f)] - r.base) < range_mm) pairs.emplace_back(r.id, f);
    });
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

absl::StatusOr<FocalPlane> MakeLayout(std::string_view name, const std::string& wok_dir) {
  if (name.empty() || name == "sdss-v-487") return FocalPlane::SdssV487();
  if (name == "sdss-v-apo") {
    if (wok_dir.empty()) {
      return absl::InvalidArgumentError(
          "layout 'sdss-v-apo' needs --wok-dir DIR (the folder with wokCoords.csv, "
          "positionerTable.csv and fiducialCoords.csv)");
    }
    return FocalPlane::LoadSdssWok(wok_dir, "sdss-v-apo");
  }
  if (name.starts_with("hex-")) {
    std::string_view digits = name.substr(4);
    int n = 0;
    auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), n);
    if (ec == std::errc() && ptr == digits.data() + digits.size()) return FocalPlane::Hexagonal(n);
  }
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown layout '%s' (expected sdss-v-487, sdss-v-apo or hex-N)", name));
}

}  // namespace astroconv
