// canary-slam: the station's SLAM (mapping/slam/rbpf_slam.h) run offline on
// a CARMEN log. Writes to --out DIR:
//   map.pgm, map.yaml  the best particle's map in the ROS map_server format
//   map.png            the same map, to look at
//   trajectory.txt     "timestamp x y theta" per scan (map frame)
//   summary.json       scans, wall time, real-time factor, peak memory, and
//                      the relation errors when --relations or
//                      --ground-truth is given
// A malformed line stops the run with its line number (exit 1).
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "mapping/evaluation/relation_metric.h"
#include "mapping/grid/map_export.h"
#include "mapping/sensor/carmen_log.h"
#include "mapping/slam/loop_closer.h"
#include "mapping/slam/rbpf_slam.h"

namespace {

namespace fs = std::filesystem;
using namespace canary::mapping;  // NOLINT(build/namespaces): a tool.
using canary::MakeError;
using canary::Result;
using Json = nlohmann::json;

constexpr const char* kUsage =
    "usage: canary-slam LOG.clf --out DIR [--particles N] [--seed S]\n"
    "                   [--resolution M] [--max-range M] [--relations FILE]\n"
    "                   [--ground-truth FILE] [--log-duration S]\n"
    "                   [--linear-update M] [--angular-update RAD] [--no-icp]\n"
    "                   [--clear-grazing] [--motion-noise A1,A2,A3,A4]\n"
    "                   [--climb-prior SIGMA_M,SIGMA_RAD]\n"
    "                   [--icp-turn-gate RAD] [--icp-shift-gate M]\n"
    "                   [--observation-gain G] [--no-rechain] [--no-split]\n"
    "                   [--sample-around-mode] [--loop-closer] [--quiet]\n"
    "  --no-icp             odometry alone as the motion between processed\n"
    "                       scans (default: scan-to-scan ICP, odometry along\n"
    "                       a corridor; see --no-rechain for the rest)\n"
    "  --clear-grazing      rays that graze a wall clear free space to their\n"
    "                       end (default: not beside the wall; comparison)\n"
    "  --icp-turn-gate RAD  an ICP step turning more than RAD + 20 % of\n"
    "                       odometry's turn away from it is disputed\n"
    "                       (default 0.1; 0 = trust every ICP step)\n"
    "  --icp-shift-gate M   the same for its shift: M + 20 % of odometry's\n"
    "                       distance (default 0.1; 0 = no gate)\n"
    "  --no-rechain         a step whose ICP fails or fails a gate takes\n"
    "                       odometry (default: registered again scan by\n"
    "                       scan through the skipped scans)\n"
    "  --no-split           where that chain fails the gate too, follow it\n"
    "                       with every particle (default: half of them,\n"
    "                       the other half follow odometry)\n"
    "  --sample-around-mode draw each particle's pose from the Gaussian\n"
    "                       fitted at its scan match's mode (default: the\n"
    "                       mode itself, as GMapping's code does)\n"
    "  --loop-closer        a pose graph over the filter's scans closes the\n"
    "                       loops its particles could not reach, and the map\n"
    "                       is drawn from the graph's poses (default: the\n"
    "                       best particle; the graph still closes false\n"
    "                       loops on long featureless straights)\n"
    "  --observation-gain G scan log likelihoods are divided by G x particles\n"
    "                       before weighting (default 3, GMapping's)\n"
    "  --climb-prior M,RAD  the scan matcher's pull back to the motion\n"
    "                       model's sample, as standard deviations (0 = none)\n"
    "  --relations FILE     score with Kuemmerle et al. 2009 relations\n"
    "                       (t1 t2 x y z roll pitch yaw; IPC timestamps);\n"
    "                       repeat it to score several files apart\n"
    "  --ground-truth FILE  score against a trajectory (t x y theta per line)\n"
    "                       through relations between its consecutive poses\n"
    "                       (NAME:k1) and poses 10 apart (NAME:k10)\n"
    "  --log-duration S     the log's real duration, when its timestamps are\n"
    "                       not times (the x1smsm logs carry scan indices)\n";

struct Args {
  std::string log, out;
  // Each file is scored on its own (local and loop-closure pairs apart).
  std::vector<std::string> relations, ground_truths;
  RbpfOptions slam;
  double log_duration_s = 0;
  bool quiet = false;
  bool loop_closer = false;
};

bool ParseArgs(int argc, char** argv, Args* a, std::string* why) {
  if (argc < 2) return false;
  a->log = argv[1];
  for (int i = 2; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--quiet") {
      a->quiet = true;
      continue;
    }
    if (k == "--no-icp") {
      a->slam.icp_odometry = false;
      continue;
    }
    if (k == "--no-rechain") {
      a->slam.icp_rechain_disputed = false;
      continue;
    }
    if (k == "--no-split") {
      a->slam.icp_dispute_split = false;
      continue;
    }
    if (k == "--loop-closer") {
      a->loop_closer = true;
      continue;
    }
    if (k == "--sample-around-mode") {
      a->slam.sample_around_mode = true;
      continue;
    }
    if (k == "--clear-grazing") {
      a->slam.grid.keep_grazing_walls = false;
      continue;
    }
    if (i + 1 >= argc) {
      *why = k + " needs a value";
      return false;
    }
    const std::string v = argv[++i];
    char* end = nullptr;
    const double num = std::strtod(v.c_str(), &end);
    const bool is_num = !v.empty() && *end == '\0' && std::isfinite(num);
    if (k == "--out") {
      a->out = v;
    } else if (k == "--relations") {
      a->relations.push_back(v);
    } else if (k == "--ground-truth") {
      a->ground_truths.push_back(v);
    } else if (k == "--motion-noise") {
      // alpha1,alpha2,alpha3,alpha4 (Thrun's odometry motion model).
      double al[4];
      char sep[3];
      if (std::sscanf(v.c_str(), "%lf%c%lf%c%lf%c%lf", &al[0], &sep[0], &al[1],
                      &sep[1], &al[2], &sep[2], &al[3]) != 7 ||
          !(al[0] >= 0 && al[1] >= 0 && al[2] >= 0 && al[3] >= 0)) {
        *why = "--motion-noise wants four alphas >= 0: a1,a2,a3,a4";
        return false;
      }
      a->slam.motion = {al[0], al[1], al[2], al[3]};
    } else if (k == "--icp-turn-gate" && is_num && num >= 0) {
      a->slam.icp_max_turn_disagreement_rad = num;
    } else if (k == "--observation-gain" && is_num && num > 0) {
      a->slam.observation_gain = num;
    } else if (k == "--icp-shift-gate" && is_num && num >= 0) {
      a->slam.icp_max_shift_disagreement_m = num;
    } else if (k == "--climb-prior") {
      // sigma_m,sigma_rad of the matcher's pull to the motion sample.
      double sm = 0, sr = 0;
      char sep = 0;
      if (std::sscanf(v.c_str(), "%lf%c%lf", &sm, &sep, &sr) != 3 ||
          !(sm >= 0 && sr >= 0)) {
        *why = "--climb-prior wants two sigmas >= 0: metres,radians";
        return false;
      }
      a->slam.climb.prior_sigma_m = sm;
      a->slam.climb.prior_sigma_rad = sr;
    } else if (k == "--linear-update" && is_num && num >= 0) {
      a->slam.linear_update_m = num;
    } else if (k == "--angular-update" && is_num && num >= 0) {
      a->slam.angular_update_rad = num;
    } else if (k == "--particles" && is_num && num >= 1 && num <= 1000) {
      a->slam.particles = static_cast<int>(num);
    } else if (k == "--seed" && is_num && num >= 0) {
      a->slam.seed = static_cast<uint64_t>(num);
    } else if (k == "--resolution" && is_num && num >= 0.01 && num <= 1) {
      a->slam.grid.resolution_m = num;
    } else if (k == "--max-range" && is_num && num > 0) {
      a->slam.max_range_m = num;
    } else if (k == "--log-duration" && is_num && num > 0) {
      a->log_duration_s = num;
    } else {
      *why = "bad option or value: " + k + " " + v;
      return false;
    }
  }
  if (a->out.empty()) *why = "--out DIR is required";
  return why->empty();
}

Result<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError("io", "cannot read " + path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Relations between the poses of a ground-truth trajectory 'k' apart.
Result<std::vector<Relation>> GroundTruthRelations(const std::string& text,
                                                   std::size_t k) {
  std::vector<StampedPose> truth;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    StampedPose p;
    if (!(f >> p.t_s >> p.pose.x_m >> p.pose.y_m >> p.pose.yaw_rad))
      return MakeError("bad_ground_truth", "line " + std::to_string(line_no) +
                                               ": want 't x y theta'");
    truth.push_back(p);
  }
  std::vector<Relation> out;
  for (std::size_t i = 0; i + k < truth.size(); ++i) {
    out.push_back({truth[i].t_s, truth[i + k].t_s,
                   Compose(Inverse(truth[i].pose), truth[i + k].pose)});
  }
  return out;
}

Json ScoreJson(const RelationScore& s) {
  auto stats = [](const ErrorStats& e) {
    return Json{{"mean", e.mean}, {"std", e.stddev}, {"max", e.max}};
  };
  return {{"relations", s.relations},
          {"unmatched", s.unmatched},
          {"translation_m", stats(s.translation_m)},
          {"rotation_deg", stats(s.rotation_deg)},
          {"translation_sq_m2", stats(s.translation_sq_m2)},
          {"rotation_sq_deg2", stats(s.rotation_sq_deg2)}};
}

// One pose per scan: the best particle's pose at each processed scan, and
// between processed scans that pose moved on by the odometry since (what the
// filter itself assumes there). 'odometry' holds every scan given to the
// filter, in order; the processed ones are a subsequence of it.
std::vector<StampedPose> PerScanTrajectory(
    const std::vector<StampedPose>& processed,
    const std::vector<StampedPose>& odometry) {
  std::vector<StampedPose> out;
  out.reserve(odometry.size());
  std::size_t j = 0;
  Pose2D anchor_map, anchor_odometry;
  bool anchored = false;
  for (const StampedPose& o : odometry) {
    if (j < processed.size() && processed[j].t_s == o.t_s) {
      anchor_map = processed[j].pose;
      anchor_odometry = o.pose;
      anchored = true;
      ++j;
    }
    if (!anchored) continue;
    out.push_back({o.t_s, Compose(anchor_map,
                                  Compose(Inverse(anchor_odometry), o.pose))});
  }
  return out;
}

double PeakRssMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB on Linux.
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  std::string why;
  if (!ParseArgs(argc, argv, &args, &why)) {
    std::cerr << (why.empty() ? "" : "canary-slam: " + why + "\n") << kUsage;
    return 2;
  }
  std::ifstream in(args.log, std::ios::binary);
  if (!in) {
    std::cerr << "canary-slam: cannot read " << args.log << "\n";
    return 1;
  }
  std::error_code ec;
  fs::create_directories(args.out, ec);
  if (ec) {
    std::cerr << "canary-slam: cannot create " << args.out << ": "
              << ec.message() << "\n";
    return 1;
  }
  // Named relation sets, scored apart: the file name, and for a
  // ground-truth trajectory its name with ":k1" and ":k10".
  std::vector<std::pair<std::string, std::vector<Relation>>> relation_sets;
  std::vector<std::pair<std::string, bool>> sources;
  for (const auto& p : args.relations) sources.push_back({p, false});
  for (const auto& p : args.ground_truths) sources.push_back({p, true});
  for (const auto& [path, ground_truth] : sources) {
    auto text = ReadFile(path);
    if (!text) {
      std::cerr << "canary-slam: " << text.error().message << "\n";
      return 1;
    }
    const std::string name = fs::path(path).filename().string();
    // A trajectory gives two sets: neighbouring poses, and poses 10 apart.
    for (std::size_t k : ground_truth ? std::vector<std::size_t>{1, 10}
                                      : std::vector<std::size_t>{0}) {
      auto parsed =
          ground_truth ? GroundTruthRelations(*text, k) : ParseRelations(*text);
      if (!parsed) {
        std::cerr << "canary-slam: " << path << ": " << parsed.error().message
                  << "\n";
        return 1;
      }
      relation_sets.push_back(
          {ground_truth ? name + ":k" + std::to_string(k) : name,
           std::move(*parsed)});
    }
  }
  const auto file_bytes = fs::file_size(args.log, ec);

  RbpfSlam slam(args.slam);
  LoopCloserOptions closer_options;
  closer_options.grid = args.slam.grid;
  closer_options.max_range_m = args.slam.max_range_m;
  std::optional<LoopCloser> closer;
  if (args.loop_closer) closer.emplace(closer_options);
  double closer_s = 0;  // Wall time in the loop closer.
  const auto start = std::chrono::steady_clock::now();
  std::string line;
  std::size_t line_no = 0, lasers = 0;
  double first_t = NAN, last_t = NAN;
  bool index_stamps = true;
  std::uint64_t bytes_read = 0;
  int shown_pct = -1;
  std::vector<StampedPose> scan_odometry;  // Of every scan the filter took.
  while (std::getline(in, line)) {
    ++line_no;
    bytes_read += line.size() + 1;
    auto record = ParseCarmenLine(line);
    if (!record) {
      std::cerr << "\ncanary-slam: " << args.log << ":" << line_no << ": "
                << record.error().message << "\n";
      return 1;
    }
    if (!record->has_value()) continue;
    const auto* laser = std::get_if<CarmenLaser>(&**record);
    if (laser == nullptr) continue;
    // The rebuilt Radish logs carry the scan index where a time should be.
    if (laser->logger_timestamp_s != static_cast<double>(lasers))
      index_stamps = false;
    lasers++;
    if (std::isnan(first_t)) first_t = laser->logger_timestamp_s;
    last_t = laser->logger_timestamp_s;
    auto pose =
        slam.AddScan(laser->scan, laser->laser_pose, laser->ipc_timestamp_s);
    if (pose)
      scan_odometry.push_back({laser->ipc_timestamp_s, laser->laser_pose});
    if (pose && closer &&
        slam.BestTrajectory().size() == closer->stats().nodes + 1) {
      const auto t0 = std::chrono::steady_clock::now();
      const canary::Status added =
          closer->AddNode(laser->scan, slam.BestTrajectory());
      closer_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
              .count();
      if (!added) {
        std::cerr << "\ncanary-slam: loop closer: " << added.error().message
                  << "\n";
        return 1;
      }
    }
    if (!pose && pose.error().code == "bad_input" &&
        pose.error().message.find("too few returns") == std::string::npos) {
      std::cerr << "\ncanary-slam: " << args.log << ":" << line_no << ": "
                << pose.error().message << "\n";
      return 1;
    }
    const int pct =
        file_bytes > 0 ? static_cast<int>(100 * bytes_read / file_bytes) : 0;
    if (!args.quiet && pct != shown_pct) {
      shown_pct = pct;
      const double s = std::chrono::duration<double>(
                           std::chrono::steady_clock::now() - start)
                           .count();
      std::fprintf(stderr, "\r[%-50s] %3d %%  %zu scans  %.0f s",
                   std::string(static_cast<std::size_t>(pct / 2), '#').c_str(),
                   pct, lasers, s);
    }
  }
  if (!args.quiet) std::fprintf(stderr, "\n");
  if (lasers == 0) {
    std::cerr << "canary-slam: " << args.log
              << ": no laser lines (FLASER or ROBOTLASER1)\n";
    return 1;
  }
  // Unknown (0) when the stamps are indices and no duration was given.
  const double log_s = args.log_duration_s > 0 ? args.log_duration_s
                       : index_stamps          ? 0
                                               : last_t - first_t;
  if (log_s == 0)
    std::cerr << "canary-slam: the log's timestamps are scan indices; give "
                 "--log-duration for a real-time factor\n";

  if (closer) {
    const auto t0 = std::chrono::steady_clock::now();
    if (const canary::Status done = closer->Finish(slam.BestTrajectory());
        !done) {
      std::cerr << "canary-slam: loop closer: " << done.error().message << "\n";
      return 1;
    }
    closer_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();

  // Outputs.
  const fs::path out(args.out);
  const std::vector<StampedPose> trajectory = PerScanTrajectory(
      closer ? closer->Trajectory() : slam.BestTrajectory(), scan_odometry);
  {
    std::ofstream traj(out / "trajectory.txt");
    traj.precision(17);
    for (const auto& p : trajectory)
      traj << p.t_s << " " << p.pose.x_m << " " << p.pose.y_m << " "
           << p.pose.yaw_rad << "\n";
  }
  const OccupancyGrid map = closer ? closer->RenderMap() : slam.BestMap();
  if (auto image = RenderMapServerImage(map)) {
    std::ofstream pgm(out / "map.pgm", std::ios::binary);
    WritePgm(*image, pgm);
    std::ofstream yaml(out / "map.yaml");
    WriteMapServerYaml(*image, "map.pgm", yaml);
    cv::imwrite(
        (out / "map.png").string(),
        cv::Mat(image->height, image->width, CV_8UC1, image->pixels.data()));
  } else {
    std::cerr << "canary-slam: no map written: " << image.error().message
              << "\n";
  }
  const RbpfStats& st = slam.stats();
  Json summary = {
      {"log", args.log},
      {"laser_scans", lasers},
      {"processed_scans", st.processed},
      {"particles", args.slam.particles},
      {"seed", args.slam.seed},
      {"resamplings", st.resamplings},
      {"icp_failures", st.icp_failures},
      {"icp_refused", st.icp_refused},
      {"icp_rechained", st.icp_rechained},
      {"icp_split", st.icp_split},
      {"icp_degenerate", st.icp_degenerate},
      {"wall_time_s", wall_s},
      {"log_duration_s", log_s > 0 ? Json(log_s) : Json(nullptr)},
      {"real_time_factor",
       wall_s > 0 && log_s > 0 ? Json(log_s / wall_s) : Json(nullptr)},
      {"peak_rss_mb", PeakRssMb()},
      {"unique_map_tiles", slam.UniqueTiles()},
  };
  if (closer) {
    const LoopCloserStats& lc = closer->stats();
    summary["loop_closer"] = {
        {"wall_time_s", closer_s},
        {"submaps", lc.submaps},
        {"searches", lc.searches},
        {"tracking_searches", lc.tracking_searches},
        {"matches", lc.matches},
        {"ambiguous", lc.ambiguous},
        {"on_window_edge", lc.on_window_edge},
        {"refused_by_icp", lc.refused},
        {"unverified", lc.unverified},
        {"contradicting", lc.contradicting},
        {"loop_edges", lc.closures},
        {"dropped", lc.dropped},
        {"optimisations", lc.optimisations},
        {"largest_correction_m", lc.largest_correction_m},
    };
  } else {
    summary["loop_closer"] = nullptr;
  }
  for (const auto& [name, relations] : relation_sets)
    summary["relations"][name] =
        ScoreJson(ScoreRelations(trajectory, relations));
  std::ofstream(out / "summary.json") << summary.dump(2) << "\n";
  std::cout << summary.dump(2) << "\n";
  return 0;
}
