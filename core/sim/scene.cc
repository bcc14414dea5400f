#include "core/sim/scene.h"

#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

#include "absl/strings/str_format.h"

namespace astroconv {
namespace {

// The stroke font: each glyph polylines on a 4 x 6 grid (x right, y up from the baseline),
// points as two digits "xy", polylines separated by '|'. Drawn with round caps, so a
// zero-length stroke is a dot.
const std::map<char, std::string_view>& Glyphs() {
  static const auto* glyphs = new std::map<char, std::string_view>{
      {'0', "10 01 05 16 26 35 31 20 10"},
      {'1', "15 26 20|10 30"},
      {'2', "05 16 36 45 44 00 40"},
      {'3', "05 16 36 45 44 33 13|33 42 41 30 10 01"},
      {'4', "30 36 02 42"},
      {'5', "46 06 03 33 42 41 30 00"},
      {'6', "36 16 05 01 10 30 41 42 33 13 02"},
      {'7', "06 46 10"},
      {'8', "13 04 05 16 36 45 44 33 13 02 01 10 30 41 42 33"},
      {'9', "43 13 04 05 16 36 45 41 30 10"},
      {'A', "00 04 26 44 40|03 43"},
      {'B', "00 06 36 45 44 33 03|33 42 41 30 00"},
      {'C', "45 36 16 05 01 10 30 41"},
      {'D', "00 06 26 44 42 20 00"},
      {'E', "40 00 06 46|03 33"},
      {'F', "00 06 46|03 33"},
      {'G', "45 36 16 05 01 10 30 41 43 23"},
      {'H', "00 06|40 46|03 43"},
      {'I', "10 30|20 26|16 36"},
      {'J', "46 41 30 10 01"},
      {'K', "00 06|46 02|13 40"},
      {'L', "06 00 40"},
      {'M', "00 06 23 46 40"},
      {'N', "00 06 40 46"},
      {'O', "10 01 05 16 36 45 41 30 10"},
      {'P', "00 06 36 45 44 33 03"},
      {'Q', "10 01 05 16 36 45 41 30 10|22 40"},
      {'R', "00 06 36 45 44 33 03|23 40"},
      {'S', "45 36 16 05 04 13 33 42 41 30 10 01"},
      {'T', "06 46|26 20"},
      {'U', "06 01 10 30 41 46"},
      {'V', "06 20 46"},
      {'W', "06 10 23 30 46"},
      {'X', "00 46|06 40"},
      {'Y', "06 23 46|23 20"},
      {'Z', "06 46 00 40"},
      {'.', "20 20"},
      {',', "21 10"},
      {':', "22 22|24 24"},
      {';', "24 24|22 11"},
      {'(', "36 24 22 30"},
      {')', "16 24 22 10"},
      {'[', "36 16 10 30"},
      {']', "16 36 30 10"},
      {'-', "13 33"},
      {'+', "13 33|24 22"},
      {'=', "12 32|14 34"},
      {'%', "05 06|40 41|00 46"},
      {'/', "00 46"},
      {'_', "00 40"},
      {'\'', "26 24"},
      {'"', "16 15|36 35"},
      {'<', "35 13 31"},
      {'>', "15 33 11"},
      {'?', "05 16 36 45 44 23 22|20 20"},
      {'!', "26 22|20 20"},
      {'#', "11 15|31 35|02 42|04 44"},
      {'*', "13 33|22 24|12 34|14 32"},
      {' ', ""},
  };
  return *glyphs;
}

constexpr double kAdvanceUnits = 5.5;  // glyph width 4 and a gap, of a 6-unit capital

std::string_view Glyph(char c) {
  const auto& g = Glyphs();
  auto it = g.find(static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
  return it == g.end() ? g.at('?') : it->second;
}

void DrawText(Image& image, const SceneItem& t) {
  const double unit = t.size / 6.0;
  const double width = std::max(1.0, unit * 0.9);
  double x = t.x0 - (t.centred ? StrokeTextWidth(t.text, t.size) / 2.0 : 0.0);
  for (char c : t.text) {
    std::vector<std::pair<double, double>> line;
    auto flush = [&] {
      if (line.size() == 1) image.Disc(line[0].first, line[0].second, width / 2.0, t.colour);
      for (size_t k = 1; k < line.size(); ++k) {
        image.Line(line[k - 1].first, line[k - 1].second, line[k].first, line[k].second, width,
                   t.colour);
      }
      line.clear();
    };
    const std::string_view g = Glyph(c);
    for (size_t k = 0; k < g.size(); ++k) {
      if (g[k] == '|') {
        flush();
      } else if (g[k] != ' ' && k + 1 < g.size()) {
        line.emplace_back(x + (g[k] - '0') * unit, t.y0 - (g[k + 1] - '0') * unit);
        ++k;
      }
    }
    flush();
    x += kAdvanceUnits * unit;
  }
}

std::string XmlEscape(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

absl::StatusOr<Rgb> ParseColour(std::string_view text) {
  if (text.size() != 7 || text[0] != '#')
    return absl::InvalidArgumentError(absl::StrFormat("colour '%s': want #rrggbb", text));
  unsigned v[3];
  for (int k = 0; k < 3; ++k) {
    const std::string part(text.substr(1 + 2 * static_cast<size_t>(k), 2));
    if (!std::isxdigit(static_cast<unsigned char>(part[0])) ||
        !std::isxdigit(static_cast<unsigned char>(part[1])))
      return absl::InvalidArgumentError(absl::StrFormat("colour '%s': want #rrggbb", text));
    v[k] = static_cast<unsigned>(std::stoul(part, nullptr, 16));
  }
  return Rgb{static_cast<std::uint8_t>(v[0]), static_cast<std::uint8_t>(v[1]),
             static_cast<std::uint8_t>(v[2])};
}

std::string ColourHex(Rgb c) { return absl::StrFormat("#%02x%02x%02x", c.r, c.g, c.b); }

double StrokeTextWidth(std::string_view text, double height) {
  if (text.empty()) return 0.0;
  const double unit = height / 6.0;
  return (static_cast<double>(text.size()) * kAdvanceUnits - (kAdvanceUnits - 4.0)) * unit;
}

void Scene::Line(double x0, double y0, double x1, double y1, double width, Rgb c) {
  items_.push_back({SceneItem::Kind::kLine, x0, y0, x1, y1, width, 0, c, "", false});
}
void Scene::Disc(double cx, double cy, double radius, Rgb c) {
  items_.push_back({SceneItem::Kind::kDisc, cx, cy, 0, 0, 0, radius, c, "", false});
}
void Scene::Ring(double cx, double cy, double radius, double width, Rgb c) {
  items_.push_back({SceneItem::Kind::kRing, cx, cy, 0, 0, width, radius, c, "", false});
}
void Scene::Rect(double x0, double y0, double x1, double y1, Rgb c) {
  items_.push_back({SceneItem::Kind::kRect, x0, y0, x1, y1, 0, 0, c, "", false});
}
void Scene::Text(double x, double y, double height, std::string text, Rgb c, bool centred) {
  items_.push_back({SceneItem::Kind::kText, x, y, 0, 0, height, 0, c, std::move(text), centred});
}

std::string Scene::Svg() const {
  std::ostringstream out;
  out << absl::StrFormat(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" viewBox=\"0 0 %d "
      "%d\">\n<rect width=\"100%%\" height=\"100%%\" fill=\"%s\"/>\n",
      width_, height_, width_, height_, ColourHex(background_));
  for (const SceneItem& i : items_) {
    const std::string c = ColourHex(i.colour);
    switch (i.kind) {
      case SceneItem::Kind::kLine:
        out << absl::StrFormat(
            "<line x1=\"%.2f\" y1=\"%.2f\" x2=\"%.2f\" y2=\"%.2f\" stroke=\"%s\" "
            "stroke-width=\"%.2f\" stroke-linecap=\"round\"/>\n",
            i.x0, i.y0, i.x1, i.y1, c, i.size);
        break;
      case SceneItem::Kind::kDisc:
        out << absl::StrFormat("<circle cx=\"%.2f\" cy=\"%.2f\" r=\"%.2f\" fill=\"%s\"/>\n", i.x0,
                               i.y0, i.r, c);
        break;
      case SceneItem::Kind::kRing:
        out << absl::StrFormat(
            "<circle cx=\"%.2f\" cy=\"%.2f\" r=\"%.2f\" fill=\"none\" stroke=\"%s\" "
            "stroke-width=\"%.2f\"/>\n",
            i.x0, i.y0, i.r, c, i.size);
        break;
      case SceneItem::Kind::kRect:
        out << absl::StrFormat(
            "<rect x=\"%.2f\" y=\"%.2f\" width=\"%.2f\" height=\"%.2f\" fill=\"%s\"/>\n", i.x0,
            i.y0, i.x1 - i.x0, i.y1 - i.y0, c);
        break;
      case SceneItem::Kind::kText:
        // A sans-serif capital is about 0.72 of the font size.
        out << absl::StrFormat(
            "<text x=\"%.2f\" y=\"%.2f\" font-family=\"sans-serif\" font-size=\"%.1f\" "
            "fill=\"%s\"%s>%s</text>\n",
            i.x0, i.y0, i.size / 0.72, c, i.centred ? " text-anchor=\"middle\"" : "",
            XmlEscape(i.text));
        break;
    }
  }
  out << "</svg>\n";
  return out.str();
}

Image Scene::Raster() const {
  Image image(width_, height_, background_);
  for (const SceneItem& i : items_) {
    switch (i.kind) {
      case SceneItem::Kind::kLine:
        image.Line(i.x0, i.y0, i.x1, i.y1, i.size, i.colour);
        break;
      case SceneItem::Kind::kDisc:
        image.Disc(i.x0, i.y0, i.r, i.colour);
        break;
      case SceneItem::Kind::kRing:
        image.Ring(i.x0, i.y0, i.r, i.size, i.colour);
        break;
      case SceneItem::Kind::kRect:
        image.FillRect(i.x0, i.y0, i.x1, i.y1, i.colour);
        break;
      case SceneItem::Kind::kText:
        DrawText(image, i);
        break;
    }
  }
  return image;
}

absl::Status Scene::WriteFile(const std::string& path) const {
  auto ends = [&](std::string_view ext) {
    return path.size() > ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0;
  };
  if (ends(".png")) return Raster().WritePng(path);
  if (!ends(".svg"))
    return absl::InvalidArgumentError(absl::StrFormat("%s: want a .png or .svg file", path));
  std::ofstream out(path, std::ios::trunc);
  if (!out) return absl::PermissionDeniedError(absl::StrFormat("%s: cannot write", path));
  out << Svg();
  if (!out) return absl::DataLossError(absl::StrFormat("%s: write failed", path));
  return absl::OkStatus();
}

}  // namespace astroconv
