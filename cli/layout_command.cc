// astroconv layout: the focal plane as JSON, text or CSV.
#include <cstdio>
#include <fstream>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "core/base/json_writer.h"
#include "core/base/status_macros.h"
#include "core/sim/simulator.h"

namespace astroconv::cli {
namespace {

constexpr char kUsage[] =
    "astroconv layout [--layout NAME [--wok-dir DIR] | --robots N] [--csv FILE] [--json]";

// The fiducials go to a second file beside the robots': FILE with ".csv" replaced by
// ".fiducials.csv".
std::string FiducialCsvPath(const std::string& robots_csv) {
  const std::string ext = ".csv";
  if (robots_csv.size() > ext.size() &&
      robots_csv.compare(robots_csv.size() - ext.size(), ext.size(), ext) == 0) {
    return robots_csv.substr(0, robots_csv.size() - ext.size()) + ".fiducials.csv";
  }
  return robots_csv + ".fiducials.csv";
}

absl::Status WriteCsv(const FocalPlane& plane, const std::string& path,
                      const std::string& fid_path) {
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
  out << "robot_id,x_mm,y_mm,neighbours\n";
  for (const auto& r : plane.robots()) {
    out << absl::StrFormat("%d,%.6f,%.6f,%s\n", r.id, r.base.x, r.base.y,
                           absl::StrJoin(r.neighbours, ";"));
  }
  std::ofstream fid(fid_path);
  if (!fid) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", fid_path));
  fid << "fiducial_id,x_mm,y_mm\n";
  for (const auto& f : plane.fiducials()) {
    fid << absl::StrFormat("%d,%.6f,%.6f\n", f.id, f.position.x, f.position.y);
  }
  if (!out || !fid) return absl::DataLossError("CSV write failed");
  return absl::OkStatus();
}

}  // namespace

absl::Status LayoutCommand(const std::vector<std::string>& args) {
  std::vector<FlagSpec> specs = LayoutFlagSpecs();
  specs.push_back({"buffer-mm", true, "collision buffer reported in the JSON (default 2.0)"});
  specs.push_back(
      {"csv", true, "write robots to FILE and fiducials to FILE's stem + .fiducials.csv"});
  specs.push_back({"json", false, "print one JSON object"});
  Flags flags;
  ASTROCONV_ASSIGN_OR_RETURN(const bool go_on, ParseOrHelp("layout", kUsage, args, specs, flags));
  if (!go_on) return absl::OkStatus();  // --help printed
  if (!flags.positional().empty()) {
    return absl::InvalidArgumentError("unexpected argument '" + flags.positional()[0] + "'");
  }
  ASTROCONV_ASSIGN_OR_RETURN(auto plane, LayoutFromFlags(flags));
  SimulatorParams params;
  ASTROCONV_ASSIGN_OR_RETURN(auto buffer,
                             flags.Double("buffer-mm", params.collision.buffer_mm, 0.01, 10.0));

  std::string fid_path;
  if (flags.Has("csv")) {
    fid_path = FiducialCsvPath(flags.Get("csv"));
    ASTROCONV_RETURN_IF_ERROR(WriteCsv(plane, flags.Get("csv"), fid_path));
  }
  const auto nt = plane.NeighbourhoodTypeCounts();
  if (flags.Has("json")) {
    JsonWriter w;
    w.BeginObject()
        .Key("robots")
        .Int(plane.robot_count())
        .Key("fiducials")
        .Int(static_cast<int64_t>(plane.fiducials().size()));
    w.Key("neighbourhood_types").BeginObject();
    for (auto [type, count] : nt) w.Key(absl::StrFormat("%d", type)).Int(count);
    w.EndObject();
    w.Key("pitch_mm")
        .Double(plane.pitch_mm())
        .Key("alpha_len_mm")
        .Double(params.arms.alpha_mm)
        .Key("beta_len_mm")
        .Double(params.arms.beta_mm)
        .Key("collision_buffer_mm")
        .Double(buffer)
        .Key("layout")
        .String(plane.name());
    if (flags.Has("csv"))
      w.Key("csv").String(flags.Get("csv")).Key("fiducials_csv").String(fid_path);
    w.EndObject();
    std::printf("%s\n", w.str().c_str());
    return absl::OkStatus();
  }
  std::printf("layout %s: %d robots, %zu fiducials, pitch %.1f mm\n", plane.name().c_str(),
              plane.robot_count(), plane.fiducials().size(), plane.pitch_mm());
  for (auto [type, count] : nt) std::printf("  NT%d: %d robots\n", type, count);
  std::printf("arms %.1f + %.1f mm, collision buffer %.2f mm\n", params.arms.alpha_mm,
              params.arms.beta_mm, buffer);
  if (flags.Has("csv"))
    std::printf("wrote %s and %s\n", flags.Get("csv").c_str(), fid_path.c_str());
  return absl::OkStatus();
}

}  // namespace astroconv::cli
