#include "mapping/clustering/point_clustering.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <random>

namespace canary::mapping {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double Dist2(const Point2D& a, double x, double y) {
  return (a.x_m - x) * (a.x_m - x) + (a.y_m - y) * (a.y_m - y);
}

Status Check(std::span<const Point2D> points, int k,
             const ClusteringOptions& options) {
  if (!(options.min_variance_m2 > 0)) {
    return MakeError("bad_argument", "min_variance_m2 must be positive");
  }
  if (k < 1 || static_cast<std::size_t>(k) > points.size()) {
    return MakeError("bad_argument",
                     "k must be 1.." + std::to_string(points.size()));
  }
  for (const auto& p : points) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m)) {
      return MakeError("bad_point", "a point is not finite");
    }
  }
  return OkStatus();
}

// Means, covariances, weights and sizes of a hard partition.
std::vector<PointCluster> Summarise(std::span<const Point2D> points,
                                    const std::vector<int>& labels, int k) {
  std::vector<PointCluster> c(static_cast<std::size_t>(k));
  for (std::size_t i = 0; i < points.size(); ++i) {
    auto& q = c[static_cast<std::size_t>(labels[i])];
    q.mean_x_m += points[i].x_m;
    q.mean_y_m += points[i].y_m;
    q.size++;
  }
  for (auto& q : c) {
    if (q.size == 0) continue;
    q.mean_x_m /= q.size;
    q.mean_y_m /= q.size;
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    auto& q = c[static_cast<std::size_t>(labels[i])];
    const double dx = points[i].x_m - q.mean_x_m;
    const double dy = points[i].y_m - q.mean_y_m;
    q.cov_xx += dx * dx;
    q.cov_xy += dx * dy;
    q.cov_yy += dy * dy;
  }
  for (auto& q : c) {
    if (q.size == 0) continue;
    q.cov_xx /= q.size;
    q.cov_xy /= q.size;
    q.cov_yy /= q.size;
    q.weight = static_cast<double>(q.size) / static_cast<double>(points.size());
  }
  return c;
}

// log N(p; cluster) for a full 2-D Gaussian.
double LogGaussian(const Point2D& p, const PointCluster& q) {
  const double det = q.cov_xx * q.cov_yy - q.cov_xy * q.cov_xy;
  const double dx = p.x_m - q.mean_x_m, dy = p.y_m - q.mean_y_m;
  const double m =
      (q.cov_yy * dx * dx - 2 * q.cov_xy * dx * dy + q.cov_xx * dy * dy) / det;
  return -0.5 * m - std::log(2 * std::numbers::pi) - 0.5 * std::log(det);
}

// Keeps a covariance a proper ellipse: each axis at least floor_m2.
void Regularise(PointCluster* q, double floor_m2) {
  q->cov_xx = std::max(q->cov_xx, floor_m2);
  q->cov_yy = std::max(q->cov_yy, floor_m2);
  const double max_xy = std::sqrt(q->cov_xx * q->cov_yy) * (1 - 1e-9);
  q->cov_xy = std::clamp(q->cov_xy, -max_xy, max_xy);
  // The smaller principal variance too (a cluster along a diagonal wall).
  const double mean = 0.5 * (q->cov_xx + q->cov_yy);
  const double diff =
      std::sqrt(0.25 * (q->cov_xx - q->cov_yy) * (q->cov_xx - q->cov_yy) +
                q->cov_xy * q->cov_xy);
  if (mean - diff < floor_m2) {
    const double add = floor_m2 - (mean - diff);
    q->cov_xx += add;
    q->cov_yy += add;
  }
}

// Single linkage cut into k: the minimum spanning tree (Prim, O(n^2))
// without its k - 1 longest edges. Objects apart across free space come
// out whole however long and thin they are, which Lloyd's K-means, fond
// of round clusters, does not do: EM starts from both.
std::vector<int> SingleLinkage(std::span<const Point2D> points, int k) {
  const std::size_t n = points.size();
  std::vector<double> best(n, kInf);
  std::vector<std::size_t> parent(n, 0);
  std::vector<char> in_tree(n, 0);
  struct Edge {
    double d2;
    std::size_t a, b;
  };
  std::vector<Edge> edges;
  std::size_t current = 0;
  in_tree[0] = 1;
  for (std::size_t step = 1; step < n; ++step) {
    std::size_t next = 0;
    double next_d = kInf;
    for (std::size_t i = 0; i < n; ++i) {
      if (in_tree[i]) continue;
      const double d =
          Dist2(points[i], points[current].x_m, points[current].y_m);
      if (d < best[i]) {
        best[i] = d;
        parent[i] = current;
      }
      if (best[i] < next_d) {
        next_d = best[i];
        next = i;
      }
    }
    in_tree[next] = 1;
    edges.push_back({next_d, parent[next], next});
    current = next;
  }
  std::sort(edges.begin(), edges.end(),
            [](const Edge& x, const Edge& y) { return x.d2 < y.d2; });
  // Union-find over all but the k - 1 longest edges.
  std::vector<std::size_t> root(n);
  for (std::size_t i = 0; i < n; ++i) root[i] = i;
  auto find = [&](std::size_t x) {
    while (root[x] != x) x = root[x] = root[root[x]];
    return x;
  };
  const std::size_t keep =
      edges.size() -
      std::min<std::size_t>(edges.size(), static_cast<std::size_t>(k - 1));
  for (std::size_t e = 0; e < keep; ++e) {
    root[find(edges[e].a)] = find(edges[e].b);
  }
  std::map<std::size_t, int> label_of_root;
  std::vector<int> labels(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto [it, added] = label_of_root.try_emplace(
        find(i), static_cast<int>(label_of_root.size()));
    labels[i] = it->second;
  }
  return labels;
}

}  // namespace

double SeparationGap(std::span<const Point2D> points,
                     const std::vector<int>& labels) {
  // Sorted by x, so the scan for each point stops once x alone is farther
  // than the best gap so far.
  std::vector<std::size_t> order(points.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return points[a].x_m < points[b].x_m;
  });
  double best2 = kInf;
  for (std::size_t a = 0; a < order.size(); ++a) {
    const Point2D& p = points[order[a]];
    for (std::size_t b = a + 1; b < order.size(); ++b) {
      const Point2D& q = points[order[b]];
      const double dx = q.x_m - p.x_m;
      if (dx * dx >= best2) break;
      if (labels[order[a]] == labels[order[b]]) continue;
      best2 = std::min(best2, Dist2(p, q.x_m, q.y_m));
    }
  }
  return std::sqrt(best2);
}

Result<Clustering> KMeans(std::span<const Point2D> points, int k,
                          const ClusteringOptions& options,
                          const CancelFn& cancel) {
  if (auto s = Check(points, k, options); !s) return Unexpected{s.error()};
  const std::size_t n = points.size();
  std::vector<int> best_labels;
  double best_cost = kInf;
  int best_iterations = 0;
  for (int restart = 0; restart < std::max(1, options.restarts); ++restart) {
    std::mt19937 rng(options.seed + 7919u * static_cast<uint32_t>(restart));
    // k-means++: each new centre drawn with probability ~ D^2.
    std::vector<double> cx, cy, d2(n, kInf);
    std::uniform_int_distribution<std::size_t> first(0, n - 1);
    const std::size_t f = first(rng);
    cx.push_back(points[f].x_m);
    cy.push_back(points[f].y_m);
    while (static_cast<int>(cx.size()) < k) {
      double total = 0;
      for (std::size_t i = 0; i < n; ++i) {
        d2[i] = std::min(d2[i], Dist2(points[i], cx.back(), cy.back()));
        total += d2[i];
      }
      std::size_t pick = 0;
      if (total > 0) {
        double r = std::uniform_real_distribution<double>(0, total)(rng);
        for (pick = 0; pick + 1 < n && r >= d2[pick]; ++pick) r -= d2[pick];
      } else {
        pick = first(rng);  // All points on the centres already.
      }
      cx.push_back(points[pick].x_m);
      cy.push_back(points[pick].y_m);
    }
    std::vector<int> labels(n, -1);
    int iterations = 0;
    double cost = 0;
    for (; iterations < std::max(1, options.max_iterations); ++iterations) {
      if (cancel && cancel()) return MakeError("cancelled", "cancelled");
      bool changed = false;
      cost = 0;
      for (std::size_t i = 0; i < n; ++i) {
        int best = 0;
        double bd = kInf;
        for (int j = 0; j < k; ++j) {
          const double d = Dist2(points[i], cx[j], cy[j]);
          if (d < bd) {
            bd = d;
            best = j;
          }
        }
        cost += bd;
        if (labels[i] != best) {
          labels[i] = best;
          changed = true;
        }
      }
      if (!changed) break;
      std::vector<double> sx(k, 0), sy(k, 0);
      std::vector<int> count(k, 0);
      for (std::size_t i = 0; i < n; ++i) {
        sx[labels[i]] += points[i].x_m;
        sy[labels[i]] += points[i].y_m;
        count[labels[i]]++;
      }
      for (int j = 0; j < k; ++j) {
        if (count[j] > 0) {
          cx[j] = sx[j] / count[j];
          cy[j] = sy[j] / count[j];
          continue;
        }
        // An empty cluster takes the point farthest from its centre.
        std::size_t far = 0;
        double fd = -1;
        for (std::size_t i = 0; i < n; ++i) {
          const double d = Dist2(points[i], cx[labels[i]], cy[labels[i]]);
          if (d > fd) {
            fd = d;
            far = i;
          }
        }
        cx[j] = points[far].x_m;
        cy[j] = points[far].y_m;
      }
    }
    if (cost < best_cost) {
      best_cost = cost;
      best_labels = labels;
      best_iterations =
          std::min(iterations + 1, std::max(1, options.max_iterations));
    }
  }
  Clustering out;
  out.method = "kmeans";
  out.labels = std::move(best_labels);
  out.clusters = Summarise(points, out.labels, k);
  out.iterations = best_iterations;
  // Scored as a mixture of isotropic Gaussians of one shared variance.
  const double var = std::max(options.min_variance_m2,
                              best_cost / (2.0 * static_cast<double>(n)));
  double ll = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& q = out.clusters[static_cast<std::size_t>(out.labels[i])];
    ll += std::log(q.weight) -
          Dist2(points[i], q.mean_x_m, q.mean_y_m) / (2 * var) -
          std::log(2 * std::numbers::pi * var);
  }
  out.log_likelihood = ll;
  out.bic = -2 * ll + 3.0 * k * std::log(static_cast<double>(n));
  out.gap_m = k == 1 ? kInf : SeparationGap(points, out.labels);
  return out;
}

Result<Clustering> GaussianMixtureEm(std::span<const Point2D> points, int k,
                                     const ClusteringOptions& options,
                                     const CancelFn& cancel) {
  auto start = KMeans(points, k, options, cancel);
  if (!start) return start;
  const std::size_t n = points.size();
  // Two starts, the K-means partition and the single-linkage one; the
  // higher likelihood stays.
  std::optional<Clustering> kept;
  for (int run = 0; run < 2; ++run) {
    std::vector<PointCluster> c =
        run == 0 ? start->clusters
                 : Summarise(points, SingleLinkage(points, k), k);
    if (run == 1) {
      // A linkage cut that splits off a stray point or two would seed a
      // component on them alone, whose floor-sized variance the likelihood
      // rewards without bound: no start at all then.
      const int min_size =
          std::max(5, static_cast<int>(n / (10 * static_cast<std::size_t>(k))));
      if (std::any_of(c.begin(), c.end(), [&](const PointCluster& q) {
            return q.size < min_size;
          })) {
        break;
      }
    }
    for (auto& q : c) {
      if (q.size == 0) q.weight = 1.0 / static_cast<double>(n);
      Regularise(&q, options.min_variance_m2);
    }
    std::vector<double> resp(n * static_cast<std::size_t>(k));
    double ll = -kInf;
    int iterations = 0;
    for (; iterations < std::max(1, options.max_iterations); ++iterations) {
      if (cancel && cancel()) return MakeError("cancelled", "cancelled");
      // E step, in logs.
      double new_ll = 0;
      for (std::size_t i = 0; i < n; ++i) {
        double top = -kInf;
        for (int j = 0; j < k; ++j) {
          const double v = std::log(c[j].weight) + LogGaussian(points[i], c[j]);
          resp[i * k + j] = v;
          top = std::max(top, v);
        }
        double sum = 0;
        for (int j = 0; j < k; ++j) sum += std::exp(resp[i * k + j] - top);
        const double log_sum = top + std::log(sum);
        new_ll += log_sum;
        for (int j = 0; j < k; ++j) {
          resp[i * k + j] = std::exp(resp[i * k + j] - log_sum);
        }
      }
      const bool done =
          std::abs(new_ll - ll) <= options.tolerance * std::abs(new_ll);
      ll = new_ll;
      if (done) break;
      // M step.
      for (int j = 0; j < k; ++j) {
        double w = 0, mx = 0, my = 0;
        for (std::size_t i = 0; i < n; ++i) {
          const double r = resp[i * k + j];
          w += r;
          mx += r * points[i].x_m;
          my += r * points[i].y_m;
        }
        if (w <= 1e-12) continue;  // A dead component keeps its place.
        mx /= w;
        my /= w;
        double sxx = 0, sxy = 0, syy = 0;
        for (std::size_t i = 0; i < n; ++i) {
          const double r = resp[i * k + j];
          const double dx = points[i].x_m - mx, dy = points[i].y_m - my;
          sxx += r * dx * dx;
          sxy += r * dx * dy;
          syy += r * dy * dy;
        }
        c[j].mean_x_m = mx;
        c[j].mean_y_m = my;
        c[j].cov_xx = sxx / w;
        c[j].cov_xy = sxy / w;
        c[j].cov_yy = syy / w;
        c[j].weight = std::max(w / static_cast<double>(n), 1e-12);
        Regularise(&c[j], options.min_variance_m2);
      }
    }
    Clustering out;
    out.method = "em";
    out.labels.assign(n, 0);
    out.iterations =
        std::min(iterations + 1, std::max(1, options.max_iterations));
    for (std::size_t i = 0; i < n; ++i) {
      int best = 0;
      for (int j = 1; j < k; ++j) {
        if (resp[i * k + j] > resp[i * k + best]) best = j;
      }
      out.labels[i] = best;
    }
    for (auto& q : c) q.size = 0;
    for (int label : out.labels) c[static_cast<std::size_t>(label)].size++;
    out.clusters = std::move(c);
    out.log_likelihood = ll;
    out.bic = -2 * ll + (6.0 * k - 1) * std::log(static_cast<double>(n));
    out.gap_m = k == 1 ? kInf : SeparationGap(points, out.labels);
    if (!kept || out.log_likelihood > kept->log_likelihood)
      kept = std::move(out);
    if (k == 1) break;  // One start is all there is.
  }
  return *kept;
}

Result<Clustering> ClusterObjects(std::span<const Point2D> points,
                                  const ClusteringOptions& options,
                                  const CancelFn& cancel) {
  if (points.empty()) return MakeError("bad_argument", "no points");
  const int max_k =
      std::clamp(options.max_k, 1, static_cast<int>(points.size()));
  std::optional<Clustering> best_kmeans, best_em;
  for (int k = 1; k <= max_k; ++k) {
    auto km = KMeans(points, k, options, cancel);
    if (!km) return km;
    if (!best_kmeans || km->bic < best_kmeans->bic) best_kmeans = *km;
    auto em = GaussianMixtureEm(points, k, options, cancel);
    if (!em) return em;
    if (!best_em || em->bic < best_em->bic) best_em = *em;
  }
  // Two answers with as many clusters: the clearer separation (K-means on
  // a tie). With different numbers the gaps do not compare (one cluster
  // has none): the lower BIC, both being likelihoods of the same points.
  if (best_em->clusters.size() == best_kmeans->clusters.size()) {
    return best_em->gap_m > best_kmeans->gap_m ? *best_em : *best_kmeans;
  }
  return best_em->bic < best_kmeans->bic ? *best_em : *best_kmeans;
}

}  // namespace canary::mapping
