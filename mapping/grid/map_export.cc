#include "mapping/grid/map_export.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>

namespace canary::mapping {

Result<MapServerImage> RenderMapServerImage(const OccupancyGrid& map,
                                            int64_t max_pixels) {
  const auto box = map.TileBounds();
  if (!box) return MakeError("empty_map", "the map has no cells yet");
  const auto tiles = map.AllTiles();
  const int64_t n = map.options().tile_cells;
  const int64_t tx0 = box->min.x, ty0 = box->min.y;
  const int64_t width = box->width_tiles() * n;
  const int64_t height = box->height_tiles() * n;
  if (width * height > max_pixels) {
    return MakeError("map_too_large",
                     "the map spans " + std::to_string(width) + " x " +
                         std::to_string(height) + " cells, more than " +
                         std::to_string(max_pixels) + " pixels");
  }
  MapServerImage image;
  image.width = static_cast<int>(width);
  image.height = static_cast<int>(height);
  image.pixels.assign(static_cast<std::size_t>(width * height), 205);
  image.resolution_m = map.options().resolution_m;
  image.origin_x_m = static_cast<double>(tx0 * n) * image.resolution_m;
  image.origin_y_m = static_cast<double>(ty0 * n) * image.resolution_m;
  for (const auto& t : tiles) {
    const auto bytes = map.TileBytes(t);  // Percent, row 0 = lowest y.
    for (int64_t ly = 0; ly < n; ++ly) {
      const int64_t row = height - 1 - ((t.y - ty0) * n + ly);
      uint8_t* out =
          &image
               .pixels[static_cast<std::size_t>(row * width + (t.x - tx0) * n)];
      for (int64_t lx = 0; lx < n; ++lx) {
        const uint8_t b = bytes[static_cast<std::size_t>(ly * n + lx)];
        if (b == OccupancyGrid::kUnknownByte) continue;
        out[lx] = b >= kOccupiedPercent ? 0 : b <= kFreePercent ? 254 : 205;
      }
    }
  }
  return image;
}

void WritePgm(const MapServerImage& image, std::ostream& out) {
  out << "P5\n" << image.width << " " << image.height << "\n255\n";
  out.write(reinterpret_cast<const char*>(image.pixels.data()),
            static_cast<std::streamsize>(image.pixels.size()));
}

void WriteMapServerYaml(const MapServerImage& image,
                        std::string_view image_file, std::ostream& out) {
  out << "image: " << image_file << "\nresolution: " << image.resolution_m
      << "\norigin: [" << image.origin_x_m << ", " << image.origin_y_m
      << ", 0.0]\nnegate: 0\noccupied_thresh: " << kMapServerOccupiedThresh
      << "\nfree_thresh: " << kMapServerFreeThresh << "\n";
}

namespace {

bool ParseDouble(const std::string& text, double* out) {
  char* end = nullptr;
  *out = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || !std::isfinite(*out)) return false;
  for (const char* p = end; *p != '\0'; ++p) {
    if (std::isspace(static_cast<unsigned char>(*p)) == 0) return false;
  }
  return true;
}

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

}  // namespace

Result<MapServerYaml> ReadMapServerYaml(std::istream& in) {
  MapServerYaml y;
  bool have_resolution = false;
  std::string line;
  int number = 0;
  auto bad = [&](const std::string& why) {
    return MakeError("bad_map_yaml",
                     "line " + std::to_string(number) + ": " + why);
  };
  while (std::getline(in, line)) {
    ++number;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = Trim(line.substr(0, colon));
    std::string value = Trim(line.substr(colon + 1));
    if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'') &&
        value.back() == value.front()) {
      value = value.substr(1, value.size() - 2);
    }
    double v = 0;
    if (key == "image") {
      y.image = value;
    } else if (key == "resolution") {
      if (!ParseDouble(value, &v) || v <= 0) return bad("bad resolution");
      y.resolution_m = v;
      have_resolution = true;
    } else if (key == "origin") {
      if (value.size() < 2 || value.front() != '[' || value.back() != ']')
        return bad("origin must be [x, y, yaw]");
      std::stringstream list(value.substr(1, value.size() - 2));
      std::string item;
      std::vector<double> xyz;
      while (std::getline(list, item, ',')) {
        if (!ParseDouble(Trim(item), &v)) return bad("bad origin");
        xyz.push_back(v);
      }
      if (xyz.size() != 3) return bad("origin must be [x, y, yaw]");
      if (xyz[2] != 0) return bad("a rotated map (origin yaw) is not read");
      y.origin_x_m = xyz[0];
      y.origin_y_m = xyz[1];
    } else if (key == "negate") {
      if (!ParseDouble(value, &v)) return bad("bad negate");
      y.negate = v != 0;
    } else if (key == "occupied_thresh") {
      if (!ParseDouble(value, &v) || v <= 0 || v >= 1)
        return bad("occupied_thresh must be in (0, 1)");
      y.occupied_thresh = v;
    }
  }
  if (y.image.empty()) return bad("no image");
  if (!have_resolution) return bad("no resolution");
  return y;
}

Result<MapServerImage> ReadPgm(std::istream& in) {
  auto token = [&]() {
    std::string t;
    char c;
    while (in.get(c)) {
      if (c == '#') {
        std::string rest;
        std::getline(in, rest);
        continue;
      }
      if (std::isspace(static_cast<unsigned char>(c))) {
        if (!t.empty()) break;
        continue;
      }
      t.push_back(c);
    }
    return t;
  };
  if (token() != "P5") return MakeError("bad_pgm", "not a binary PGM (P5)");
  double w = 0, h = 0, maxval = 0;
  if (!ParseDouble(token(), &w) || !ParseDouble(token(), &h) ||
      !ParseDouble(token(), &maxval) || w < 1 || h < 1 || w > 1e5 || h > 1e5 ||
      maxval != 255) {
    return MakeError("bad_pgm", "bad size or maxval (255 expected)");
  }
  MapServerImage image;
  image.width = static_cast<int>(w);
  image.height = static_cast<int>(h);
  image.pixels.resize(static_cast<std::size_t>(image.width) * image.height);
  in.read(reinterpret_cast<char*>(image.pixels.data()),
          static_cast<std::streamsize>(image.pixels.size()));
  if (in.gcount() != static_cast<std::streamsize>(image.pixels.size())) {
    return MakeError("bad_pgm", "the image data is cut short");
  }
  return image;
}

std::vector<std::pair<double, double>> OccupiedPoints(
    const MapServerImage& image, const MapServerYaml& yaml) {
  std::vector<std::pair<double, double>> out;
  for (int row = 0; row < image.height; ++row) {
    for (int col = 0; col < image.width; ++col) {
      const double p =
          image.pixels[static_cast<std::size_t>(row) * image.width + col];
      const double occ = yaml.negate ? p / 255.0 : (255.0 - p) / 255.0;
      if (occ <= yaml.occupied_thresh) continue;
      out.push_back({yaml.origin_x_m + (col + 0.5) * yaml.resolution_m,
                     yaml.origin_y_m +
                         (image.height - 1 - row + 0.5) * yaml.resolution_m});
    }
  }
  return out;
}

}  // namespace canary::mapping
