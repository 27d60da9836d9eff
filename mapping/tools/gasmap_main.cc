// canary-gasmap: a Kernel DM+V gas distribution map (mapping/gas/
// kernel_dmv.h) from a file of localized readings, with the kernel width
// chosen by cross-validated NLPD, the held-out NLPD under three protocols,
// and the suspected sources. Writes to --out DIR:
//   mean.png, variance.png, confidence.png   the map at the chosen kernel
//                        width: heatmaps with a legend, the readings' track
//                        and the true sources (crosses)
//   source_mean.png, source_variance.png     the map at --source-sigma with
//                        the suspected sources (numbered circles)
//   grid.json            the three fields on the grid, and the hot spots
//   summary.json         data, parameters, NLPD, cross-validation, sources
// A malformed line stops the run with its line number (exit 1).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "mapping/gas/gas_reading_file.h"
#include "mapping/gas/kernel_dmv.h"
#include "mapping/gas/kernel_dmv_3d.h"
#include "mapping/grid/map_export.h"

namespace {

namespace fs = std::filesystem;
using namespace canary::mapping;  // NOLINT(build/namespaces): a tool.
using Json = nlohmann::json;

constexpr const char* kUsage =
    "usage: canary-gasmap READINGS --out DIR [--columns xyv|xyvt|xyzv|xyzvt]\n"
    "                     [--sigma M|auto] [--sigmas M,M,...] [--cell M]\n"
    "                     [--decay BETA|auto] [--decays B,B,...] [--folds K]\n"
    "                     [--block N] [--seed S]\n"
    "                     [--source-sigma M]\n"
    "                     [--truth X,Y]... [--truth-json FILE [--truth-type "
    "T]]\n"
    "                     [--unit U] [--walls MAP.yaml]\n"
    "                     [--3d [--sigma-z M]] [--quiet]\n"
    "  READINGS        one reading per line: x y [z] value [t] (metres, the\n"
    "                  unit's value, seconds); '#' starts a comment line\n"
    "  --sigma auto    choose the kernel width by cross-validated NLPD over\n"
    "                  --sigmas (default 0.5,1,2,4,6,8,12,16) (default);\n"
    "                  candidates are scored on cells of max(cell, sigma/8)\n"
    "  --cell M        cell size (default 0.2)\n"
    "  --source-sigma M  kernel width of the map the suspected sources come\n"
    "                  from (default 1): the NLPD-best width predicts\n"
    "                  unvisited places and may smooth a source away; peaks\n"
    "                  further than M from every reading are not sources\n"
    "  --decay BETA    TD Kernel DM+V: weights fall as exp(-BETA (t* - t))\n"
    "  --decay auto    choose BETA over --decays (default\n"
    "                  0,1e-4,3e-4,1e-3,3e-3,1e-2,3e-2) by how well the first\n"
    "                  80 % of the readings predict the last 20 % (NLPD)\n"
    "                  (1/s; default 0, time-independent)\n"
    "  --folds K       cross-validation folds (default 5) of interleaved\n"
    "  --block N       blocks of N consecutive readings (default 20), so a\n"
    "                  test reading's neighbours on the track are held out\n"
    "  --seed S        the random 5 %/95 % splits of the paper's protocol\n"
    "  --truth X,Y     a true source (repeatable); --truth-json reads them\n"
    "                  from a DARPA SubT artifact file ({\"artifacts\": [{\n"
    "                  \"type\", \"x\", \"y\"}]}) where type is --truth-type\n"
    "                  (default gas)\n"
    "  --walls MAP.yaml  walls from an occupancy map in the ROS map_server\n"
    "                  format (what the station serves at\n"
    "                  /api/maps/occupancy.yaml): kernels do not cross them\n"
    "  --3d            a voxel map (Kernel DM+V in 3-D) from readings with z;\n"
    "                  --cell defaults to 0.25 m, --truth takes X,Y,Z; writes\n"
    "                  top (max over z) and side (max over y) views, the\n"
    "                  voxels and the 3-D suspected sources\n"
    "  --sigma-z M     vertical kernel width in 3-D (default: the horizontal\n"
    "                  one's); gas layers, so it may be smaller\n";

struct Args {
  std::string readings, out, truth_json, truth_type = "gas", unit = "ppm";
  std::string walls;
  std::string columns;
  bool auto_sigma = true;
  double sigma_m = 1.0;
  std::vector<double> sigmas = {0.5, 1, 2, 4, 6, 8, 12, 16};
  double source_sigma_m = 1.0;
  double cell_m = 0.2;
  double decay_per_s = 0;
  bool auto_decay = false;
  std::vector<double> decays = {0, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2};
  int folds = 5;
  int block = 20;
  unsigned seed = 1;
  std::vector<std::pair<double, double>> truth;
  std::vector<double> truth_z;  // Per truth; NaN when not given.
  bool quiet = false;
  bool three_d = false;
  bool cell_given = false;
  double sigma_z_m = 0;  // 0: the horizontal width.
};

bool ParseNumber(const std::string& s, double* v) {
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && std::isfinite(*v);
}

bool ParseList(const std::string& s, std::vector<double>* out) {
  out->clear();
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    double v = 0;
    if (!ParseNumber(item, &v)) return false;
    out->push_back(v);
  }
  return !out->empty();
}

bool ParseArgs(int argc, char** argv, Args* a, std::string* why) {
  if (argc < 2 || argv[1][0] == '-') return false;
  a->readings = argv[1];
  for (int i = 2; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--quiet") {
      a->quiet = true;
      continue;
    }
    if (k == "--3d") {
      a->three_d = true;
      continue;
    }
    if (i + 1 >= argc) {
      *why = k + " needs a value";
      return false;
    }
    const std::string v = argv[++i];
    double num = 0;
    std::vector<double> list;
    if (k == "--out") {
      a->out = v;
    } else if (k == "--columns") {
      a->columns = v;
    } else if (k == "--unit") {
      a->unit = v;
    } else if (k == "--truth-json") {
      a->truth_json = v;
    } else if (k == "--truth-type") {
      a->truth_type = v;
    } else if (k == "--walls") {
      a->walls = v;
    } else if (k == "--sigma") {
      if (v == "auto") {
        a->auto_sigma = true;
      } else if (ParseNumber(v, &num) && num > 0) {
        a->auto_sigma = false;
        a->sigma_m = num;
      } else {
        *why = "--sigma must be a positive number or auto";
      }
    } else if (k == "--sigmas") {
      if (!ParseList(v, &a->sigmas) ||
          *std::min_element(a->sigmas.begin(), a->sigmas.end()) <= 0) {
        *why = "--sigmas must be positive numbers separated by commas";
      }
    } else if (k == "--source-sigma") {
      if (!ParseNumber(v, &a->source_sigma_m) || a->source_sigma_m <= 0) {
        *why = "--source-sigma must be positive";
      }
    } else if (k == "--cell") {
      a->cell_given = true;
      if (!ParseNumber(v, &a->cell_m) || a->cell_m <= 0) {
        *why = "--cell must be positive";
      }
    } else if (k == "--sigma-z") {
      if (!ParseNumber(v, &a->sigma_z_m) || a->sigma_z_m <= 0) {
        *why = "--sigma-z must be positive";
      }
    } else if (k == "--decays") {
      if (!ParseList(v, &a->decays) ||
          *std::min_element(a->decays.begin(), a->decays.end()) < 0) {
        *why = "--decays must be numbers >= 0 separated by commas";
      }
    } else if (k == "--decay") {
      if (v == "auto") {
        a->auto_decay = true;
      } else if (!ParseNumber(v, &a->decay_per_s) || a->decay_per_s < 0) {
        *why = "--decay must be >= 0 or auto";
      }
    } else if (k == "--folds" || k == "--block" || k == "--seed") {
      if (!ParseNumber(v, &num) || num < 1 || num != std::floor(num) ||
          num > 1e6) {
        *why = k + " must be a positive integer";
      } else if (k == "--folds") {
        a->folds = static_cast<int>(num);
      } else if (k == "--block") {
        a->block = static_cast<int>(num);
      } else {
        a->seed = static_cast<unsigned>(num);
      }
    } else if (k == "--truth") {
      if (!ParseList(v, &list) || list.size() < 2 || list.size() > 3) {
        *why = "--truth must be X,Y or X,Y,Z";
      } else {
        a->truth.push_back({list[0], list[1]});
        a->truth_z.push_back(list.size() == 3 ? list[2] : std::nan(""));
      }
    } else {
      *why = "unknown option " + k;
    }
    if (!why->empty()) return false;
  }
  if (a->folds < 2) *why = "--folds must be at least 2";
  if (a->out.empty()) *why = "--out DIR is required";
  return why->empty();
}

bool ReadTruthJson(const std::string& path, const std::string& type,
                   std::vector<std::pair<double, double>>* truth,
                   std::vector<double>* truth_z, std::string* why) {
  std::ifstream in(path);
  if (!in) {
    *why = "cannot read " + path;
    return false;
  }
  Json j = Json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("artifacts") ||
      !j["artifacts"].is_array()) {
    *why = path + ": not an artifact file ({\"artifacts\": [...]})";
    return false;
  }
  for (const Json& a : j["artifacts"]) {
    if (!a.is_object() || !a.contains("type") || !a["type"].is_string() ||
        !a.contains("x") || !a["x"].is_number() || !a.contains("y") ||
        !a["y"].is_number()) {
      *why = path + ": an artifact without type, x and y";
      return false;
    }
    if (a["type"].get<std::string>() == type) {
      truth->push_back({a["x"].get<double>(), a["y"].get<double>()});
      truth_z->push_back(a.contains("z") && a["z"].is_number()
                             ? a["z"].get<double>()
                             : std::nan(""));
    }
  }
  return true;
}

// Fold of reading i: interleaved blocks of 'block' consecutive readings.
std::vector<int> BlockFolds(std::size_t n, int block, int folds) {
  std::vector<int> fold_of(n);
  for (std::size_t i = 0; i < n; ++i) {
    fold_of[i] = static_cast<int>((i / static_cast<std::size_t>(block)) %
                                  static_cast<std::size_t>(folds));
  }
  return fold_of;
}

struct Protocol {
  std::string name, description;
  double mean = 0, std = 0;
  int repeats = 0;
  bool ok = false;
};

Json HotSpotsJson(const std::vector<GasHotSpot>& spots,
                  const std::vector<std::pair<double, double>>& truth) {
  Json out = Json::array();
  for (const GasHotSpot& s : spots) {
    Json j = {{"x_m", s.x_m},
              {"y_m", s.y_m},
              {"value", s.value},
              {"confidence", s.confidence}};
    if (!truth.empty()) {
      double best = INFINITY;
      for (const auto& [tx, ty] : truth) {
        best = std::min(best, std::hypot(s.x_m - tx, s.y_m - ty));
      }
      j["distance_to_nearest_true_source_m"] = best;
    }
    out.push_back(j);
  }
  return out;
}

// A heatmap of 'field' (row 0 at the bottom), blended towards grey where
// confidence is low when 'fade' is set, with the readings, hot spots,
// truth and a legend.
cv::Mat Heatmap(const GasMapRaster& r, const std::vector<double>& field,
                double lo, double hi, bool fade, const std::string& title,
                const std::vector<GasReading>& readings,
                const std::vector<GasHotSpot>& spots,
                const std::vector<std::pair<double, double>>& truth) {
  const int scale = std::max(1, std::min(8, 900 / std::max(r.width, r.height)));
  cv::Mat grey(r.height, r.width, CV_8UC1);
  const double span = hi > lo ? hi - lo : 1;
  for (int row = 0; row < r.height; ++row) {
    for (int col = 0; col < r.width; ++col) {
      const double v = field[static_cast<std::size_t>(row) * r.width + col];
      const double t = std::clamp((v - lo) / span, 0.0, 1.0);
      grey.at<uint8_t>(r.height - 1 - row, col) =
          static_cast<uint8_t>(std::lround(255 * t));
    }
  }
  cv::Mat colour;
  cv::applyColorMap(grey, colour, cv::COLORMAP_VIRIDIS);
  if (fade) {
    for (int row = 0; row < r.height; ++row) {
      for (int col = 0; col < r.width; ++col) {
        const double a =
            r.confidence[static_cast<std::size_t>(row) * r.width + col];
        auto& px = colour.at<cv::Vec3b>(r.height - 1 - row, col);
        for (int ch = 0; ch < 3; ++ch) {
          px[ch] = static_cast<uint8_t>(a * px[ch] + (1 - a) * 200);
        }
      }
    }
  }
  cv::Mat big;
  cv::resize(colour, big, cv::Size(r.width * scale, r.height * scale), 0, 0,
             cv::INTER_NEAREST);
  auto to_px = [&](double x, double y) {
    return cv::Point(
        static_cast<int>((x - r.origin_x_m) / r.cell_size_m * scale),
        static_cast<int>((r.height - (y - r.origin_y_m) / r.cell_size_m) *
                         scale));
  };
  for (const GasReading& g : readings) {
    cv::circle(big, to_px(g.x_m, g.y_m), 1, cv::Scalar(255, 255, 255),
               cv::FILLED);
  }
  for (const auto& [tx, ty] : truth) {
    const cv::Point p = to_px(tx, ty);
    cv::drawMarker(big, p, cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 18, 3);
  }
  for (std::size_t i = 0; i < spots.size(); ++i) {
    const cv::Point p = to_px(spots[i].x_m, spots[i].y_m);
    cv::circle(big, p, 9, cv::Scalar(255, 0, 255), 2);
    cv::putText(big, std::to_string(i + 1), p + cv::Point(10, -8),
                cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 0, 255), 1,
                cv::LINE_AA);
  }
  // Legend: a colour bar below the map with its ends labelled.
  const int bar_h = 54;
  cv::Mat out(big.rows + bar_h, std::max(big.cols, 420), CV_8UC3,
              cv::Scalar(255, 255, 255));
  big.copyTo(out(cv::Rect(0, 0, big.cols, big.rows)));
  const int bar_w = std::min(out.cols - 20, 400);
  for (int x = 0; x < bar_w; ++x) {
    cv::Mat one(
        1, 1, CV_8UC1,
        cv::Scalar(static_cast<double>(255 * x / std::max(1, bar_w - 1))));
    cv::Mat c;
    cv::applyColorMap(one, c, cv::COLORMAP_VIRIDIS);
    cv::line(out, cv::Point(10 + x, big.rows + 6),
             cv::Point(10 + x, big.rows + 20), c.at<cv::Vec3b>(0, 0));
  }
  char lo_s[64], hi_s[64];
  std::snprintf(lo_s, sizeof lo_s, "%.4g", lo);
  std::snprintf(hi_s, sizeof hi_s, "%.4g", hi);
  const cv::Scalar ink(0, 0, 0);
  cv::putText(out, lo_s, cv::Point(10, big.rows + 36), cv::FONT_HERSHEY_SIMPLEX,
              0.45, ink, 1, cv::LINE_AA);
  cv::putText(out, hi_s, cv::Point(10 + bar_w - 50, big.rows + 36),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
  cv::putText(out, title, cv::Point(10, big.rows + 50),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
  return out;
}

// Distance from a 3-D suspected source to the nearest true one: 3-D where
// the truth has a height, horizontal where it does not.
double DistanceToTruth3d(const GasHotSpot3d& s, const Args& args) {
  double best = INFINITY;
  for (std::size_t i = 0; i < args.truth.size(); ++i) {
    const auto& [tx, ty] = args.truth[i];
    const double tz = args.truth_z[i];
    const double dz = std::isfinite(tz) ? s.z_m - tz : 0;
    best = std::min(best, std::sqrt((s.x_m - tx) * (s.x_m - tx) +
                                    (s.y_m - ty) * (s.y_m - ty) + dz * dz));
  }
  return best;
}

// The largest value over z (top view) or over y (side view, rows along z)
// of a voxel field, as a 2-D raster for Heatmap; confidence likewise.
GasMapRaster Projection(const GasVoxelRaster& v, const std::vector<double>& f,
                        bool top) {
  GasMapRaster r;
  r.origin_x_m = v.origin_x_m;
  r.origin_y_m = top ? v.origin_y_m : v.origin_z_m;
  r.cell_size_m = v.cell_size_m;
  r.width = v.nx;
  r.height = top ? v.ny : v.nz;
  const std::size_t cells = static_cast<std::size_t>(r.width) * r.height;
  r.mean.assign(cells, -INFINITY);
  r.confidence.assign(cells, 0);
  for (int iz = 0; iz < v.nz; ++iz) {
    for (int iy = 0; iy < v.ny; ++iy) {
      for (int ix = 0; ix < v.nx; ++ix) {
        const std::size_t k =
            (static_cast<std::size_t>(iz) * v.ny + iy) * v.nx + ix;
        const std::size_t p =
            static_cast<std::size_t>(top ? iy : iz) * r.width + ix;
        if (f[k] > r.mean[p]) {
          r.mean[p] = f[k];
          r.confidence[p] = v.confidence[k];
        }
      }
    }
  }
  return r;
}

int Run3d(const Args& args, const GasReadingFile& file,
          std::chrono::steady_clock::time_point started) {
  std::vector<GasReading3d> readings;
  readings.reserve(file.readings.size());
  for (std::size_t i = 0; i < file.readings.size(); ++i) {
    const GasReading& r = file.readings[i];
    readings.push_back({r.x_m, r.y_m, file.z_m[i], r.value, r.time_s});
  }
  const ValueRange range = RangeOf(file.readings);
  const double span = range.max > range.min ? range.max - range.min : 1;
  std::vector<GasReading3d> normalised = readings;
  for (GasReading3d& r : normalised) {
    r.value = range.max > range.min ? (r.value - range.min) / span : 0;
  }
  KernelDmv3dOptions options;
  options.cell_size_m = args.cell_given ? args.cell_m : 0.25;
  options.recency_decay_per_s = args.decay_per_s;
  options.vertical_kernel_width_m = args.sigma_z_m;

  // Kernel width by cross-validated NLPD over interleaved blocks, as in 2-D.
  const std::vector<int> fold_of =
      BlockFolds(normalised.size(), args.block, args.folds);
  const std::vector<double> sigmas =
      args.auto_sigma ? args.sigmas : std::vector<double>{args.sigma_m};
  Json cv_json = Json::array();
  double best_sigma = sigmas[0], best_nlpd = INFINITY;
  const int total = static_cast<int>(sigmas.size()) * args.folds;
  int done = 0;
  for (double sigma : sigmas) {
    KernelDmv3dOptions o = options;
    o.kernel_width_m = sigma;
    // Candidates on voxels of max(cell, sigma / 4): a wide kernel on fine
    // voxels costs (sigma / c)^3 per reading and changes little.
    o.cell_size_m = std::max(options.cell_size_m, sigma / 4);
    if (args.sigma_z_m > 0) o.vertical_kernel_width_m = args.sigma_z_m;
    double sum = 0, worst = -INFINITY;
    for (int f = 0; f < args.folds; ++f) {
      auto map = KernelDmv3dMap::Create(o);
      if (!map) {
        std::cerr << "canary-gasmap: " << map.error().message << "\n";
        return 1;
      }
      std::vector<GasReading3d> test;
      for (std::size_t i = 0; i < normalised.size(); ++i) {
        if (fold_of[i] == f) {
          test.push_back(normalised[i]);
        } else {
          (void)map->Add(normalised[i]);
        }
      }
      auto nlpd = PredictiveNlpd3d(*map, test);
      if (!nlpd) {
        std::cerr << "canary-gasmap: " << nlpd.error().message << "\n";
        return 1;
      }
      sum += *nlpd;
      worst = std::max(worst, *nlpd);
      if (!args.quiet) {
        ++done;
        std::fprintf(
            stderr, "\rcross-validation (3-D) [%-40s] %d/%d maps",
            std::string(static_cast<std::size_t>(40 * done / total), '#')
                .c_str(),
            done, total);
        if (done == total) std::fputc('\n', stderr);
      }
    }
    const double mean = sum / args.folds;
    cv_json.push_back({{"kernel_width_m", sigma},
                       {"cell_size_m", o.cell_size_m},
                       {"mean_nlpd", mean},
                       {"worst_nlpd", worst}});
    if (mean < best_nlpd) {
      best_nlpd = mean;
      best_sigma = sigma;
    }
  }
  options.kernel_width_m = best_sigma;

  auto build = [&](double sigma) -> canary::Result<KernelDmv3dMap> {
    KernelDmv3dOptions o = options;
    o.kernel_width_m = sigma;
    auto map = KernelDmv3dMap::Create(o);
    if (!map) return canary::Unexpected{map.error()};
    for (std::size_t i = 0; i < readings.size(); ++i) {
      if (auto s = map->Add(readings[i]); !s) {
        return canary::MakeError(
            s.error().code,
            "reading " + std::to_string(i + 1) + ": " + s.error().message);
      }
    }
    return map;
  };
  auto map = build(best_sigma);
  auto source_map = map ? build(args.source_sigma_m) : map;
  if (!map || !source_map) {
    std::cerr << "canary-gasmap: "
              << (!map ? map.error() : source_map.error()).message << "\n";
    return 1;
  }
  auto raster = map->RenderAll(2 * best_sigma);
  auto source_raster = source_map->RenderAll(2 * args.source_sigma_m);
  if (!raster || !source_raster) {
    std::cerr << "canary-gasmap: "
              << (!raster ? raster.error() : source_raster.error()).message
              << " (a coarser --cell helps)\n";
    return 1;
  }
  HotSpotOptions spot_options;
  spot_options.min_separation_m = std::max(3.0, 3 * args.source_sigma_m);
  spot_options.max_support_distance_m = args.source_sigma_m;
  const auto spots = FindHotSpots3d(*source_raster, spot_options, &readings);

  // Views: the largest mean over z (top) and over y (side), with the
  // readings, the suspected sources and the truth drawn in the same plane.
  const std::string unit = args.unit;
  char width_s[96];
  std::snprintf(width_s, sizeof width_s, "sigma %.3g m, z %.3g m", best_sigma,
                args.sigma_z_m > 0 ? args.sigma_z_m : best_sigma);
  for (bool top : {true, false}) {
    const GasMapRaster view = Projection(*raster, raster->mean, top);
    std::vector<GasReading> points;
    for (const GasReading3d& r : readings) {
      points.push_back({r.x_m, top ? r.y_m : r.z_m, r.value, r.time_s});
    }
    std::vector<GasHotSpot> marks;
    for (const GasHotSpot3d& s : spots) {
      marks.push_back({s.x_m, top ? s.y_m : s.z_m, s.value, s.confidence});
    }
    std::vector<std::pair<double, double>> truth;
    for (std::size_t i = 0; i < args.truth.size(); ++i) {
      if (top) {
        truth.push_back(args.truth[i]);
      } else if (std::isfinite(args.truth_z[i])) {
        truth.push_back({args.truth[i].first, args.truth_z[i]});
      }
    }
    const cv::Mat img =
        Heatmap(view, view.mean, range.min, range.max, true,
                std::string(top ? "top view (max over z)"
                                : "side view x-z (max over y)") +
                    ", mean, " + unit + ", " + width_s,
                points, marks, truth);
    const std::string name = top ? "mean_top.png" : "mean_side.png";
    if (!cv::imwrite((fs::path(args.out) / name).string(), img)) {
      std::cerr << "canary-gasmap: cannot write " << name << "\n";
      return 1;
    }
  }

  Json spots_json = Json::array();
  for (const GasHotSpot3d& s : spots) {
    Json j = {{"x_m", s.x_m},
              {"y_m", s.y_m},
              {"z_m", s.z_m},
              {"value", s.value},
              {"confidence", s.confidence}};
    if (!args.truth.empty()) {
      j["distance_to_nearest_true_source_m"] = DistanceToTruth3d(s, args);
    }
    spots_json.push_back(j);
  }
  Json voxels = {{"origin_m",
                  {raster->origin_x_m, raster->origin_y_m, raster->origin_z_m}},
                 {"cell_size_m", raster->cell_size_m},
                 {"size", {raster->nx, raster->ny, raster->nz}},
                 {"order", "index (iz * ny + iy) * nx + ix"},
                 {"unit", unit},
                 {"background_mean", raster->background_mean},
                 {"background_variance", raster->background_variance},
                 {"mean", raster->mean},
                 {"variance", raster->variance},
                 {"confidence", raster->confidence},
                 {"suspected_sources", spots_json}};
  std::ofstream(fs::path(args.out) / "voxels.json") << voxels.dump() << "\n";
  Json truth = Json::array();
  for (std::size_t i = 0; i < args.truth.size(); ++i) {
    Json t = {{"x_m", args.truth[i].first}, {"y_m", args.truth[i].second}};
    if (std::isfinite(args.truth_z[i])) t["z_m"] = args.truth_z[i];
    truth.push_back(t);
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started)
          .count();
  Json summary = {
      {"dimensions", 3},
      {"readings", readings.size()},
      {"unit", unit},
      {"value_min", range.min},
      {"value_max", range.max},
      {"kernel_width_m", best_sigma},
      {"vertical_kernel_width_m",
       args.sigma_z_m > 0 ? args.sigma_z_m : best_sigma},
      {"kernel_width_chosen_by", args.auto_sigma ? "cross-validation" : "user"},
      {"cell_size_m", options.cell_size_m},
      {"source_kernel_width_m", args.source_sigma_m},
      {"recency_decay_per_s", options.recency_decay_per_s},
      {"cross_validation", cv_json},
      {"nlpd",
       {{"blocks",
         {{"description", std::to_string(args.folds) +
                              "-fold cross-validation over interleaved "
                              "blocks of " +
                              std::to_string(args.block) + " readings"},
          {"nlpd_normalised", best_nlpd},
          {"nlpd_in_unit", best_nlpd + std::log(span)}}}}},
      {"true_sources", truth},
      {"suspected_sources", spots_json},
      {"voxels", {raster->nx, raster->ny, raster->nz}},
      {"wall_time_s", wall_s}};
  std::ofstream(fs::path(args.out) / "summary.json") << summary.dump(2) << "\n";
  if (!args.quiet) {
    std::printf(
        "%zu readings in 3-D, %s %.4g..%.4g; sigma %.3g m%s, voxels "
        "%.3g m (%d x %d x %d)\n",
        readings.size(), unit.c_str(), range.min, range.max, best_sigma,
        args.auto_sigma ? " (cross-validated)" : "", options.cell_size_m,
        raster->nx, raster->ny, raster->nz);
    std::printf("NLPD blocks %7.3f  (normalised)\n", best_nlpd);
    for (std::size_t i = 0; i < spots.size(); ++i) {
      std::printf("suspected source %zu: (%.2f, %.2f, %.2f) m, %.4g", i + 1,
                  spots[i].x_m, spots[i].y_m, spots[i].z_m, spots[i].value);
      if (!args.truth.empty()) {
        std::printf(", %.2f m from the nearest true source",
                    DistanceToTruth3d(spots[i], args));
      }
      std::printf("\n");
    }
    std::printf(
        "wrote %s/{mean_top,mean_side}.png, voxels.json, summary.json "
        "in %.2f s\n",
        args.out.c_str(), wall_s);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const auto started = std::chrono::steady_clock::now();
  Args args;
  std::string why;
  if (!ParseArgs(argc, argv, &args, &why)) {
    std::cerr << (why.empty() ? "" : "canary-gasmap: " + why + "\n") << kUsage;
    return 2;
  }
  if (!args.truth_json.empty() &&
      !ReadTruthJson(args.truth_json, args.truth_type, &args.truth,
                     &args.truth_z, &why)) {
    std::cerr << "canary-gasmap: " << why << "\n";
    return 1;
  }
  std::ifstream in(args.readings);
  if (!in) {
    std::cerr << "canary-gasmap: cannot read " << args.readings << "\n";
    return 1;
  }
  std::optional<GasReadingColumns> columns;
  if (!args.columns.empty()) {
    auto c = ParseGasReadingColumns(args.columns);
    if (!c) {
      std::cerr << "canary-gasmap: " << c.error().message << "\n";
      return 2;
    }
    columns = *c;
  }
  auto file = ReadGasReadings(in, columns ? &*columns : nullptr);
  if (!file) {
    std::cerr << "canary-gasmap: " << args.readings << ": "
              << file.error().message << "\n";
    return 1;
  }
  std::vector<GasReading>& readings = file->readings;
  std::error_code ec;
  fs::create_directories(args.out, ec);
  if (ec) {
    std::cerr << "canary-gasmap: cannot create " << args.out << ": "
              << ec.message() << "\n";
    return 1;
  }
  if (args.three_d) {
    if (file->z_m.empty()) {
      std::cerr << "canary-gasmap: --3d needs readings with z (columns xyzv "
                   "or xyzvt)\n";
      return 1;
    }
    if (args.auto_decay || !args.walls.empty()) {
      std::cerr << "canary-gasmap: --decay auto and --walls are for 2-D "
                   "maps\n";
      return 2;
    }
    return Run3d(args, *file, started);
  }
  if (!file->z_m.empty() && !args.quiet) {
    std::cerr << "canary-gasmap: z is read but the map is 2-D; it is "
                 "ignored\n";
  }

  // NLPD on readings normalised to [0, 1] (the paper's Eq. 2), so it
  // compares with the published figures; the maps keep the unit.
  const ValueRange range = RangeOf(readings);
  const std::vector<GasReading> normalised = Normalised(readings, range);
  const double log_span =
      range.max > range.min ? std::log(range.max - range.min) : 0;

  // Walls: the occupied cells of a map_server map, as barriers on each
  // cell size a map here uses.
  std::vector<std::pair<double, double>> wall_points;
  if (!args.walls.empty()) {
    std::ifstream yaml_in(args.walls);
    if (!yaml_in) {
      std::cerr << "canary-gasmap: cannot read " << args.walls << "\n";
      return 1;
    }
    auto yaml = ReadMapServerYaml(yaml_in);
    if (!yaml) {
      std::cerr << "canary-gasmap: " << args.walls << ": "
                << yaml.error().message << "\n";
      return 1;
    }
    const fs::path image_path =
        fs::path(yaml->image).is_absolute()
            ? fs::path(yaml->image)
            : fs::path(args.walls).parent_path() / yaml->image;
    std::ifstream pgm_in(image_path, std::ios::binary);
    auto image = pgm_in ? ReadPgm(pgm_in)
                        : canary::Result<MapServerImage>(canary::MakeError(
                              "bad_pgm", "cannot read the image"));
    if (!image) {
      std::cerr << "canary-gasmap: " << image_path.string() << ": "
                << image.error().message << "\n";
      return 1;
    }
    wall_points = OccupiedPoints(*image, *yaml);
  }
  std::map<double, std::shared_ptr<const GasBarriers>> barriers_by_cell;
  auto barriers_at = [&](double cell_m) -> std::shared_ptr<const GasBarriers> {
    if (wall_points.empty()) return nullptr;
    auto& b = barriers_by_cell[cell_m];
    if (!b) {
      b = std::make_shared<const GasBarriers>(
          GasBarriers::FromPoints(cell_m, wall_points));
    }
    return b;
  };

  KernelDmvOptions options;
  options.kernel_width_m = args.sigma_m;
  options.cell_size_m = args.cell_m;
  options.recency_decay_per_s = args.decay_per_s;
  options.barriers = barriers_at(args.cell_m);

  const std::vector<int> fold_of =
      BlockFolds(normalised.size(), args.block, args.folds);
  std::vector<std::pair<double, double>> candidates;
  if (args.auto_sigma) {
    // The paper's advice: search on coarse cells (the cell size matters
    // little), then draw the chosen width on the fine grid.
    for (double s : args.sigmas) {
      candidates.push_back({s, std::max(args.cell_m, s / 8)});
    }
  } else {
    candidates.push_back({args.sigma_m, args.cell_m});
  }
  auto progress = [&](int done, int total) {
    if (args.quiet) return;
    std::fprintf(
        stderr, "\rcross-validation [%-40s] %d/%d maps",
        std::string(static_cast<std::size_t>(40 * done / total), '#').c_str(),
        done, total);
    if (done == total) std::fputc('\n', stderr);
  };
  // Barriers are per cell size: with walls, one candidate at a time.
  canary::Result<std::vector<CrossValidationScore>> cv_scores =
      std::vector<CrossValidationScore>{};
  for (const auto& candidate : candidates) {
    if (!cv_scores) break;
    KernelDmvOptions base = options;
    base.barriers = barriers_at(candidate.second);
    auto one = CrossValidate(
        normalised, fold_of, args.folds, false, base, {candidate}, {},
        [&](int done, int total) {
          progress(static_cast<int>(cv_scores->size()) * total + done,
                   static_cast<int>(candidates.size()) * total);
        });
    if (!one) {
      cv_scores = canary::Unexpected{one.error()};
    } else {
      cv_scores->push_back(one->front());
    }
  }
  if (!cv_scores) {
    std::cerr << "canary-gasmap: " << cv_scores.error().message << "\n";
    return 1;
  }
  const auto best = std::min_element(
      cv_scores->begin(), cv_scores->end(),
      [](const CrossValidationScore& a, const CrossValidationScore& b) {
        return a.mean_nlpd < b.mean_nlpd;
      });
  options.kernel_width_m = best->kernel_width_m;

  // TD Kernel DM+V's beta from the data: the past predicting the future is
  // what the decay is for, so each candidate is scored by the first 80 %
  // of the readings (in time order) predicting the last 20 %.
  Json decay_json = Json::array();
  if (args.auto_decay) {
    std::vector<std::size_t> order(normalised.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) {
      return normalised[a].time_s < normalised[b].time_s;
    });
    const std::size_t cut = order.size() * 8 / 10;
    double best_nlpd = INFINITY;
    for (double beta : args.decays) {
      KernelDmvOptions o = options;
      o.recency_decay_per_s = beta;
      auto past = KernelDmvMap::Create(o);
      if (!past) {
        std::cerr << "canary-gasmap: " << past.error().message << "\n";
        return 1;
      }
      std::vector<GasReading> future;
      for (std::size_t i = 0; i < order.size(); ++i) {
        if (i < cut) {
          (void)past->Add(normalised[order[i]]);
        } else {
          future.push_back(normalised[order[i]]);
        }
      }
      auto nlpd = PredictiveNlpd(*past, future);
      if (!nlpd) continue;
      decay_json.push_back(
          {{"recency_decay_per_s", beta}, {"nlpd_first_80_last_20", *nlpd}});
      if (*nlpd < best_nlpd) {
        best_nlpd = *nlpd;
        options.recency_decay_per_s = beta;
      }
    }
    if (!args.quiet) {
      std::fprintf(stderr, "decay chosen: beta %.3g /s (NLPD %.3f)\n",
                   options.recency_decay_per_s, best_nlpd);
    }
  }

  // Held-out NLPD at the chosen width, three ways.
  std::vector<Protocol> protocols;
  {
    Protocol p{"blocks", std::to_string(args.folds) +
                             "-fold cross-validation over "
                             "interleaved blocks of " +
                             std::to_string(args.block) + " readings"};
    p.mean = best->mean_nlpd;
    p.repeats = args.folds;
    p.ok = true;
    protocols.push_back(p);
  }
  {
    // The paper's parameter-search protocol: 5 % of the readings, drawn at
    // random, train; the other 95 % test. Repeated over 20 draws.
    Protocol p{"random_5_95",
               "5 % of the readings at random train, 95 % test (the "
               "paper's parameter search), 20 draws"};
    std::mt19937 rng(args.seed);
    std::vector<double> values;
    for (int rep = 0; rep < 20; ++rep) {
      auto map = KernelDmvMap::Create(options);
      std::vector<GasReading> test;
      std::bernoulli_distribution pick(0.05);
      for (const GasReading& r : normalised) {
        if (pick(rng)) {
          (void)map->Add(r);
        } else {
          test.push_back(r);
        }
      }
      if (map->empty()) continue;
      auto nlpd = PredictiveNlpd(*map, test);
      if (nlpd) values.push_back(*nlpd);
    }
    if (!values.empty()) {
      p.ok = true;
      p.repeats = static_cast<int>(values.size());
      p.mean =
          std::accumulate(values.begin(), values.end(), 0.0) / values.size();
      double ss = 0;
      for (double v : values) ss += (v - p.mean) * (v - p.mean);
      p.std = std::sqrt(ss / values.size());
    }
    protocols.push_back(p);
  }
  {
    // The time-dependent papers' protocol: the first 80 % train, the last
    // 20 % test.
    Protocol p{"first_80_last_20",
               "the first 80 % of the readings train, the last 20 % test"};
    auto map = KernelDmvMap::Create(options);
    std::vector<GasReading> test;
    const std::size_t cut = normalised.size() * 8 / 10;
    for (std::size_t i = 0; i < normalised.size(); ++i) {
      if (i < cut) {
        (void)map->Add(normalised[i]);
      } else {
        test.push_back(normalised[i]);
      }
    }
    if (!map->empty() && !test.empty()) {
      auto nlpd = PredictiveNlpd(*map, test);
      if (nlpd) {
        p.ok = true;
        p.mean = *nlpd;
        p.repeats = 1;
      }
    }
    protocols.push_back(p);
  }

  // The map of every reading, in the file's unit.
  auto map = KernelDmvMap::Create(options);
  if (!map) {
    std::cerr << "canary-gasmap: " << map.error().message << "\n";
    return 1;
  }
  for (std::size_t i = 0; i < readings.size(); ++i) {
    auto added = map->Add(readings[i]);
    if (!added) {
      std::cerr << "canary-gasmap: reading " << i + 1 << ": "
                << added.error().message << "\n";
      return 1;
    }
  }
  auto raster = map->RenderAll(2 * options.kernel_width_m);
  if (!raster) {
    std::cerr << "canary-gasmap: " << raster.error().message << "\n";
    return 1;
  }
  // Suspected sources from the map at the source width.
  KernelDmvOptions source_options = options;
  source_options.kernel_width_m = args.source_sigma_m;
  auto source_map = KernelDmvMap::Create(source_options);
  if (!source_map) {
    std::cerr << "canary-gasmap: " << source_map.error().message << "\n";
    return 1;
  }
  for (const GasReading& r : readings) (void)source_map->Add(r);
  auto source_raster = source_map->RenderAll(2 * args.source_sigma_m);
  if (!source_raster) {
    std::cerr << "canary-gasmap: " << source_raster.error().message << "\n";
    return 1;
  }
  const double separation_m = std::max(3.0, 3 * args.source_sigma_m);
  HotSpotOptions spot_options;
  spot_options.min_separation_m = separation_m;
  spot_options.max_support_distance_m = args.source_sigma_m;
  const auto mean_spots = FindHotSpots(*source_raster, spot_options, &readings);
  spot_options.field = GasField::kVariance;
  const auto variance_spots =
      FindHotSpots(*source_raster, spot_options, &readings);

  auto max_of = [](const std::vector<double>& v) {
    return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
  };
  const std::string unit = args.unit;
  char width_s[64];
  std::snprintf(width_s, sizeof width_s, "sigma %.3g m",
                options.kernel_width_m);
  char source_s[64];
  std::snprintf(source_s, sizeof source_s, "sigma %.3g m", args.source_sigma_m);
  const cv::Mat mean_png =
      Heatmap(*raster, raster->mean, range.min, range.max, true,
              "mean, " + unit + ", " + width_s + " (faded: low confidence)",
              readings, {}, args.truth);
  const cv::Mat var_png =
      Heatmap(*raster, raster->variance, 0, max_of(raster->variance), true,
              "variance, " + unit + "^2, " + width_s, readings, {}, args.truth);
  const cv::Mat conf_png = Heatmap(
      *raster, raster->confidence, 0, 1, false,
      std::string("confidence (alpha), ") + width_s, readings, {}, args.truth);
  const cv::Mat source_mean_png = Heatmap(
      *source_raster, source_raster->mean, range.min, range.max, true,
      "mean, " + unit + ", " + source_s + "; suspected sources numbered",
      readings, mean_spots, args.truth);
  const cv::Mat source_var_png =
      Heatmap(*source_raster, source_raster->variance, 0,
              max_of(source_raster->variance), true,
              "variance, " + unit + "^2, " + source_s + "; suspected sources",
              readings, variance_spots, args.truth);
  for (const auto& [name, img] :
       {std::pair<std::string, const cv::Mat*>{"mean.png", &mean_png},
        {"variance.png", &var_png},
        {"confidence.png", &conf_png},
        {"source_mean.png", &source_mean_png},
        {"source_variance.png", &source_var_png}}) {
    if (!cv::imwrite((fs::path(args.out) / name).string(), *img)) {
      std::cerr << "canary-gasmap: cannot write " << name << "\n";
      return 1;
    }
  }

  Json truth = Json::array();
  for (const auto& [x, y] : args.truth)
    truth.push_back({{"x_m", x}, {"y_m", y}});
  Json grid = {
      {"origin_x_m", raster->origin_x_m},
      {"origin_y_m", raster->origin_y_m},
      {"cell_size_m", raster->cell_size_m},
      {"width", raster->width},
      {"height", raster->height},
      {"row_order", "row 0 at the lowest y, x fastest"},
      {"unit", unit},
      {"background_mean", raster->background_mean},
      {"background_variance", raster->background_variance},
      {"mean", raster->mean},
      {"variance", raster->variance},
      {"confidence", raster->confidence},
      {"suspected_sources_mean", HotSpotsJson(mean_spots, args.truth)},
      {"suspected_sources_variance", HotSpotsJson(variance_spots, args.truth)}};
  std::ofstream(fs::path(args.out) / "grid.json") << grid.dump() << "\n";

  Json cv_json = Json::array();
  for (const auto& s : *cv_scores) {
    cv_json.push_back({{"kernel_width_m", s.kernel_width_m},
                       {"cell_size_m", s.cell_size_m},
                       {"mean_nlpd", s.mean_nlpd},
                       {"worst_nlpd", s.worst_nlpd}});
  }
  Json nlpd = Json::object();
  for (const Protocol& p : protocols) {
    if (!p.ok) continue;
    nlpd[p.name] = {{"description", p.description},
                    {"nlpd_normalised", p.mean},
                    {"std", p.std},
                    {"repeats", p.repeats},
                    {"nlpd_in_unit", p.mean + log_span}};
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started)
          .count();
  Json summary = {
      {"readings", readings.size()},
      {"unit", unit},
      {"value_min", range.min},
      {"value_max", range.max},
      {"has_time", file->has_time},
      {"kernel_width_m", options.kernel_width_m},
      {"kernel_width_chosen_by", args.auto_sigma ? "cross-validation" : "user"},
      {"cell_size_m", options.cell_size_m},
      {"source_kernel_width_m", args.source_sigma_m},
      {"confidence_scale", map->confidence_scale()},
      {"walls", args.walls.empty() ? Json(nullptr) : Json(args.walls)},
      {"wall_cells", wall_points.size()},
      {"recency_decay_per_s", options.recency_decay_per_s},
      {"recency_decay_chosen_by",
       args.auto_decay ? "first 80 % predicting the last 20 %" : "user"},
      {"decay_search", decay_json},
      {"cross_validation", cv_json},
      {"nlpd", nlpd},
      {"nlpd_note",
       "on readings normalised to [0, 1] by the file's min and max (the "
       "paper's Eq. 2); nlpd_in_unit adds log(max - min)"},
      {"true_sources", truth},
      {"suspected_sources_mean", HotSpotsJson(mean_spots, args.truth)},
      {"suspected_sources_variance", HotSpotsJson(variance_spots, args.truth)},
      {"grid", {{"width", raster->width}, {"height", raster->height}}},
      {"wall_time_s", wall_s}};
  std::ofstream(fs::path(args.out) / "summary.json") << summary.dump(2) << "\n";

  if (!args.quiet) {
    std::printf("%zu readings, %s %.4g..%.4g; sigma %.3g m%s, cells %.3g m\n",
                readings.size(), unit.c_str(), range.min, range.max,
                options.kernel_width_m,
                args.auto_sigma ? " (cross-validated)" : "",
                options.cell_size_m);
    for (const Protocol& p : protocols) {
      if (!p.ok) continue;
      std::printf("NLPD %-17s %7.3f", p.name.c_str(), p.mean);
      if (p.repeats > 1 && p.std > 0) std::printf(" +- %.3f", p.std);
      std::printf("  (normalised; %.3f in %s)\n", p.mean + log_span,
                  unit.c_str());
    }
    auto print_spots = [&](const char* what,
                           const std::vector<GasHotSpot>& spots) {
      for (std::size_t i = 0; i < spots.size(); ++i) {
        std::printf("suspected source (%s max %zu): (%.2f, %.2f) m, %.4g", what,
                    i + 1, spots[i].x_m, spots[i].y_m, spots[i].value);
        if (!args.truth.empty()) {
          double d = INFINITY;
          for (const auto& [tx, ty] : args.truth) {
            d = std::min(d, std::hypot(spots[i].x_m - tx, spots[i].y_m - ty));
          }
          std::printf(", %.2f m from the nearest true source", d);
        }
        std::printf("\n");
      }
    };
    print_spots("mean", mean_spots);
    print_spots("variance", variance_spots);
    std::printf(
        "wrote %s/{mean,variance,confidence}.png, grid.json, "
        "summary.json in %.2f s\n",
        args.out.c_str(), wall_s);
  }
  return 0;
}
