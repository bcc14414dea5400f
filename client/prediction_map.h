// The prediction map of `astroconv-client predict --map`: targets coloured by P(converge) on a
// colour scale, robots predicted not to converge ringed, offline robots, robot bases with links
// to their targets, fiducials, a title with the bundle and the rate, a legend and a distance
// scale; as SVG or PNG (core/sim/scene.h). What it draws and in which colours is
// client/map_style.txt, the description the Python client's plot() reads too.
#ifndef ASTROCONV_CLIENT_PREDICTION_MAP_H_
#define ASTROCONV_CLIENT_PREDICTION_MAP_H_

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "astroconv/v1/convergence.pb.h"
#include "core/sim/scene.h"

namespace astroconv::client {

struct MapStyle {
  std::string title;  // with {label}, {rate}, {converging}, {total}, {bundle}
  std::string colour_scale;
  std::vector<std::pair<double, Rgb>> colour_stops;  // increasing, from 0 to 1
  std::string target_label, stuck_label, base_label, fiducial_label, offline_label;
  Rgb stuck_colour, base_colour, link_colour, fiducial_colour, offline_colour, background,
      text_colour;

  // The colour of probability p on the scale (linear between the stops).
  Rgb ScaleColour(double p) const;
};

// Parses map_style.txt's "key = value" lines. Error: INVALID_ARGUMENT naming the line or the
// missing key.
absl::StatusOr<MapStyle> ParseMapStyle(std::string_view text);
// client/map_style.txt as built into this program, parsed (the tests check it parses).
absl::StatusOr<MapStyle> ParseBuiltInMapStyle();
const MapStyle& BuiltInMapStyle();

// Fills {name} fields of `pattern`.
std::string FillFields(std::string_view pattern,
                       const std::vector<std::pair<std::string, std::string>>& fields);

// The map of `prediction` (robots with x_mm, y_mm as the server echoes them) on `info`'s
// layout, `size_px` wide.
Scene PredictionMap(const v1::ModelInfo& info, const v1::PredictResponse& prediction,
                    const MapStyle& style, int size_px = 1400);

}  // namespace astroconv::client

#endif  // ASTROCONV_CLIENT_PREDICTION_MAP_H_
