// The site frame: a local east-north-up Cartesian frame tied to WGS84 at a
// configured origin. x east, y north, z up, metres. An optional heading
// rotates the site's x axis away from east (e.g. along the main entry).
#ifndef CANARY_COMMON_GEO_LOCAL_FRAME_H_
#define CANARY_COMMON_GEO_LOCAL_FRAME_H_

#include <memory>
#include <optional>

#include "common/result.h"

namespace canary::geo {

struct GeodeticPosition {
  double lat_deg = 0;
  double lon_deg = 0;
  double alt_m = 0;  // Height above the WGS84 ellipsoid.
};

struct SiteOrigin {
  GeodeticPosition origin;
  // Angle from east to the site x axis, counter-clockwise, radians.
  double x_axis_from_east_rad = 0;
};

class LocalFrame {
 public:
  // Fails on latitude outside [-90, 90], longitude outside [-180, 180] or a
  // non-finite value.
  static Result<LocalFrame> Create(const SiteOrigin& site);

  // Site frame (metres) to WGS84. Cost: a few trigonometric calls.
  GeodeticPosition ToGeodetic(double x_m, double y_m, double z_m) const;
  // WGS84 to site frame; returns {x, y, z} in metres.
  void ToLocal(const GeodeticPosition& p, double* x_m, double* y_m,
               double* z_m) const;

  const SiteOrigin& site() const { return site_; }

  LocalFrame(const LocalFrame&);
  LocalFrame& operator=(const LocalFrame&);
  LocalFrame(LocalFrame&&) noexcept;
  LocalFrame& operator=(LocalFrame&&) noexcept;
  ~LocalFrame();

 private:
  struct Impl;
  explicit LocalFrame(const SiteOrigin& site);
  SiteOrigin site_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace canary::geo

#endif  // CANARY_COMMON_GEO_LOCAL_FRAME_H_
