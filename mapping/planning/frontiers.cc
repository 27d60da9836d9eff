#include "mapping/planning/frontiers.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace canary::mapping {

std::vector<Frontier> FindFrontiers(const ClearanceRaster& r,
                                    const FrontierOptions& o) {
  std::vector<Frontier> out;
  if (!(r.resolution_m > 0) || r.width == 0 || r.height == 0 ||
      r.observed.size() != r.known_free.size()) {
    return out;
  }
  const int64_t w = r.width, h = r.height;
  const double res = r.resolution_m;
  auto centre = [&](int64_t k) {
    return Point2D{(r.ix0 + k % w + 0.5) * res, (r.iy0 + k / w + 0.5) * res};
  };
  auto unknown = [&](int64_t x, int64_t y) {
    if (x < 0 || y < 0 || x >= w || y >= h) return true;
    // Beside walls and in corners, cells the laser only grazed stay
    // unobserved (occupancy_grid.cc): a pocket no robot fits in is a
    // shadow, not new space.
    const auto k = static_cast<std::size_t>(y * w + x);
    return !r.observed[k] && r.clearance_m[k] >= o.grid.robot_radius_m;
  };
  std::vector<uint8_t> is_frontier(static_cast<std::size_t>(w * h), 0);
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      const int64_t k = y * w + x;
      if (!r.known_free[static_cast<std::size_t>(k)]) continue;
      if (!(unknown(x - 1, y) || unknown(x + 1, y) || unknown(x, y - 1) ||
            unknown(x, y + 1))) {
        continue;
      }
      if (o.bounds && !o.bounds->Contains(centre(k))) continue;
      is_frontier[static_cast<std::size_t>(k)] = 1;
    }
  }
  const double need = o.grid.robot_radius_m + o.grid.margin_m;
  const auto search = static_cast<int64_t>(std::ceil(o.goal_search_m / res));
  std::vector<int64_t> stack, cells;
  for (int64_t start = 0; start < w * h; ++start) {
    if (is_frontier[static_cast<std::size_t>(start)] != 1) continue;
    // 8-connected component.
    cells.clear();
    stack.assign(1, start);
    is_frontier[static_cast<std::size_t>(start)] = 2;
    while (!stack.empty()) {
      const int64_t k = stack.back();
      stack.pop_back();
      cells.push_back(k);
      const int64_t x = k % w, y = k / w;
      for (int64_t dy = -1; dy <= 1; ++dy) {
        for (int64_t dx = -1; dx <= 1; ++dx) {
          const int64_t nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
          const auto nk = static_cast<std::size_t>(ny * w + nx);
          if (is_frontier[nk] != 1) continue;
          is_frontier[nk] = 2;
          stack.push_back(static_cast<int64_t>(nk));
        }
      }
    }
    const double length = static_cast<double>(cells.size()) * res;
    if (length < o.min_length_m) continue;
    double sx = 0, sy = 0;
    for (int64_t k : cells) {
      const Point2D p = centre(k);
      sx += p.x_m;
      sy += p.y_m;
    }
    const Point2D mean{sx / static_cast<double>(cells.size()),
                       sy / static_cast<double>(cells.size())};
    int64_t middle = cells[0];
    double best = std::numeric_limits<double>::infinity();
    for (int64_t k : cells) {
      const Point2D p = centre(k);
      const double d = std::hypot(p.x_m - mean.x_m, p.y_m - mean.y_m);
      if (d < best) {
        best = d;
        middle = k;
      }
    }
    // The nearest cell to the middle the robot may stand on.
    const int64_t mx = middle % w, my = middle / w;
    int64_t goal = -1;
    int64_t goal_d2 = std::numeric_limits<int64_t>::max();
    for (int64_t y = std::max<int64_t>(0, my - search);
         y <= std::min(h - 1, my + search); ++y) {
      for (int64_t x = std::max<int64_t>(0, mx - search);
           x <= std::min(w - 1, mx + search); ++x) {
        const int64_t d2 = (x - mx) * (x - mx) + (y - my) * (y - my);
        if (d2 > search * search || d2 >= goal_d2) continue;
        const auto k = static_cast<std::size_t>(y * w + x);
        if (!r.known_free[k] || r.clearance_m[k] < need) continue;
        goal = y * w + x;
        goal_d2 = d2;
      }
    }
    if (goal < 0) continue;
    out.push_back({centre(middle), centre(goal), length});
  }
  std::sort(out.begin(), out.end(), [](const Frontier& a, const Frontier& b) {
    return a.length_m > b.length_m;
  });
  return out;
}

}  // namespace canary::mapping
