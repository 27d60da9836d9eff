#include "common/geo/local_frame.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>

namespace canary::geo {

struct LocalFrame::Impl {
  GeographicLib::LocalCartesian enu;
};

Result<LocalFrame> LocalFrame::Create(const SiteOrigin& site) {
  const auto& o = site.origin;
  if (!std::isfinite(o.lat_deg) || !std::isfinite(o.lon_deg) ||
      !std::isfinite(o.alt_m) || !std::isfinite(site.x_axis_from_east_rad)) {
    return MakeError("bad_site_origin", "site origin has a non-finite value");
  }
  if (o.lat_deg < -90 || o.lat_deg > 90 || o.lon_deg < -180 ||
      o.lon_deg > 180) {
    return MakeError("bad_site_origin",
                     "site origin latitude/longitude out of range");
  }
  return LocalFrame(site);
}

LocalFrame::LocalFrame(const SiteOrigin& site)
    : site_(site),
      impl_(std::make_unique<Impl>(Impl{GeographicLib::LocalCartesian(
          site.origin.lat_deg, site.origin.lon_deg, site.origin.alt_m)})) {}

LocalFrame::LocalFrame(const LocalFrame& other)
    : site_(other.site_), impl_(std::make_unique<Impl>(*other.impl_)) {}
LocalFrame& LocalFrame::operator=(const LocalFrame& other) {
  site_ = other.site_;
  impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
LocalFrame::LocalFrame(LocalFrame&&) noexcept = default;
LocalFrame& LocalFrame::operator=(LocalFrame&&) noexcept = default;
LocalFrame::~LocalFrame() = default;

GeodeticPosition LocalFrame::ToGeodetic(double x_m, double y_m,
                                        double z_m) const {
  const double c = std::cos(site_.x_axis_from_east_rad);
  const double s = std::sin(site_.x_axis_from_east_rad);
  const double east = c * x_m - s * y_m;
  const double north = s * x_m + c * y_m;
  GeodeticPosition p;
  impl_->enu.Reverse(east, north, z_m, p.lat_deg, p.lon_deg, p.alt_m);
  return p;
}

void LocalFrame::ToLocal(const GeodeticPosition& p, double* x_m, double* y_m,
                         double* z_m) const {
  double east, north, up;
  impl_->enu.Forward(p.lat_deg, p.lon_deg, p.alt_m, east, north, up);
  const double c = std::cos(site_.x_axis_from_east_rad);
  const double s = std::sin(site_.x_axis_from_east_rad);
  *x_m = c * east + s * north;
  *y_m = -s * east + c * north;
  *z_m = up;
}

}  // namespace canary::geo
