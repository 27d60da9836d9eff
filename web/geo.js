// Site frame → WGS84 for the cursor readout. Pure functions, no DOM.
//
// The site frame is x along the site axis, y 90° counter-clockwise from it; the x axis points
// `x_axis_from_east_rad` counter-clockwise from east (docs/live-protocol.md). A site point is
// rotated into east/north and the offset is turned into latitude/longitude with the meridian (M)
// and prime-vertical (N) radii of curvature of the WGS84 ellipsoid at the origin latitude,
// raised by the origin altitude: dlat = north / (M + h), dlon = east / ((N + h)·cos lat).
//
// Accuracy: this first-order tangent-plane model ignores the earth's curvature across the offset,
// so it drifts from the station's exact east-north-up conversion (GeographicLib LocalCartesian,
// used for the alarm positions) by about d²/R: under 1 mm within 100 m of the origin, about 1 cm at
// 300 m, 3 cm at 500 m, 11 cm at 1 km and 1 m at 3 km. The readout shows 6 decimals (about 0.1 m of
// latitude), so it agrees with the alarm list to the last digit within roughly 1 km of the origin.

const WGS84_A = 6378137.0;               // semi-major axis, m
const WGS84_F = 1 / 298.257223563;       // flattening
const WGS84_E2 = WGS84_F * (2 - WGS84_F); // first eccentricity squared
const DEG = Math.PI / 180;

// site: { lat, lon, alt, xAxisFromEast } (degrees, metres, radians); returns a function
// (x, y) → { lat, lon } in degrees, or null when the site origin is unknown.
export function siteToWgs84(site) {
  if (!site || !Number.isFinite(site.lat) || !Number.isFinite(site.lon)) return null;
  const h = Number.isFinite(site.alt) ? site.alt : 0;
  const theta = Number.isFinite(site.xAxisFromEast) ? site.xAxisFromEast : 0;
  const c = Math.cos(theta);
  const s = Math.sin(theta);
  const sinLat = Math.sin(site.lat * DEG);
  const w = Math.sqrt(1 - WGS84_E2 * sinLat * sinLat);
  const m = (WGS84_A * (1 - WGS84_E2)) / (w * w * w); // meridian radius of curvature
  const n = WGS84_A / w;                              // prime-vertical radius of curvature
  const mPerDegLat = (m + h) * DEG;
  const mPerDegLon = (n + h) * Math.cos(site.lat * DEG) * DEG;
  return (x, y) => {
    const east = c * x - s * y;
    const north = s * x + c * y;
    return { lat: site.lat + north / mPerDegLat, lon: site.lon + east / mPerDegLon };
  };
}
