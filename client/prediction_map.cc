#include "client/prediction_map.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "client/map_style_text.h"

namespace astroconv::client {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> Split(std::string_view s, char by, bool skip_empty = false) {
  std::vector<std::string_view> out;
  for (size_t at = 0;;) {
    const size_t next = s.find(by, at);
    std::string_view part = s.substr(at, next == std::string_view::npos ? s.npos : next - at);
    if (!skip_empty || !part.empty()) out.push_back(part);
    if (next == std::string_view::npos) return out;
    at = next + 1;
  }
}

absl::Status Bad(const std::string& what) {
  return absl::InvalidArgumentError("map style: " + what);
}

}  // namespace

Rgb MapStyle::ScaleColour(double p) const {
  p = std::clamp(p, 0.0, 1.0);
  if (colour_stops.empty()) return text_colour;
  if (p <= colour_stops.front().first) return colour_stops.front().second;
  for (size_t k = 1; k < colour_stops.size(); ++k) {
    const auto& [s1, c1] = colour_stops[k];
    if (p <= s1) {
      const auto& [s0, c0] = colour_stops[k - 1];
      const double t = s1 > s0 ? (p - s0) / (s1 - s0) : 1.0;
      auto mix = [t](std::uint8_t a, std::uint8_t b) {
        return static_cast<std::uint8_t>(std::lround(a + (b - a) * t));
      };
      return {mix(c0.r, c1.r), mix(c0.g, c1.g), mix(c0.b, c1.b)};
    }
  }
  return colour_stops.back().second;
}

absl::StatusOr<MapStyle> ParseMapStyle(std::string_view text) {
  std::map<std::string, std::string, std::less<>> kv;
  int line_no = 0;
  for (std::string_view line : Split(text, '\n')) {
    ++line_no;
    line = Trim(line);
    if (line.empty() || line[0] == '#') continue;
    const size_t eq = line.find('=');
    if (eq == std::string_view::npos)
      return Bad(absl::StrFormat("line %d: not 'key = value'", line_no));
    kv[std::string(Trim(line.substr(0, eq)))] = std::string(Trim(line.substr(eq + 1)));
  }
  MapStyle s;
  auto text_of = [&](const char* key, std::string* out) -> absl::Status {
    auto it = kv.find(key);
    if (it == kv.end()) return Bad(absl::StrFormat("'%s' missing", key));
    *out = it->second;
    return absl::OkStatus();
  };
  auto colour_of = [&](const char* key, Rgb* out) -> absl::Status {
    std::string v;
    if (auto st = text_of(key, &v); !st.ok()) return st;
    auto c = ParseColour(v);
    if (!c.ok()) return Bad(absl::StrFormat("%s: %s", key, c.status().message()));
    *out = *c;
    return absl::OkStatus();
  };
  for (auto [key, out] :
       std::vector<std::pair<const char*, std::string*>>{{"title", &s.title},
                                                         {"colour_scale", &s.colour_scale},
                                                         {"target_label", &s.target_label},
                                                         {"stuck_label", &s.stuck_label},
                                                         {"base_label", &s.base_label},
                                                         {"fiducial_label", &s.fiducial_label},
                                                         {"offline_label", &s.offline_label}}) {
    if (auto st = text_of(key, out); !st.ok()) return st;
  }
  for (auto [key, out] :
       std::vector<std::pair<const char*, Rgb*>>{{"stuck_colour", &s.stuck_colour},
                                                 {"base_colour", &s.base_colour},
                                                 {"link_colour", &s.link_colour},
                                                 {"fiducial_colour", &s.fiducial_colour},
                                                 {"offline_colour", &s.offline_colour},
                                                 {"background", &s.background},
                                                 {"text_colour", &s.text_colour}}) {
    if (auto st = colour_of(key, out); !st.ok()) return st;
  }
  std::string stops;
  if (auto st = text_of("colour_stops", &stops); !st.ok()) return st;
  for (std::string_view stop : Split(stops, ',')) {
    std::vector<std::string_view> parts = Split(Trim(stop), ' ', true);
    double at = 0;
    if (parts.size() != 2 || !absl::SimpleAtod(std::string(parts[0]), &at))
      return Bad(absl::StrFormat("colour_stops: '%s' is not 'STOP #rrggbb'", stop));
    auto c = ParseColour(parts[1]);
    if (!c.ok()) return Bad(absl::StrFormat("colour_stops: %s", c.status().message()));
    if (!s.colour_stops.empty() && at <= s.colour_stops.back().first)
      return Bad("colour_stops: stops must increase");
    s.colour_stops.emplace_back(at, *c);
  }
  if (s.colour_stops.size() < 2) return Bad("colour_stops: at least two");
  return s;
}

absl::StatusOr<MapStyle> ParseBuiltInMapStyle() { return ParseMapStyle(kMapStyleText); }

const MapStyle& BuiltInMapStyle() {
  static const MapStyle* style = [] {
    auto s = ParseBuiltInMapStyle();
    // The built-in text is checked by the tests; a broken one is a build defect.
    return new MapStyle(s.ok() ? *s : MapStyle{});
  }();
  return *style;
}

std::string FillFields(std::string_view pattern,
                       const std::vector<std::pair<std::string, std::string>>& fields) {
  std::string out(pattern);
  for (const auto& [name, value] : fields) {
    const std::string key = "{" + name + "}";
    for (size_t at = out.find(key); at != std::string::npos;
         at = out.find(key, at + value.size())) {
      out.replace(at, key.size(), value);
    }
  }
  return out;
}

Scene PredictionMap(const v1::ModelInfo& info, const v1::PredictResponse& r, const MapStyle& st,
                    int size_px) {
  const double W = size_px, H = size_px;
  const double title_h = 0.012 * W, label_h = 0.0095 * W;
  Scene scene(size_px, size_px, st.background);
  // The plot area: below the title, left of the colour bar, above the legend.
  const double left = 0.03 * W, right = W - 0.13 * W, top = 0.07 * H, bottom = H - 0.1 * H;
  double xmin = std::numeric_limits<double>::max(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  auto extend = [&](double x, double y, double pad) {
    xmin = std::min(xmin, x - pad);
    xmax = std::max(xmax, x + pad);
    ymin = std::min(ymin, y - pad);
    ymax = std::max(ymax, y + pad);
  };
  const double reach = info.max_reach_mm() > 0 ? info.max_reach_mm() : 22.4;
  for (const auto& b : info.bases()) extend(b.x_mm(), b.y_mm(), reach);
  for (const auto& f : info.fiducials()) extend(f.x_mm(), f.y_mm(), 2.0);
  for (const auto& p : r.robots()) extend(p.x_mm(), p.y_mm(), 2.0);
  if (xmin > xmax) extend(0, 0, reach);
  const double scale = std::min((right - left) / (xmax - xmin), (bottom - top) / (ymax - ymin));
  const double cx = (left + right) / 2, cy = (top + bottom) / 2;
  const double mx = (xmin + xmax) / 2, my = (ymin + ymax) / 2;
  auto px = [&](double x) { return cx + (x - mx) * scale; };
  auto py = [&](double y) { return cy - (y - my) * scale; };  // y up on the focal plane

  std::map<int, std::pair<double, double>> base_of;
  for (const auto& b : info.bases()) base_of[b.robot_id()] = {b.x_mm(), b.y_mm()};
  const double dot = std::max(2.0, 0.6 * scale), base_dot = std::max(1.2, 0.25 * scale);
  int stuck = 0, offline = 0;
  for (const auto& p : r.robots()) {
    auto it = base_of.find(p.robot_id());
    if (it != base_of.end())
      scene.Line(px(it->second.first), py(it->second.second), px(p.x_mm()), py(p.y_mm()),
                 std::max(0.8, 0.06 * scale), st.link_colour);
  }
  for (const auto& b : info.bases())
    scene.Disc(px(b.x_mm()), py(b.y_mm()), base_dot, st.base_colour);
  const double cross = std::max(3.0, 0.8 * scale);
  for (const auto& f : info.fiducials()) {
    const double x = px(f.x_mm()), y = py(f.y_mm());
    scene.Line(x - cross, y - cross, x + cross, y + cross, std::max(1.0, 0.12 * scale),
               st.fiducial_colour);
    scene.Line(x - cross, y + cross, x + cross, y - cross, std::max(1.0, 0.12 * scale),
               st.fiducial_colour);
  }
  for (const auto& p : r.robots()) {
    const double x = px(p.x_mm()), y = py(p.y_mm());
    if (p.offline()) {
      ++offline;
      scene.Rect(x - dot, y - dot, x + dot, y + dot, st.offline_colour);
      continue;
    }
    scene.Disc(x, y, dot, st.ScaleColour(p.probability()));
    if (!p.converges()) {
      ++stuck;
      scene.Ring(x, y, 1.9 * dot, std::max(1.2, 0.15 * scale), st.stuck_colour);
    }
  }

  // Title.
  std::string title =
      FillFields(st.title, {{"label", r.label().empty() ? "assignment" : r.label()},
                            {"rate", absl::StrFormat("%.3f", r.predicted_convergence_rate())},
                            {"converging", absl::StrFormat("%d", r.predicted_converging())},
                            {"total", absl::StrFormat("%d", r.robots_total())},
                            {"bundle", r.bundle().bundle_id()}});
  const double th = std::min(title_h, (W - 0.04 * W) / std::max(1.0, StrokeTextWidth(title, 1.0)));
  scene.Text(W / 2, 0.045 * H, th, title, st.text_colour, true);

  // The colour scale, 0 at the bottom.
  const double bx0 = W - 0.095 * W, bx1 = W - 0.075 * W, by0 = top + 0.08 * H,
               by1 = bottom - 0.08 * H;
  const int steps = 100;
  for (int k = 0; k < steps; ++k) {
    const double p = (k + 0.5) / steps;
    const double y1 = by1 - (by1 - by0) * k / steps, y0 = by1 - (by1 - by0) * (k + 1) / steps;
    scene.Rect(bx0, y0, bx1, y1 + 0.5, st.ScaleColour(p));
  }
  for (int k = 0; k <= 4; ++k) {
    const double p = k / 4.0, y = by1 - (by1 - by0) * p;
    scene.Line(bx1, y, bx1 + 0.006 * W, y, 1.2, st.text_colour);
    scene.Text(bx1 + 0.01 * W, y + label_h / 2, label_h, absl::StrFormat("%.2f", p),
               st.text_colour);
  }
  scene.Text((bx0 + bx1) / 2, by0 - 0.02 * H, label_h, st.colour_scale, st.text_colour, true);

  // The legend, one row under the plot, and a 50 mm distance scale.
  std::vector<std::pair<int, std::string>> entries = {
      {0, st.base_label},
      {1, st.target_label},
      {2, FillFields(st.stuck_label, {{"n", absl::StrFormat("%d", stuck)}})}};
  if (info.fiducials_size() > 0) entries.push_back({3, st.fiducial_label});
  if (offline > 0)
    entries.push_back({4, FillFields(st.offline_label, {{"n", absl::StrFormat("%d", offline)}})});
  double lx = 0.04 * W;
  const double ly = H - 0.05 * H, m = 0.006 * W;
  for (const auto& [kind, text] : entries) {
    switch (kind) {
      case 0:
        scene.Disc(lx, ly - label_h / 2, m * 0.5, st.base_colour);
        break;
      case 1:
        scene.Disc(lx, ly - label_h / 2, m, st.ScaleColour(0.8));
        break;
      case 2:
        scene.Ring(lx, ly - label_h / 2, m * 1.6, 2.0, st.stuck_colour);
        break;
      case 3:
        scene.Line(lx - m, ly - label_h / 2 - m, lx + m, ly - label_h / 2 + m, 2,
                   st.fiducial_colour);
        scene.Line(lx - m, ly - label_h / 2 + m, lx + m, ly - label_h / 2 - m, 2,
                   st.fiducial_colour);
        break;
      default:
        scene.Rect(lx - m, ly - label_h / 2 - m, lx + m, ly - label_h / 2 + m, st.offline_colour);
    }
    scene.Text(lx + 2.5 * m, ly, label_h, text, st.text_colour);
    lx += 2.5 * m + StrokeTextWidth(text, label_h) + 0.03 * W;
  }
  const double bar = 50.0 * scale, sy = H - 0.085 * H;
  scene.Line(0.04 * W, sy, 0.04 * W + bar, sy, 2.0, st.text_colour);
  scene.Line(0.04 * W, sy - 4, 0.04 * W, sy + 4, 2.0, st.text_colour);
  scene.Line(0.04 * W + bar, sy - 4, 0.04 * W + bar, sy + 4, 2.0, st.text_colour);
  scene.Text(0.04 * W + bar + 0.01 * W, sy + label_h / 2, label_h,
             absl::StrFormat("50 mm (%s, %d robots)", info.layout(), info.robots()),
             st.text_colour);
  return scene;
}

}  // namespace astroconv::client
