// canary-features: local image features from the command line, so anyone
// can check Canary's SURF with their own tools.
//   detect IMAGE --detector NAME --out FILE.json   keypoints (x, y, size,
//       angle, response, Laplacian sign) and descriptors
//   evaluate SEQUENCE_DIR [--detectors a,b,...]    the Oxford protocol
//       (mapping/evaluation/feature_repeatability.h): img1 against img2..6
//       with the H1toNp homographies; a Markdown table
//   time IMAGE [--detectors a,b,...] [--size WxH] [--runs N]   median
//       milliseconds per image on one thread
//   euroc DIR [--detectors surf,usurf] [--pairs 0-1,2-3]   stereo features
//       of one pair into a map at its true pose, the other pair localised
//       against it (mapping/features/feature_map.h), errors against the
//       ground truth (DIR: EuRoC lcd_pairs layout)
// Exit 0 on success, 1 on bad input (with a message), 2 on usage errors.
#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "mapping/evaluation/feature_repeatability.h"
#include "mapping/features/camera_calibration.h"
#include "mapping/features/feature_map.h"
#include "mapping/features/opencv_extractors.h"
#include "mapping/features/opencv_gray_image.h"
#include "mapping/features/stereo.h"

namespace {

using namespace canary::mapping;  // NOLINT(build/namespaces): a tool.
using Json = nlohmann::json;

constexpr const char* kUsage =
    "usage: canary-features detect IMAGE --detector NAME --out FILE.json\n"
    "                       [--threshold T] [--max N] [--step PX]\n"
    "       canary-features evaluate SEQUENCE_DIR [--detectors a,b,...]\n"
    "                       [--images 2,3,4,5,6] [--json FILE]\n"
    "       canary-features time IMAGE [--detectors a,b,...] [--size WxH]\n"
    "                       [--runs N]\n"
    "       canary-features euroc DIR [--detectors surf,usurf] [--pairs "
    "0-1,2-3]\n"
    "  NAME: surf, usurf, sift, orb, akaze (default detectors: all)\n"
    "  --threshold T  SURF's Hessian threshold (default 40)\n"
    "  --max N        keep the N strongest points (ORB: 2000 by default)\n"
    "  --step PX      SURF's first-octave sampling step (default 1)\n"
    "  SEQUENCE_DIR   img1.* .. img6.* and H1to2p .. H1to6p (Oxford layout)\n";

struct Args {
  std::string command, path, out, json;
  std::vector<std::string> detectors = FeatureExtractorNames();
  std::vector<int> images = {2, 3, 4, 5, 6};
  std::vector<std::pair<int, int>> pairs = {{0, 1}, {2, 3}};
  bool detectors_given = false;
  FeatureExtractorOptions options;
  int width = 640, height = 480, runs = 20;
  bool resize = true;
};

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

bool ParseArgs(int argc, char** argv, Args* args) {
  if (argc < 3) return false;
  args->command = argv[1];
  args->path = argv[2];
  for (int i = 3; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) return false;
    const std::string value = argv[++i];
    try {
      if (flag == "--detector" || flag == "--detectors") {
        args->detectors = Split(value);
        args->detectors_given = true;
      } else if (flag == "--pairs") {
        args->pairs.clear();
        for (const std::string& p : Split(value)) {
          int a = 0, b = 0;
          if (std::sscanf(p.c_str(), "%d-%d", &a, &b) != 2) return false;
          args->pairs.emplace_back(a, b);
        }
      } else if (flag == "--out") {
        args->out = value;
      } else if (flag == "--json") {
        args->json = value;
      } else if (flag == "--threshold") {
        args->options.surf.hessian_threshold = std::stod(value);
      } else if (flag == "--max") {
        args->options.max_keypoints = std::stoi(value);
      } else if (flag == "--step") {
        args->options.surf.initial_step_px = std::stoi(value);
      } else if (flag == "--runs") {
        args->runs = std::max(1, std::stoi(value));
      } else if (flag == "--images") {
        args->images.clear();
        for (const std::string& n : Split(value)) {
          args->images.push_back(std::stoi(n));
        }
      } else if (flag == "--size") {
        if (value == "native") {
          args->resize = false;
        } else if (std::sscanf(value.c_str(), "%dx%d", &args->width,
                               &args->height) != 2 ||
                   args->width <= 0 || args->height <= 0) {
          return false;
        }
      } else {
        return false;
      }
    } catch (const std::exception&) {
      return false;
    }
  }
  return !args->detectors.empty();
}

std::optional<GrayImage> LoadGray(const std::string& path, std::string* error) {
  const cv::Mat mat = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (mat.empty()) {
    *error = "cannot read image " + path;
    return std::nullopt;
  }
  return GrayImageFromMat(mat);
}

GrayImage Resized(const GrayImage& image, int width, int height) {
  const cv::Mat in(image.height, image.width, CV_8UC1,
                   const_cast<uint8_t*>(image.pixels.data()));
  cv::Mat out;
  cv::resize(in, out, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  GrayImage result(width, height);
  for (int y = 0; y < height; ++y) {
    std::copy_n(out.ptr<uint8_t>(y), width, &result.pixels[y * width]);
  }
  return result;
}

std::optional<Eigen::Matrix3d> LoadHomography(const std::string& path) {
  std::ifstream in(path);
  Eigen::Matrix3d h;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      if (!(in >> h(r, c))) return std::nullopt;
    }
  }
  if (!h.allFinite() || std::abs(h.determinant()) < 1e-12) return std::nullopt;
  return h;
}

std::string FindImage(const std::string& dir, int n) {
  for (const char* ext : {".ppm", ".pgm", ".png", ".jpg"}) {
    const std::string path = dir + "/img" + std::to_string(n) + ext;
    if (std::ifstream(path).good()) return path;
  }
  return "";
}

canary::Result<std::unique_ptr<FeatureExtractor>> Make(const std::string& name,
                                                       const Args& args) {
  return MakeFeatureExtractor(name, args.options);
}

int Detect(const Args& args) {
  if (args.out.empty() || args.detectors.size() != 1) {
    std::cerr << kUsage;
    return 2;
  }
  std::string error;
  const std::optional<GrayImage> image = LoadGray(args.path, &error);
  if (!image) {
    std::cerr << "canary-features: " << error << "\n";
    return 1;
  }
  auto extractor = Make(args.detectors[0], args);
  if (!extractor) {
    std::cerr << "canary-features: " << extractor.error().message << "\n";
    return 2;
  }
  const auto set = (*extractor)->Extract(*image);
  if (!set) {
    std::cerr << "canary-features: " << set.error().message << "\n";
    return 1;
  }
  Json keypoints = Json::array(), descriptors = Json::array();
  for (size_t i = 0; i < set->size(); ++i) {
    const Keypoint& k = set->keypoints[i];
    keypoints.push_back({{"x", k.x_px},
                         {"y", k.y_px},
                         {"size", k.size_px},
                         {"angle", k.angle_deg},
                         {"response", k.response},
                         {"laplacian", k.laplacian_sign},
                         {"octave", k.octave}});
    if (set->kind == DescriptorKind::kFloatL2) {
      const float* row = set->FloatRow(i);
      descriptors.push_back(
          std::vector<float>(row, row + set->descriptor_length));
    } else {
      std::ostringstream hex;
      const uint8_t* row = set->BinaryRow(i);
      for (int b = 0; b < set->descriptor_length; ++b) {
        hex << std::hex << std::setw(2) << std::setfill('0')
            << static_cast<int>(row[b]);
      }
      descriptors.push_back(hex.str());
    }
  }
  const Json doc = {
      {"detector", (*extractor)->Name()},
      {"image",
       {{"path", args.path},
        {"width", image->width},
        {"height", image->height}}},
      {"frame",
       "pixels, x right, y down, (0,0) the centre of the top-left "
       "pixel; size is the region's diameter (OpenCV KeyPoint); "
       "angle degrees from x towards y"},
      {"descriptor",
       {{"kind",
         set->kind == DescriptorKind::kFloatL2 ? "float_l2" : "binary_hamming"},
        {"length", set->descriptor_length},
        {"encoding", set->kind == DescriptorKind::kFloatL2
                         ? "array of floats"
                         : "hex string, first byte first"}}},
      {"keypoints", keypoints},
      {"descriptors", descriptors}};
  std::ofstream out(args.out);
  out << doc.dump() << "\n";
  if (!out) {
    std::cerr << "canary-features: cannot write " << args.out << "\n";
    return 1;
  }
  std::cerr << (*extractor)->Name() << ": " << set->size() << " keypoints -> "
            << args.out << "\n";
  return 0;
}

int Evaluate(const Args& args) {
  std::string error;
  const std::string first = FindImage(args.path, 1);
  std::optional<GrayImage> reference =
      first.empty() ? std::nullopt : LoadGray(first, &error);
  if (!reference) {
    std::cerr << "canary-features: no img1 in " << args.path << "\n";
    return 1;
  }
  Json report = Json::array();
  std::cout << "| detector | pair | points 1 / n | repeatability % | "
               "matching score % | correct / descriptor matches |\n"
            << "|---|---|---|---|---|---|\n";
  for (const std::string& name : args.detectors) {
    auto extractor = Make(name, args);
    if (!extractor) {
      std::cerr << "canary-features: " << extractor.error().message << "\n";
      return 2;
    }
    const auto features_1 = (*extractor)->Extract(*reference);
    if (!features_1) {
      std::cerr << "canary-features: " << features_1.error().message << "\n";
      return 1;
    }
    for (int n : args.images) {
      const std::string path = FindImage(args.path, n);
      const auto image = path.empty() ? std::nullopt : LoadGray(path, &error);
      const auto h =
          LoadHomography(args.path + "/H1to" + std::to_string(n) + "p");
      if (!image || !h) {
        std::cerr << "canary-features: img" << n << " or H1to" << n
                  << "p missing or unreadable in " << args.path << "\n";
        return 1;
      }
      std::cerr << "  " << name << " 1->" << n << " ...\n";
      const auto features_n = (*extractor)->Extract(*image);
      if (!features_n) {
        std::cerr << "canary-features: " << features_n.error().message << "\n";
        return 1;
      }
      const RepeatabilityResult r =
          EvaluateFeatures(*features_1, *features_n, *h, reference->width,
                           reference->height, image->width, image->height);
      std::cout << std::fixed << std::setprecision(1) << "| " << name << " | 1→"
                << n << " | " << r.keypoints_a << " / " << r.keypoints_b
                << " | " << 100 * r.repeatability << " | "
                << 100 * r.matching_score << " | " << r.correct_matches << " / "
                << r.descriptor_matches << " |\n";
      report.push_back({{"detector", name},
                        {"pair", "1-" + std::to_string(n)},
                        {"keypoints_1", r.keypoints_a},
                        {"keypoints_n", r.keypoints_b},
                        {"correspondences", r.correspondences},
                        {"repeatability", r.repeatability},
                        {"descriptor_matches", r.descriptor_matches},
                        {"correct_matches", r.correct_matches},
                        {"matching_score", r.matching_score}});
    }
  }
  if (!args.json.empty()) {
    std::ofstream(args.json) << report.dump(1) << "\n";
  }
  return 0;
}

int Time(const Args& args) {
  std::string error;
  std::optional<GrayImage> image = LoadGray(args.path, &error);
  if (!image) {
    std::cerr << "canary-features: " << error << "\n";
    return 1;
  }
  if (args.resize) *image = Resized(*image, args.width, args.height);
  cv::setNumThreads(1);
  std::cout << "| detector | image | keypoints | median ms | min ms |\n"
            << "|---|---|---|---|---|\n";
  for (const std::string& name : args.detectors) {
    auto extractor = Make(name, args);
    if (!extractor) {
      std::cerr << "canary-features: " << extractor.error().message << "\n";
      return 2;
    }
    std::vector<double> ms;
    size_t count = 0;
    for (int run = 0; run < args.runs + 1; ++run) {
      const auto start = std::chrono::steady_clock::now();
      const auto set = (*extractor)->Extract(*image);
      const auto end = std::chrono::steady_clock::now();
      if (!set) {
        std::cerr << "canary-features: " << set.error().message << "\n";
        return 1;
      }
      count = set->size();
      // The first run warms caches and OpenCV's lazy set-up.
      if (run > 0) {
        ms.push_back(
            std::chrono::duration<double, std::milli>(end - start).count());
      }
    }
    std::sort(ms.begin(), ms.end());
    const std::string file = args.path.substr(args.path.rfind('/') + 1);
    std::cout << std::fixed << std::setprecision(1) << "| " << name << " | "
              << file << " " << image->width << "×" << image->height << " | "
              << count << " | " << ms[ms.size() / 2] << " | " << ms.front()
              << " |\n";
  }
  return 0;
}

int Euroc(const Args& args) {
  const std::string dir = args.path + "/";
  std::ifstream left_yaml(dir + "sensorLeft.yaml"),
      right_yaml(dir + "sensorRight.yaml"), csv(dir + "gt_poses.csv");
  const auto rig = ReadEurocStereoRig(left_yaml, right_yaml);
  if (!rig) {
    std::cerr << "canary-features: " << rig.error().message << "\n";
    return 1;
  }
  const auto rect = RectifyStereo(*rig);
  const auto truth = ReadPoseCsv(csv);
  if (!rect || !truth) {
    std::cerr << "canary-features: "
              << (!rect ? rect.error().message : truth.error().message) << "\n";
    return 1;
  }
  const std::vector<std::string> detectors =
      args.detectors_given ? args.detectors
                           : std::vector<std::string>{"surf", "usurf"};
  std::cout << "| detector | pair | true motion | stereo points map / query "
               "| matches | inliers | confidence | translation error cm | "
               "rotation error ° | ms per frame (features + stereo) | ms "
               "localise |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const std::string& name : detectors) {
    auto extractor = Make(name, args);
    if (!extractor) {
      std::cerr << "canary-features: " << extractor.error().message << "\n";
      return 2;
    }
    for (const auto& [a, b] : args.pairs) {
      if (a < 0 || b < 0 || a >= static_cast<int>(truth->size()) ||
          b >= static_cast<int>(truth->size())) {
        std::cerr << "canary-features: no pose for pair " << a << "-" << b
                  << "\n";
        return 1;
      }
      std::string error;
      double frame_ms = 0;
      auto frame = [&](int i) -> std::optional<StereoFrame> {
        const auto left =
            LoadGray(dir + "left_img_" + std::to_string(i) + ".png", &error);
        const auto right =
            LoadGray(dir + "right_img_" + std::to_string(i) + ".png", &error);
        if (!left || !right) return std::nullopt;
        const auto start = std::chrono::steady_clock::now();
        auto f = ProcessStereoFrame(**extractor, *left, *right, *rig, *rect);
        frame_ms += std::chrono::duration<double, std::milli>(
                        std::chrono::steady_clock::now() - start)
                        .count();
        if (!f) {
          error = f.error().message;
          return std::nullopt;
        }
        return std::move(*f);
      };
      const auto map_frame = frame(a);
      const auto query_frame = frame(b);
      if (!map_frame || !query_frame) {
        std::cerr << "canary-features: " << error << "\n";
        return 1;
      }
      FeatureMap3D map;
      map.AddFrame(map_frame->left, map_frame->features,
                   (*truth)[a] * rig->body_T_left, 1);
      const auto start = std::chrono::steady_clock::now();
      const auto located =
          map.Localize(query_frame->left, query_frame->features);
      const double localise_ms = std::chrono::duration<double, std::milli>(
                                     std::chrono::steady_clock::now() - start)
                                     .count();
      const Eigen::Isometry3d motion = (*truth)[a].inverse() * (*truth)[b];
      std::cout << std::fixed << std::setprecision(2) << "| " << name << " | "
                << a << "→" << b << " | " << motion.translation().norm()
                << " m, " << std::setprecision(1)
                << Eigen::AngleAxisd(motion.linear()).angle() * 180 / M_PI
                << "° | " << map_frame->features.size() << " / "
                << query_frame->features.size() << " | ";
      if (!located) {
        std::cout << "- | - | - | failed: " << located.error().message
                  << " | | " << frame_ms / 2 << " | " << localise_ms << " |\n";
        continue;
      }
      const Eigen::Isometry3d body =
          located->map_T_camera * rig->body_T_left.inverse();
      const double dt = (body.translation() - (*truth)[b].translation()).norm();
      const double dr =
          Eigen::AngleAxisd(body.linear().transpose() * (*truth)[b].linear())
              .angle() *
          180 / M_PI;
      std::cout << located->matches << " | " << located->inliers << " | "
                << std::setprecision(2) << located->confidence << " | "
                << std::setprecision(1) << 100 * dt << " | "
                << std::setprecision(2) << dr << " | " << std::setprecision(1)
                << frame_ms / 2 << " | " << localise_ms << " |\n";
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!ParseArgs(argc, argv, &args)) {
    std::cerr << kUsage;
    return 2;
  }
  if (args.command == "detect") return Detect(args);
  if (args.command == "evaluate") return Evaluate(args);
  if (args.command == "time") return Time(args);
  if (args.command == "euroc") return Euroc(args);
  std::cerr << kUsage;
  return 2;
}
