// Loop closure behind the particle filter: a pose graph over the filter's
// processed scans (the approach of Cartographer, Hess et al. 2016, on top
// of an RBPF's local accuracy). The filter closes the loops its particles
// reach; over loops of hundreds of metres (MIT Killian) the heading that
// would close them may have died out, and the old corridor is drawn a
// second time beside itself. Here:
//  - every node is one processed scan; consecutive nodes are joined by the
//    filter's own motion between them (the best particle's trajectory, read
//    again at each optimisation, so the filter's own closures are kept);
//  - every nodes_per_submap consecutive nodes form a submap (an occupancy
//    grid in the frame of its first node, its anchor);
//  - nodes are searched for in submaps the robot left long ago and is near
//    again, by the branch-and-bound correlative matcher over metres and
//    tens of degrees (refused where a place a metre away fits nearly as
//    well, along a bare corridor, or where the best pose is on the
//    window's edge), then refined by ICP against the submap's points;
//  - a match becomes an edge from the submap's anchor to the node, with the
//    ICP covariance as its uncertainty (a corridor constrains little along
//    itself), once verified: it agrees with the graph as it is, or with the
//    match of another recent node; then the graph is optimised, and edges
//    the optimum still disagrees with are dropped.
// The graph's poses are what the map is drawn from. Pure computation: the
// caller decides when (which thread) and passes a cancel callback.
//
// Frames: scans in the robot (= laser) frame; poses in the filter's map
// frame, which the graph keeps at its first node.
#ifndef CANARY_MAPPING_SLAM_LOOP_CLOSER_H_
#define CANARY_MAPPING_SLAM_LOOP_CLOSER_H_

#include <cstddef>
#include <functional>
#include <list>
#include <memory>
#include <optional>
#include <vector>

#include "common/result.h"
#include "mapping/evaluation/relation_metric.h"
#include "mapping/grid/occupancy_grid.h"
#include "mapping/scan_matching/correlative_matcher_2d.h"
#include "mapping/scan_matching/icp_2d.h"
#include "mapping/sensor/laser_scan.h"
#include "mapping/sensor/pose_2d.h"
#include "mapping/slam/pose_graph_2d.h"

namespace canary::mapping {

struct LoopCloserOptions {
  // Consecutive nodes per submap (10 m at the filter's 0.5 m steps).
  int nodes_per_submap = 20;
  OccupancyGridOptions grid;  // Of the submaps and of the rendered map.
  double max_range_m = 20.0;  // Beams beyond are not used.
  // A node is searched for in a submap the robot has since travelled at
  // least min_travel_gap_m from (nearer ones are the filter's business),
  // when one of the submap's nodes lies within the matcher's linear window
  // of the node's estimate.
  double min_travel_gap_m = 30.0;
  // Every search_every_nodes-th node is searched for, in at most
  // max_submaps_per_search submaps (the nearest).
  int search_every_nodes = 3;
  int max_submaps_per_search = 3;
  // Cartographer's constraint builder searches 7 m and 30 degrees with a
  // minimum score of 0.55 (its scores are probabilities, as ours). A match
  // is refused as ambiguous when a pose a metre or more away scores within
  // 10 % of it: along a featureless corridor every place fits, and two
  // scans of one corridor fit the same wrong place as readily as one.
  CorrelativeMatcherOptions matcher = [] {
    CorrelativeMatcherOptions o;
    o.linear_window_m = 7.0;
    o.angular_window_rad = 0.52;
    o.min_score = 0.6;
    o.depth = 7;
    o.ambiguity_radius_m = 1.0;
    o.ambiguity_fraction = 0.9;
    return o;
  }();
  // Where a loop edge reaches a node at most verify_within_nodes away, the
  // graph already holds there and only an agreeing match is taken: the
  // search only needs this window (most searches, once a loop has closed).
  double tracking_window_m = 1.0;
  double tracking_window_rad = 0.15;
  // The refinement: ICP of the node's scan onto the submap's points from
  // the correlative pose. Refused when it moves further than this from
  // that pose, or matches fewer than min_icp_inliers of the points.
  IcpOptions icp;
  double max_refinement_m = 0.3;
  double max_refinement_rad = 0.1;
  double min_icp_inliers = 0.5;
  // A match that would move its node further than agreement_m /
  // agreement_rad from the graph's estimate is taken only when the match
  // of another node at most verify_within_nodes before agrees with it
  // (puts both nodes where the motion between them says): one scan can
  // fit a wrong place, two scans fitting the same wrong correction is much
  // rarer. Where loop edges to nodes within verify_within_nodes already
  // hold the graph, a match must agree with it.
  double agreement_m = 0.3;
  double agreement_rad = 0.05;
  int verify_within_nodes = 10;
  // Standard deviations: loop edges at least these (on top of ICP's);
  // local edges per processed step a floor plus shares of the distance and
  // of the turn (a filter's heading drifts mostly as it drives).
  double loop_min_sigma_m = 0.05;
  double loop_min_sigma_rad = 0.03;
  // ... and this along the corridor where ICP reports the match degenerate.
  double degenerate_sigma_m = 10.0;
  double local_sigma_m = 0.01;
  double local_sigma_m_per_m = 0.02;
  double local_sigma_rad = 0.002;
  double local_sigma_rad_per_m = 0.01;
  double local_sigma_rad_per_rad = 0.01;
  // ... plus this share of the step along a corridor (where ICP between the
  // two nodes' scans is degenerate): the filter's step rests on odometry
  // there. On the simulated drift mission the best trajectory's error per
  // 0.5 m step is 0.043 m rms along the corridor and 0.006 m across.
  double local_degenerate_sigma_m_per_m = 0.1;
  // After optimising, a loop edge whose Mahalanobis error is still above
  // this is dropped as false, and the graph optimised again.
  double max_loop_error = 5.0;
  // Loop edges that agree with the graph as it is (the filter closed that
  // loop, or an earlier edge did) are optimised in batches of this many;
  // one that corrects the graph is optimised at once.
  int optimise_every_edges = 25;
  PoseGraphOptions graph;
  // Submaps whose matcher grids are kept (a few MB each); others are
  // rebuilt when searched again.
  std::size_t cached_matchers = 8;
};

struct LoopCloserStats {
  std::size_t nodes = 0;
  std::size_t submaps = 0;            // Complete ones.
  std::size_t searches = 0;           // Node x submap correlative searches.
  std::size_t tracking_searches = 0;  // Of them, in the small window.
  std::size_t matches = 0;            // Above min_score.
  std::size_t ambiguous = 0;          // Of them, refused (see matcher).
  // Refused: the best pose was on the search window's edge, a slope the
  // window cut off (a scan reaching past the submap's known part).
  std::size_t on_window_edge = 0;
  std::size_t refused = 0;     // Matches the ICP refinement refused.
  std::size_t unverified = 0;  // Matches held back for lack of a witness.
  // Matches that disagreed with the graph where loop edges near them held
  // it (refused).
  std::size_t contradicting = 0;
  std::size_t closures = 0;  // Loop edges in the graph now.
  std::size_t dropped = 0;   // Loop edges the optimum disagreed with.
  std::size_t optimisations = 0;
  double last_cost = 0;             // After the last optimisation.
  double largest_correction_m = 0;  // Of a node, by one optimisation.
};

class LoopCloser {
 public:
  explicit LoopCloser(const LoopCloserOptions& options);

  // Adds the filter's next processed scan. 'front_end' is the filter's
  // best trajectory now (BestTrajectory()): its last pose is this scan's,
  // and it has one pose per node added so far plus this one. May search,
  // add loop edges and optimise (then every node may move). Errors:
  // "bad_input" (trajectory of the wrong length, non-finite pose),
  // "cancelled"; the node is added either way unless the input is bad.
  // Cost: a submap's grid every nodes_per_submap nodes; every
  // search_every_nodes-th node up to max_submaps_per_search correlative
  // searches; an optimisation per node that closed a loop.
  Status AddNode(const LaserScan& scan,
                 const std::vector<StampedPose>& front_end,
                 const std::function<bool()>& cancel = {});

  // Optimises once more with the local edges of 'front_end' (the final
  // trajectory of the filter), e.g. at the end of a log.
  Status Finish(const std::vector<StampedPose>& front_end);

  // One pose per node (map frame), optimised.
  std::vector<StampedPose> Trajectory() const;
  // Every node's scan inserted at its optimised pose. Cost: all scans.
  OccupancyGrid RenderMap() const;
  const LoopCloserStats& stats() const { return stats_; }

 private:
  struct Node {
    double t_s = 0;
    Pose2D pose;
    LaserScan scan;
    std::vector<Point2D> points;  // Within range, robot frame.
    double travelled_m = 0;       // Along the front end, from node 0.
    // Where the step from the previous node is along a corridor: the unit
    // vector along it, in the previous node's frame.
    std::optional<Point2D> weak_direction;
  };
  struct Submap {
    std::size_t first = 0, last = 0;  // Nodes (inclusive); first = anchor.
    OccupancyGrid grid;               // Anchor frame.
    std::vector<Point2D> points;      // Anchor frame, thinned.
  };
  struct Matcher {
    std::size_t submap = 0;
    std::shared_ptr<const CorrelativeMatcher2D> correlative;
    std::shared_ptr<const IcpReference> icp;
  };

  void BuildSubmap(std::size_t first, std::size_t last);
  const Matcher& MatcherFor(std::size_t submap);
  // Searches node 'i' in old submaps near it; true when an edge was added.
  Result<bool> Search(std::size_t i, const std::function<bool()>& cancel);
  // Takes a refined match into the graph if verified (see agreement_m),
  // with the earlier matches that vouch for it; holds it back otherwise.
  bool Accept(const PoseGraphEdge& edge);
  // A loop edge reaches a node at most verify_within_nodes from 'node'.
  bool HeldNear(std::size_t node) const;
  Status Optimise(const std::vector<StampedPose>& front_end);
  PoseGraphEdge LocalEdge(std::size_t to,
                          const std::vector<StampedPose>& front_end) const;

  LoopCloserOptions options_;
  std::vector<Node> nodes_;
  std::vector<Submap> submaps_;
  std::vector<PoseGraphEdge> loops_;
  struct Pending {
    PoseGraphEdge edge;
    Pose2D implied;  // Node edge.to's pose in the graph frame by the match.
  };
  std::vector<Pending> pending_;
  // A loop edge that moves its node was accepted / edges that agreed with
  // the graph were, since the last optimisation.
  bool correction_pending_ = false;
  std::size_t edges_since_optimisation_ = 0;
  std::list<Matcher> matchers_;  // Most recently used first.
  LoopCloserStats stats_;
};

}  // namespace canary::mapping

#endif  // CANARY_MAPPING_SLAM_LOOP_CLOSER_H_
