// canary-icp-eval: scan registration on a real CARMEN log. Chains
// consecutive-scan matches into a trajectory (laser odometry, no map, no loop
// closure) for each method and scores it with the relation metric against a
// relations file, beside the raw odometry. Methods: Canary's point_to_point
// and point_to_line ICP, and PCL's IterativeClosestPoint (2D estimation) as
// the reference implementation.
//
//   canary-icp-eval LOG.clf [--relations FILE] [--methods a,b,...]
//                   [--max-range M] [--limit N] [--trajectory-dir DIR]
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_2D.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "mapping/evaluation/relation_metric.h"
#include "mapping/scan_matching/icp_2d.h"
#include "mapping/sensor/carmen_log.h"

namespace {

using namespace canary::mapping;  // NOLINT(build/namespaces): a tool.
using Clock = std::chrono::steady_clock;

struct Scan {
  double t_s = 0;  // IPC timestamp: what relation files key on.
  Pose2D laser_odometry;
  std::vector<Point2D> points;
};

struct MethodReport {
  std::string name;
  std::vector<StampedPose> trajectory;
  std::size_t failures = 0;  // Fell back to odometry for that step.
  double total_ms = 0;
  long iterations = 0;
  std::size_t matches = 0;
};

// A relative motion by PCL's ICP with its 2D (x, y, yaw) estimator.
bool PclMatch(const std::vector<Point2D>& reference,
              const std::vector<Point2D>& current, const Pose2D& guess,
              double max_correspondence_m, Pose2D* out, int* iterations) {
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  auto to_cloud = [](const std::vector<Point2D>& pts) {
    Cloud::Ptr c(new Cloud);
    c->reserve(pts.size());
    for (const auto& p : pts)
      c->push_back(pcl::PointXYZ(static_cast<float>(p.x_m),
                                 static_cast<float>(p.y_m), 0.0f));
    return c;
  };
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputSource(to_cloud(current));
  icp.setInputTarget(to_cloud(reference));
  icp.setTransformationEstimation(
      pcl::registration::
          TransformationEstimation2D<pcl::PointXYZ, pcl::PointXYZ>::Ptr(
              new pcl::registration::TransformationEstimation2D<
                  pcl::PointXYZ, pcl::PointXYZ>));
  icp.setMaxCorrespondenceDistance(max_correspondence_m);
  icp.setMaximumIterations(50);
  icp.setTransformationEpsilon(1e-10);
  icp.setEuclideanFitnessEpsilon(1e-10);
  Eigen::Matrix4f init = Eigen::Matrix4f::Identity();
  const float c = static_cast<float>(std::cos(guess.yaw_rad));
  const float s = static_cast<float>(std::sin(guess.yaw_rad));
  init(0, 0) = c;
  init(0, 1) = -s;
  init(1, 0) = s;
  init(1, 1) = c;
  init(0, 3) = static_cast<float>(guess.x_m);
  init(1, 3) = static_cast<float>(guess.y_m);
  Cloud aligned;
  icp.align(aligned, init);
  if (!icp.hasConverged()) return false;
  const Eigen::Matrix4f t = icp.getFinalTransformation();
  *out = {t(0, 3), t(1, 3), std::atan2(t(1, 0), t(0, 0))};
  *iterations = 0;  // PCL does not report it.
  return true;
}

int Usage() {
  std::cerr << "usage: canary-icp-eval LOG.clf [--relations FILE] [--methods "
               "odometry,point_to_point,point_to_line,pcl] [--max-range M] "
               "[--limit N] [--trajectory-dir DIR]\n";
  return 2;
}

void PrintScore(const MethodReport& m, const std::vector<Relation>& relations) {
  std::printf("%-15s steps %6zu  failed %4zu  %7.3f ms/match  %5.1f it",
              m.name.c_str(), m.matches, m.failures,
              m.matches ? m.total_ms / static_cast<double>(m.matches) : 0.0,
              m.matches ? static_cast<double>(m.iterations) /
                              static_cast<double>(m.matches)
                        : 0.0);
  if (!relations.empty()) {
    const RelationScore s = ScoreRelations(m.trajectory, relations);
    std::printf(
        "  | %zu relations (%zu unmatched): trans %.4f +- %.4f m, "
        "rot %.3f +- %.3f deg",
        s.relations, s.unmatched, s.translation_m.mean, s.translation_m.stddev,
        s.rotation_deg.mean, s.rotation_deg.stddev);
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return Usage();
  std::string log_path = argv[1], relations_path, trajectory_dir;
  std::vector<std::string> methods = {"odometry", "point_to_point",
                                      "point_to_line", "pcl"};
  double max_range_m = 30;
  std::size_t limit = 0;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return Usage();
    const std::string v = argv[++i];
    if (a == "--relations") {
      relations_path = v;
    } else if (a == "--methods") {
      methods.clear();
      std::stringstream ss(v);
      for (std::string m; std::getline(ss, m, ',');) methods.push_back(m);
    } else if (a == "--max-range") {
      max_range_m = std::stod(v);
    } else if (a == "--limit") {
      limit = std::stoul(v);
    } else if (a == "--trajectory-dir") {
      trajectory_dir = v;
    } else {
      return Usage();
    }
  }
  std::ifstream in(log_path);
  if (!in) {
    std::cerr << "canary-icp-eval: cannot read " << log_path << "\n";
    return 1;
  }
  std::vector<Scan> scans;
  std::string line;
  std::size_t bad_lines = 0;
  while (std::getline(in, line) && (limit == 0 || scans.size() < limit)) {
    auto record = ParseCarmenLine(line);
    if (!record) {
      bad_lines++;
      continue;
    }
    if (!record->has_value()) continue;
    if (const auto* laser = std::get_if<CarmenLaser>(&**record)) {
      scans.push_back({laser->ipc_timestamp_s, laser->laser_pose,
                       ScanToPoints(laser->scan, max_range_m)});
    }
  }
  std::vector<Relation> relations;
  if (!relations_path.empty()) {
    std::ifstream rin(relations_path);
    std::stringstream text;
    text << rin.rdbuf();
    auto parsed = ParseRelations(text.str());
    if (!parsed) {
      std::cerr << "canary-icp-eval: " << relations_path << ": "
                << parsed.error().message << "\n";
      return 1;
    }
    relations = std::move(*parsed);
  }
  std::cerr << log_path << ": " << scans.size() << " scans (" << bad_lines
            << " bad lines), " << relations.size() << " relations\n";

  for (const std::string& name : methods) {
    MethodReport report;
    report.name = name;
    const auto icp_method = ParseIcpMethod(name);
    if (!icp_method && name != "odometry" && name != "pcl") {
      std::cerr << "unknown method " << name << "\n";
      return Usage();
    }
    IcpOptions options;
    if (icp_method) options.method = *icp_method;
    Pose2D pose = scans.empty() ? Pose2D{} : scans[0].laser_odometry;
    if (!scans.empty()) report.trajectory.push_back({scans[0].t_s, pose});
    for (std::size_t k = 1; k < scans.size(); ++k) {
      if (k % (scans.size() / 10 + 1) == 0)
        std::cerr << "\r" << name << " " << 100 * k / scans.size() << " %"
                  << std::flush;
      const Pose2D odometry_step = Compose(Inverse(scans[k - 1].laser_odometry),
                                           scans[k].laser_odometry);
      Pose2D step = odometry_step;
      if (name != "odometry") {
        const auto start = Clock::now();
        bool ok = false;
        int iterations = 0;
        if (icp_method) {
          const IcpReference reference(scans[k - 1].points, options);
          auto r =
              MatchScans(reference, scans[k].points, odometry_step, options);
          if (r) {
            step = r->reference_from_current;
            iterations = r->iterations;
            ok = true;
          }
        } else {
          ok = PclMatch(scans[k - 1].points, scans[k].points, odometry_step,
                        options.max_correspondence_m, &step, &iterations);
        }
        report.total_ms +=
            std::chrono::duration<double, std::milli>(Clock::now() - start)
                .count();
        report.iterations += iterations;
        if (!ok) {
          report.failures++;
          step = odometry_step;
        }
      }
      report.matches++;
      pose = Compose(pose, step);
      report.trajectory.push_back({scans[k].t_s, pose});
    }
    std::cerr << "\r";
    PrintScore(report, relations);
    if (!trajectory_dir.empty()) {
      std::ofstream out(trajectory_dir + "/" + name + ".traj.txt");
      out.precision(10);
      for (const auto& p : report.trajectory)
        out << p.t_s << " " << p.pose.x_m << " " << p.pose.y_m << " "
            << p.pose.yaw_rad << "\n";
    }
  }
  return 0;
}
