#include "mapping/slam/loop_closer.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <utility>

namespace canary::mapping {
namespace {

double Distance(const Pose2D& a, const Pose2D& b) {
  return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
}

}  // namespace

LoopCloser::LoopCloser(const LoopCloserOptions& options) : options_(options) {
  options_.grid.max_insert_range_m =
      std::min(options_.grid.max_insert_range_m, options_.max_range_m);
  options_.nodes_per_submap = std::max(options_.nodes_per_submap, 2);
  options_.search_every_nodes = std::max(options_.search_every_nodes, 1);
  options_.cached_matchers = std::max<std::size_t>(options_.cached_matchers, 1);
}

PoseGraphEdge LoopCloser::LocalEdge(
    std::size_t to, const std::vector<StampedPose>& front_end) const {
  PoseGraphEdge e;
  e.from = to - 1;
  e.to = to;
  e.to_in_from = Compose(Inverse(front_end[to - 1].pose), front_end[to].pose);
  const double d = std::hypot(e.to_in_from.x_m, e.to_in_from.y_m);
  const double sm = options_.local_sigma_m + options_.local_sigma_m_per_m * d;
  const double sr =
      options_.local_sigma_rad + options_.local_sigma_rad_per_m * d +
      options_.local_sigma_rad_per_rad * std::abs(e.to_in_from.yaw_rad);
  Eigen::Matrix3d cov = Eigen::Vector3d(sm * sm, sm * sm, sr * sr).asDiagonal();
  // (AddNode asks for the new node's edge before adding it.)
  if (to < nodes_.size() && nodes_[to].weak_direction) {
    const Point2D& w = *nodes_[to].weak_direction;
    const double along = options_.local_degenerate_sigma_m_per_m * d;
    const Eigen::Vector3d u(w.x_m, w.y_m, 0);
    cov += along * along * u * u.transpose();
  }
  e.information = cov.inverse();
  return e;
}

Status LoopCloser::AddNode(const LaserScan& scan,
                           const std::vector<StampedPose>& front_end,
                           const std::function<bool()>& cancel) {
  if (front_end.size() != nodes_.size() + 1)
    return MakeError("bad_input",
                     "the front end's trajectory does not have one pose per "
                     "node and one for the new scan");
  const StampedPose& now = front_end.back();
  if (!IsFinite(now.pose))
    return MakeError("bad_input", "the new node's pose is not finite");
  Node node;
  node.t_s = now.t_s;
  node.scan = scan;
  node.points = ScanToPoints(scan, options_.max_range_m);
  if (nodes_.empty()) {
    node.pose = now.pose;
  } else {
    const PoseGraphEdge local = LocalEdge(nodes_.size(), front_end);
    node.pose = Compose(nodes_.back().pose, local.to_in_from);
    node.travelled_m = nodes_.back().travelled_m +
                       std::hypot(local.to_in_from.x_m, local.to_in_from.y_m);
    // Whether the step is along a corridor (LocalEdge): ICP of this scan
    // onto the previous one from the filter's step.
    const IcpReference previous(nodes_.back().points, options_.icp);
    const Result<IcpResult> step =
        MatchScans(previous, node.points, local.to_in_from, options_.icp);
    if (step && step->degenerate) node.weak_direction = step->weak_direction;
  }
  nodes_.push_back(std::move(node));
  stats_.nodes = nodes_.size();
  const std::size_t i = nodes_.size() - 1;
  const auto per = static_cast<std::size_t>(options_.nodes_per_submap);
  if ((i + 1) % per == 0) BuildSubmap(i + 1 - per, i);

  if (i % static_cast<std::size_t>(options_.search_every_nodes) != 0)
    return OkStatus();
  const Result<bool> closed = Search(i, cancel);
  if (!closed) return Unexpected{closed.error()};
  if (correction_pending_ ||
      edges_since_optimisation_ >=
          static_cast<std::size_t>(options_.optimise_every_edges))
    return Optimise(front_end);
  return OkStatus();
}

Status LoopCloser::Finish(const std::vector<StampedPose>& front_end) {
  if (front_end.size() != nodes_.size())
    return MakeError("bad_input",
                     "the front end's trajectory does not have one pose per "
                     "node");
  if (loops_.empty()) {
    // Nothing to bend: the filter's final trajectory is the answer (its
    // best particle may have changed since the nodes were added).
    for (std::size_t k = 0; k < nodes_.size(); ++k)
      nodes_[k].pose = front_end[k].pose;
    return OkStatus();
  }
  return Optimise(front_end);  // Also takes the edges not optimised yet.
}

void LoopCloser::BuildSubmap(std::size_t first, std::size_t last) {
  Submap s{first, last, OccupancyGrid(options_.grid), {}};
  const Pose2D anchor_inverse = Inverse(nodes_[first].pose);
  std::vector<Point2D> points;
  for (std::size_t k = first; k <= last; ++k) {
    const Pose2D in_anchor = Compose(anchor_inverse, nodes_[k].pose);
    s.grid.InsertScan(in_anchor, nodes_[k].scan);
    const std::vector<Point2D> p = TransformPoints(in_anchor, nodes_[k].points);
    points.insert(points.end(), p.begin(), p.end());
  }
  // The scans overlap almost entirely; a few of each keep ICP's k-d tree
  // small without losing walls.
  s.points = ThinPoints(points, (last - first + 1) / 4);
  submaps_.push_back(std::move(s));
  stats_.submaps = submaps_.size();
}

const LoopCloser::Matcher& LoopCloser::MatcherFor(std::size_t submap) {
  for (auto it = matchers_.begin(); it != matchers_.end(); ++it) {
    if (it->submap != submap) continue;
    matchers_.splice(matchers_.begin(), matchers_, it);
    return matchers_.front();
  }
  const Submap& s = submaps_[submap];
  Matcher m;
  m.submap = submap;
  m.correlative = std::make_shared<const CorrelativeMatcher2D>(
      s.grid, options_.matcher.depth);
  m.icp = std::make_shared<const IcpReference>(s.points, options_.icp);
  matchers_.push_front(std::move(m));
  if (matchers_.size() > options_.cached_matchers) matchers_.pop_back();
  return matchers_.front();
}

Result<bool> LoopCloser::Search(std::size_t i,
                                const std::function<bool()>& cancel) {
  const Node& node = nodes_[i];
  if (node.points.size() < 10) return false;
  // Candidates: old submaps with a node near this one's estimate.
  std::vector<std::pair<double, std::size_t>> near;
  for (std::size_t s = 0; s < submaps_.size(); ++s) {
    const Submap& submap = submaps_[s];
    if (node.travelled_m - nodes_[submap.last].travelled_m <
        options_.min_travel_gap_m)
      continue;
    double closest = INFINITY;
    for (std::size_t k = submap.first; k <= submap.last; ++k)
      closest = std::min(closest, Distance(nodes_[k].pose, node.pose));
    if (closest <= options_.matcher.linear_window_m)
      near.push_back({closest, s});
  }
  std::sort(near.begin(), near.end());
  if (near.size() > static_cast<std::size_t>(options_.max_submaps_per_search))
    near.resize(static_cast<std::size_t>(options_.max_submaps_per_search));

  // Where loop edges already hold the graph, only a match that agrees with
  // it is taken (Accept): the small window is all the search needs.
  const bool held = HeldNear(i);
  CorrelativeMatcherOptions window = options_.matcher;
  if (held) {
    window.linear_window_m = options_.tracking_window_m;
    window.angular_window_rad = options_.tracking_window_rad;
  }
  bool added = false;
  for (const auto& [distance_m, s] : near) {
    if (cancel && cancel()) return MakeError("cancelled", "cancelled");
    const Submap& submap = submaps_[s];
    const Pose2D guess = Compose(Inverse(nodes_[submap.first].pose), node.pose);
    const Matcher& matcher = MatcherFor(s);
    stats_.searches++;
    if (held) stats_.tracking_searches++;
    const std::optional<CorrelativeMatch> match =
        matcher.correlative->Match(node.points, guess, window, cancel);
    if (!match) continue;
    stats_.matches++;
    if (match->runner_up_in_map) {
      stats_.ambiguous++;
      continue;
    }
    if (match->on_window_edge) {
      stats_.on_window_edge++;
      continue;
    }
    const Result<IcpResult> refined = MatchScans(
        *matcher.icp, node.points, match->pose_in_map, options_.icp, cancel);
    if (!refined || refined->inlier_fraction < options_.min_icp_inliers ||
        Distance(refined->reference_from_current, match->pose_in_map) >
            options_.max_refinement_m ||
        std::abs(NormalizeAngle(refined->reference_from_current.yaw_rad -
                                match->pose_in_map.yaw_rad)) >
            options_.max_refinement_rad) {
      stats_.refused++;
      continue;
    }
    // ICP's covariance, with a floor: it knows which directions the scan
    // pins down, not how far to trust the submap the scan was matched to.
    Eigen::Matrix3d cov = refined->covariance;
    if (refined->degenerate) {
      // Along a corridor the scan fits anywhere: the edge says nothing
      // there, however small ICP's covariance came out.
      const Eigen::Vector3d w(refined->weak_direction.x_m,
                              refined->weak_direction.y_m, 0);
      cov += options_.degenerate_sigma_m * options_.degenerate_sigma_m * w *
             w.transpose();
    }
    cov(0, 0) += options_.loop_min_sigma_m * options_.loop_min_sigma_m;
    cov(1, 1) += options_.loop_min_sigma_m * options_.loop_min_sigma_m;
    cov(2, 2) += options_.loop_min_sigma_rad * options_.loop_min_sigma_rad;
    if (!cov.allFinite()) continue;
    PoseGraphEdge e;
    e.from = submap.first;
    e.to = i;
    e.to_in_from = refined->reference_from_current;
    e.information = cov.inverse();
    e.information = 0.5 * (e.information + e.information.transpose());
    if (!e.information.allFinite()) continue;
    if (Accept(e)) added = true;
  }
  return added;
}

bool LoopCloser::HeldNear(std::size_t node) const {
  const auto near = static_cast<std::size_t>(options_.verify_within_nodes);
  return std::any_of(loops_.begin(), loops_.end(), [&](const PoseGraphEdge& l) {
    return (l.to > node ? l.to - node : node - l.to) <= near;
  });
}

bool LoopCloser::Accept(const PoseGraphEdge& e) {
  // Where the match puts node e.to in the graph's frame.
  const Pose2D implied = Compose(nodes_[e.from].pose, e.to_in_from);
  auto agree = [this](const Pose2D& a, const Pose2D& b) {
    return Distance(a, b) <= options_.agreement_m &&
           std::abs(NormalizeAngle(a.yaw_rad - b.yaw_rad)) <=
               options_.agreement_rad;
  };
  // Pending matches of nodes too long ago to vouch for this one expire.
  std::erase_if(pending_, [&](const Pending& p) {
    return e.to - p.edge.to >
           static_cast<std::size_t>(options_.verify_within_nodes);
  });
  // A match the graph already agrees with needs no witness.
  bool accepted = agree(implied, nodes_[e.to].pose);
  // One that disagrees where loop edges already hold the graph is a scan
  // fitting a second place (a corridor's next door, a pillar's twin).
  if (!accepted && HeldNear(e.to)) {
    stats_.contradicting++;
    return false;
  }
  // Otherwise it must agree with an earlier match of a recent node, carried
  // to this node by the motion between them.
  for (auto it = pending_.begin(); it != pending_.end();) {
    const Pose2D carried =
        Compose(it->implied,
                Compose(Inverse(nodes_[it->edge.to].pose), nodes_[e.to].pose));
    // A witness is another scan: the same scan in two submaps is one.
    if (it->edge.to != e.to && agree(carried, implied)) {
      edges_since_optimisation_ += 1;
      loops_.push_back(it->edge);
      it = pending_.erase(it);
      accepted = true;
    } else {
      ++it;
    }
  }
  if (accepted) {
    // One that moves its node waits for no other; the graph is bent now.
    if (!agree(implied, nodes_[e.to].pose)) correction_pending_ = true;
    edges_since_optimisation_ += 1;
    loops_.push_back(e);
  } else {
    pending_.push_back({e, implied});
    stats_.unverified++;
  }
  stats_.closures = loops_.size();
  return accepted;
}

Status LoopCloser::Optimise(const std::vector<StampedPose>& front_end) {
  correction_pending_ = false;
  edges_since_optimisation_ = 0;
  std::vector<PoseGraphEdge> edges;
  edges.reserve(nodes_.size() + loops_.size());
  for (std::size_t k = 1; k < nodes_.size(); ++k)
    edges.push_back(LocalEdge(k, front_end));
  const std::size_t local_edges = edges.size();
  edges.insert(edges.end(), loops_.begin(), loops_.end());
  // From the current estimates, which hold the earlier closures, or from
  // the filter's trajectory where that fits all edges better (its best
  // particle closed a loop itself since).
  std::vector<Pose2D> poses(nodes_.size()), filter(nodes_.size());
  for (std::size_t k = 0; k < nodes_.size(); ++k) {
    poses[k] = nodes_[k].pose;
    filter[k] = front_end[k].pose;
  }
  double cost_now = 0, cost_filter = 0;
  for (const PoseGraphEdge& e : edges) {
    cost_now += EdgeSquaredError(e, poses);
    cost_filter += EdgeSquaredError(e, filter);
  }
  if (cost_filter < cost_now) poses = std::move(filter);
  const std::vector<Pose2D> start = poses;
  for (int round = 0; round < 2; ++round) {
    if (round > 0) {
      // Without the false edges, from where the graph was before they
      // bent it.
      edges.resize(local_edges);
      edges.insert(edges.end(), loops_.begin(), loops_.end());
      poses = start;
    }
    const Result<PoseGraphSummary> summary =
        OptimizePoseGraph(edges, options_.graph, &poses);
    if (!summary) return Unexpected{summary.error()};
    stats_.optimisations++;
    stats_.last_cost = summary->final_cost;
    // Loop edges the optimum still disagrees with were false.
    const std::size_t before = loops_.size();
    std::erase_if(loops_, [&](const PoseGraphEdge& e) {
      return EdgeSquaredError(e, poses) >
             options_.max_loop_error * options_.max_loop_error;
    });
    stats_.dropped += before - loops_.size();
    stats_.closures = loops_.size();
    if (loops_.size() == before) break;
  }
  double largest = 0;
  for (std::size_t k = 0; k < nodes_.size(); ++k) {
    largest = std::max(largest, Distance(poses[k], nodes_[k].pose));
    nodes_[k].pose = poses[k];
  }
  stats_.largest_correction_m = std::max(stats_.largest_correction_m, largest);
  return OkStatus();
}

std::vector<StampedPose> LoopCloser::Trajectory() const {
  std::vector<StampedPose> out;
  out.reserve(nodes_.size());
  for (const Node& n : nodes_) out.push_back({n.t_s, n.pose});
  return out;
}

OccupancyGrid LoopCloser::RenderMap() const {
  OccupancyGrid map(options_.grid);
  for (const Node& n : nodes_) map.InsertScan(n.pose, n.scan);
  return map;
}

}  // namespace canary::mapping
