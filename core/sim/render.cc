#include "core/sim/render.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "absl/strings/str_format.h"
#include "core/base/json_writer.h"

namespace astroconv {
namespace {

constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kGrey{150, 150, 150};
constexpr Rgb kGreen{40, 150, 60};
constexpr Rgb kRed{210, 40, 40};
constexpr Rgb kOrange{240, 140, 0};
constexpr Rgb kBlack{20, 20, 20};

// Maps focal-plane millimetres to pixels (y up in the focal plane, down in the picture).
struct Frame {
  double scale;
  double half;
  double X(double x_mm) const { return half + x_mm * scale; }
  double Y(double y_mm) const { return half - y_mm * scale; }
};

Frame MakeFrame(const FocalPlane& plane, const RenderOptions& o) {
  double extent = 0.0;
  for (const auto& r : plane.robots()) extent = std::max(extent, Norm(r.base));
  for (const auto& f : plane.fiducials()) extent = std::max(extent, Norm(f.position));
  extent += o.arms.max_reach_mm() + 5.0;
  return {o.size_px / (2.0 * extent), o.size_px / 2.0};
}

Pose FinalPose(const RunRecord& run, size_t i) {
  return {run.final_alpha_deg[i], run.final_beta_deg[i]};
}

std::string Hex(Rgb c) { return absl::StrFormat("#%02x%02x%02x", c.r, c.g, c.b); }

}  // namespace

Image RenderRunImage(const FocalPlane& plane, const RunRecord& run, const RenderOptions& o) {
  Image img(o.size_px, o.size_px, kWhite);
  const Frame f = MakeFrame(plane, o);
  const double capsule_px = std::max(1.5, 2.0 * o.collision.buffer_mm * f.scale);
  for (size_t i = 0; i < plane.robots().size(); ++i) {
    const Vec2 base = plane.robots()[i].base;
    const Segment beta = BetaArm(o.arms, base, FinalPose(run, i));
    const bool ok = run.converged[i] != 0;
    img.Disc(f.X(base.x), f.Y(base.y), std::max(1.0, 1.0 * f.scale), kGrey);
    img.Line(f.X(base.x), f.Y(base.y), f.X(beta.a.x), f.Y(beta.a.y), std::max(1.0, 0.8 * f.scale),
             kGrey);
    img.Line(f.X(beta.a.x), f.Y(beta.a.y), f.X(beta.b.x), f.Y(beta.b.y), capsule_px,
             ok ? kGreen : kRed);
    const Vec2 t = run.targets[i];
    if (!ok)
      img.Line(f.X(beta.b.x), f.Y(beta.b.y), f.X(t.x), f.Y(t.y), std::max(1.0, 0.4 * f.scale),
               kOrange);
    img.Ring(f.X(t.x), f.Y(t.y), std::max(2.0, 1.0 * f.scale), 1.2, kBlack);
  }
  for (const auto& fid : plane.fiducials()) {
    img.Disc(f.X(fid.position.x), f.Y(fid.position.y),
             std::max(2.0, o.collision.fiducial_radius_mm * f.scale), kBlack);
  }
  return img;
}

std::string RenderRunSvg(const FocalPlane& plane, const RunRecord& run, const RenderOptions& o) {
  const Frame f = MakeFrame(plane, o);
  std::string s = absl::StrFormat(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" viewBox=\"0 0 %d "
      "%d\">\n"
      "<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n",
      o.size_px, o.size_px + 60, o.size_px, o.size_px + 60);
  int converged = 0;
  for (std::uint8_t c : run.converged) converged += c;
  const std::string esc_title = JsonEscape(o.title);  // quoted, escaped; strip the quotes
  s += absl::StrFormat(
      "<text x=\"10\" y=\"%d\" font-family=\"sans-serif\" font-size=\"18\">%s — %d of %d robots "
      "converged (green), %d not (red; orange line to the target); black rings: targets</text>\n",
      o.size_px + 35, esc_title.substr(1, esc_title.size() - 2), converged, run.converged.size(),
      static_cast<int>(run.converged.size()) - converged);
  const double capsule_px = std::max(1.5, 2.0 * o.collision.buffer_mm * f.scale);
  for (size_t i = 0; i < plane.robots().size(); ++i) {
    const Vec2 base = plane.robots()[i].base;
    const Segment beta = BetaArm(o.arms, base, FinalPose(run, i));
    const bool ok = run.converged[i] != 0;
    const Vec2 t = run.targets[i];
    s += absl::StrFormat("<g id=\"robot-%d\"><title>robot %d: %s</title>", i, i,
                         ok ? "converged" : "not converged");
    s += absl::StrFormat(
        "<line x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" y2=\"%.2f\" stroke=\"%s\" "
        "stroke-width=\"%.2f\"/>",
        f.X(base.x), f.Y(base.y), f.X(beta.a.x), f.Y(beta.a.y), Hex(kGrey),
        std::max(1.0, 0.8 * f.scale));
    s += absl::StrFormat(
        "<line x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" y2=\"%.2f\" stroke=\"%s\" stroke-width=\"%.2f\" "
        "stroke-linecap=\"round\" opacity=\"0.85\"/>",
        f.X(beta.a.x), f.Y(beta.a.y), f.X(beta.b.x), f.Y(beta.b.y), Hex(ok ? kGreen : kRed),
        capsule_px);
    if (!ok) {
      s += absl::StrFormat(
          "<line x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" y2=\"%.2f\" stroke=\"%s\" stroke-width=\"1\" "
          "stroke-dasharray=\"3,2\"/>",
          f.X(beta.b.x), f.Y(beta.b.y), f.X(t.x), f.Y(t.y), Hex(kOrange));
    }
    s += absl::StrFormat(
        "<circle cx=\"%.2f\" cy=\"%.2f\" r=\"%.2f\" fill=\"none\" stroke=\"%s\" "
        "stroke-width=\"1\"/>",
        f.X(t.x), f.Y(t.y), std::max(2.0, 1.0 * f.scale), Hex(kBlack));
    s += "</g>\n";
  }
  for (const auto& fid : plane.fiducials()) {
    s += absl::StrFormat(
        "<circle cx=\"%.2f\" cy=\"%.2f\" r=\"%.2f\" fill=\"%s\"><title>fiducial "
        "%s</title></circle>\n",
        f.X(fid.position.x), f.Y(fid.position.y),
        std::max(2.0, o.collision.fiducial_radius_mm * f.scale), Hex(kBlack), fid.name);
  }
  s += "</svg>\n";
  return s;
}

absl::Status RenderRunToFile(const FocalPlane& plane, const RunRecord& run,
                             const RenderOptions& options, const std::string& path) {
  auto ends_with = [&](const char* ext) {
    const std::string e(ext);
    return path.size() >= e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0;
  };
  if (ends_with(".png")) return RenderRunImage(plane, run, options).WritePng(path);
  if (ends_with(".svg")) {
    std::ofstream out(path);
    if (!out) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
    out << RenderRunSvg(plane, run, options);
    return out ? absl::OkStatus() : absl::DataLossError(absl::StrFormat("%s: write failed", path));
  }
  return absl::InvalidArgumentError(
      absl::StrFormat("%s: the picture must be a .png or .svg file", path));
}

}  // namespace astroconv
