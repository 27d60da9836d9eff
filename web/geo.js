// Site frame → WGS84 for the cursor readout. Pure functions, no DOM.
//
// The site frame is x along the site axis, y 90° counter-clockwise from it; the x axis points
// `x_axis_from_east_rad` counter-clockwise from east (docs/live-protocol.md). A site point is
// rotated into east/north, taken from the local east-north-up frame at the origin to earth-centred
// (ECEF) coordinates, and converted to latitude/longitude on the WGS84 ellipsoid. That is the same
// exact conversion the station does for alarm positions (GeographicLib LocalCartesian), so the
// readout and the alarm list agree to the last digit at any distance (the iteration converges to
// well under a millimetre).

const WGS84_A = 6378137.0;               // semi-major axis, m
const WGS84_F = 1 / 298.257223563;       // flattening
const WGS84_E2 = WGS84_F * (2 - WGS84_F); // first eccentricity squared
const DEG = Math.PI / 180;

function geodeticToEcef(latRad, lonRad, h) {
  const sinLat = Math.sin(latRad);
  const n = WGS84_A / Math.sqrt(1 - WGS84_E2 * sinLat * sinLat);
  return [
    (n + h) * Math.cos(latRad) * Math.cos(lonRad),
    (n + h) * Math.cos(latRad) * Math.sin(lonRad),
    (n * (1 - WGS84_E2) + h) * sinLat,
  ];
}

function ecefToGeodetic(x, y, z) {
  const lon = Math.atan2(y, x);
  const p = Math.hypot(x, y);
  let lat = Math.atan2(z, p * (1 - WGS84_E2));
  for (let i = 0; i < 6; i++) {
    const sinLat = Math.sin(lat);
    const n = WGS84_A / Math.sqrt(1 - WGS84_E2 * sinLat * sinLat);
    const h = p / Math.cos(lat) - n;
    lat = Math.atan2(z, p * (1 - (WGS84_E2 * n) / (n + h)));
  }
  return { lat: lat / DEG, lon: lon / DEG };
}

// site: { lat, lon, alt, xAxisFromEast } (degrees, metres, radians); returns a function
// (x, y) → { lat, lon } in degrees (at site height z = 0), or null when the origin is unknown.
export function siteToWgs84(site) {
  if (!site || !Number.isFinite(site.lat) || !Number.isFinite(site.lon)) return null;
  const h = Number.isFinite(site.alt) ? site.alt : 0;
  const theta = Number.isFinite(site.xAxisFromEast) ? site.xAxisFromEast : 0;
  const c = Math.cos(theta);
  const s = Math.sin(theta);
  const phi = site.lat * DEG;
  const lam = site.lon * DEG;
  const [x0, y0, z0] = geodeticToEcef(phi, lam, h);
  const sinPhi = Math.sin(phi), cosPhi = Math.cos(phi);
  const sinLam = Math.sin(lam), cosLam = Math.cos(lam);
  return (x, y) => {
    const east = c * x - s * y;
    const north = s * x + c * y;
    return ecefToGeodetic(
      x0 - sinLam * east - sinPhi * cosLam * north,
      y0 + cosLam * east - sinPhi * sinLam * north,
      z0 + cosPhi * north,
    );
  };
}
