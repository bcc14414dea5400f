// The focal plane: where the robots' bases and the fiducials (fixed obstacles) are, and which
// robots are neighbours. Built from a hexagonal lattice or from SDSS-V's wok tables. Knows
// nothing of targets or models.
#ifndef ASTROCONV_CORE_PLANE_FOCAL_PLANE_H_
#define ASTROCONV_CORE_PLANE_FOCAL_PLANE_H_

#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/plane/geometry.h"

namespace astroconv {

inline constexpr double kDefaultPitchMm = 22.4;
// Two bases are neighbours when they are one pitch apart within this tolerance.
inline constexpr double kNeighbourToleranceMm = 0.1;
inline constexpr int kSdssV487Robots = 487;

struct RobotSite {
  int id = 0;
  Vec2 base;
  // Ids of the robots one pitch away, ascending.
  std::vector<int> neighbours;
  // Where the site came from (SDSS-V hole id, e.g. "R-13C1"; empty for lattice layouts).
  std::string hole_id;
  // The SDSS-V positioner (robot) installed there, e.g. 1004 (0 for lattice layouts).
  int positioner_id = 0;
};

struct Fiducial {
  int id = 0;
  Vec2 position;
  std::string name;
};

class FocalPlane {
 public:
  // Builds a focal plane from explicit bases and fiducials; neighbours are computed from
  // `pitch_mm`. Robot ids are the indices of `bases`. Error: INVALID_ARGUMENT when there are no
  // robots, a coordinate is not finite or two bases coincide (closer than 1 mm).
  static absl::StatusOr<FocalPlane> FromSites(std::string name, double pitch_mm,
                                              std::vector<RobotSite> robots,
                                              std::vector<Fiducial> fiducials);

  // FromSites for bare positions (robot ids = indices), e.g. a dataset's or a bundle's layout.
  static absl::StatusOr<FocalPlane> FromBases(std::string name, const std::vector<Vec2>& bases,
                                              const std::vector<Vec2>& fiducials = {},
                                              double pitch_mm = kDefaultPitchMm);

  // The `robots` lattice sites nearest the centre of a hexagonal lattice of pitch `pitch_mm`
  // (one site at the origin). Ties in distance are broken by the polar angle in [0, 360) deg
  // measured counter-clockwise from +x, so the layout is deterministic. Robot ids follow that
  // order: id 0 is the centre, so smaller layouts are prefixes of larger ones.
  // Error: INVALID_ARGUMENT unless 1 <= robots <= 1,000,000.
  static absl::StatusOr<FocalPlane> Hexagonal(int robots, double pitch_mm = kDefaultPitchMm,
                                              std::string name = "");

  // The default layout "sdss-v-487": Hexagonal(487).
  static FocalPlane SdssV487();

  // Reads SDSS-V's wokCoords.csv, positionerTable.csv and fiducialCoords.csv from `wok_dir`
  // (format: shared/data/sdss-v-wok/README.md). Robot ids are the positionerTable row order.
  // Errors: NOT_FOUND for a missing file, INVALID_ARGUMENT naming the file, line and column of
  // a malformed or inconsistent row.
  static absl::StatusOr<FocalPlane> LoadSdssWok(const std::string& wok_dir,
                                                std::string name = "sdss-v-apo");

  const std::string& name() const { return name_; }
  double pitch_mm() const { return pitch_mm_; }
  int robot_count() const { return static_cast<int>(robots_.size()); }
  const std::vector<RobotSite>& robots() const { return robots_; }
  const RobotSite& robot(int id) const { return robots_[static_cast<size_t>(id)]; }
  const std::vector<Fiducial>& fiducials() const { return fiducials_; }

  // Neighbourhood type (NT) of a robot: its neighbour count.
  int NeighbourhoodType(int id) const { return static_cast<int>(robot(id).neighbours.size()); }
  // Robots per neighbourhood type.
  std::map<int, int> NeighbourhoodTypeCounts() const;

  // Largest distance of a base from the origin.
  double MaxBaseRadiusMm() const;

  // All robot pairs (i < j) whose bases are closer than `range_mm`, sorted.
  std::vector<std::pair<int, int>> RobotPairsWithin(double range_mm) const;
  // All (robot, fiducial) pairs closer than `range_mm`, sorted.
  std::vector<std::pair<int, int>> FiducialPairsWithin(double range_mm) const;

 private:
  FocalPlane() = default;

  std::string name_;
  double pitch_mm_ = kDefaultPitchMm;
  std::vector<RobotSite> robots_;
  std::vector<Fiducial> fiducials_;
};

// Builds a layout by name: "sdss-v-487" (default), "sdss-v-apo" (needs `wok_dir`), or
// "hex-N" for an N-robot hexagonal layout. Error: INVALID_ARGUMENT for an unknown name.
absl::StatusOr<FocalPlane> MakeLayout(std::string_view name, const std::string& wok_dir);

}  // namespace astroconv

#endif  // ASTROCONV_CORE_PLANE_FOCAL_PLANE_H_
