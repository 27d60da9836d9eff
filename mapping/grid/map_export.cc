#include "mapping/grid/map_export.h"

#include <algorithm>
#include <string>

namespace canary::mapping {

Result<MapServerImage> RenderMapServerImage(const OccupancyGrid& map,
                                            int64_t max_pixels) {
  const auto tiles = map.AllTiles();
  if (tiles.empty()) return MakeError("empty_map", "the map has no cells yet");
  const int64_t n = map.options().tile_cells;
  int64_t tx0 = tiles[0].x, tx1 = tx0, ty0 = tiles[0].y, ty1 = ty0;
  for (const auto& t : tiles) {
    tx0 = std::min(tx0, t.x);
    tx1 = std::max(tx1, t.x);
    ty0 = std::min(ty0, t.y);
    ty1 = std::max(ty1, t.y);
  }
  const int64_t width = (tx1 - tx0 + 1) * n;
  const int64_t height = (ty1 - ty0 + 1) * n;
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

}  // namespace canary::mapping
