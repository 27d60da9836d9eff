// web/geo.js under node: the cursor's latitude/longitude for a site-frame point. It must agree
// with the station's alarm positions (GeographicLib LocalCartesian on WGS84), so the expected
// values come from two places that share no code with geo.js:
// - GeographicLib 2.1.2 itself (LocalCartesian(lat0, lon0, h0).Reverse(east, north, 0)), run
//   once in C++ and pasted here, for the points marked GeographicLib;
// - a reference written here from the textbook formulas: the ENU -> ECEF rotation and
//   Heikkinen's closed-form ECEF -> geodetic solution (no iteration, unlike geo.js).
//   node --test tests/web/geo.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { siteToWgs84 } from '../../web/geo.js';

const A = 6378137;
const F = 1 / 298.257223563;
const B = A * (1 - F);
const E2 = F * (2 - F);
const EP2 = (A * A - B * B) / (B * B);
const DEG = Math.PI / 180;

// 1e-9° is 0.11 mm of latitude: far below the 1 m the operator reads, and above float noise.
const TOL_DEG = 1e-9;

function ecef(latDeg, lonDeg, h) {
  const phi = latDeg * DEG, lam = lonDeg * DEG;
  const n = A / Math.sqrt(1 - E2 * Math.sin(phi) ** 2);
  return [(n + h) * Math.cos(phi) * Math.cos(lam), (n + h) * Math.cos(phi) * Math.sin(lam),
    (n * (1 - E2) + h) * Math.sin(phi)];
}

// The local east and north unit vectors at a geodetic point, in ECEF.
function eastNorth(latDeg, lonDeg) {
  const phi = latDeg * DEG, lam = lonDeg * DEG;
  return [[-Math.sin(lam), Math.cos(lam), 0],
    [-Math.sin(phi) * Math.cos(lam), -Math.sin(phi) * Math.sin(lam), Math.cos(phi)]];
}

// Heikkinen (1982), as in Zhu, "Conversion of Earth-centered Earth-fixed coordinates to geodetic
// coordinates", IEEE Trans. AES 30 (1994): exact, closed form.
function heikkinen([x, y, z]) {
  const p = Math.hypot(x, y);
  const f54 = 54 * B * B * z * z;
  const g = p * p + (1 - E2) * z * z - E2 * (A * A - B * B);
  const c = (E2 * E2 * f54 * p * p) / g ** 3;
  const s = Math.cbrt(1 + c + Math.sqrt(c * c + 2 * c));
  const k = s + 1 + 1 / s;
  const pp = f54 / (3 * k * k * g * g);
  const q = Math.sqrt(1 + 2 * E2 * E2 * pp);
  const r0 = (-pp * E2 * p) / (1 + q)
    + Math.sqrt((A * A / 2) * (1 + 1 / q) - (pp * (1 - E2) * z * z) / (q * (1 + q)) - (pp * p * p) / 2);
  const u = Math.hypot(p - E2 * r0, z);
  const v = Math.sqrt((p - E2 * r0) ** 2 + (1 - E2) * z * z);
  const z0 = (B * B * z) / (A * v);
  return { lat: Math.atan((z + EP2 * z0) / p) / DEG, lon: Math.atan2(y, x) / DEG, h: u * (1 - (B * B) / (A * v)) };
}

// The reference conversion: rotate the site point into east/north by the site's heading, step
// off the origin along the tangent plane, and solve for latitude/longitude.
function reference(site, x, y) {
  const th = site.xAxisFromEast || 0;
  const east = Math.cos(th) * x - Math.sin(th) * y;
  const north = Math.sin(th) * x + Math.cos(th) * y;
  const o = ecef(site.lat, site.lon, site.alt || 0);
  const [e, n] = eastNorth(site.lat, site.lon);
  return heikkinen([0, 1, 2].map((i) => o[i] + east * e[i] + north * n[i]));
}

function near(got, want, tol, what) {
  assert.ok(Math.abs(got.lat - want.lat) <= tol, `${what}: lat ${got.lat} vs ${want.lat}`);
  let dLon = Math.abs(got.lon - want.lon);
  dLon = Math.min(dLon, 360 - dLon); // -179.99 and 180.01 are the same meridian
  assert.ok(dLon <= tol, `${what}: lon ${got.lon} vs ${want.lon}`);
}

// The site of docs/live-protocol.md's hello example.
const DOC_SITE = { lat: 50.9296, lon: 13.34, alt: 400, xAxisFromEast: 0 };

test('the site origin is the configured latitude and longitude', () => {
  for (const site of [DOC_SITE, { lat: -33.8688, lon: 151.2093, alt: 50 }, { lat: 0, lon: 0 },
    { lat: 78.2232, lon: 15.6267, alt: 20, xAxisFromEast: 2 }, { lat: 12, lon: -179.9999 }]) {
    near(siteToWgs84(site)(0, 0), site, 1e-12, JSON.stringify(site));
  }
});

test('agrees with GeographicLib LocalCartesian, which the station uses for alarms', () => {
  // [site, east, north, GeographicLib's lat, lon] (x axis east: site x = east, y = north).
  const cases = [
    [DOC_SITE, 100, 0, 50.929599991338, 13.341422308112],
    [DOC_SITE, 0, 100, 50.930498844745, 13.340000000000],
    [DOC_SITE, -20.1, 15.3, 50.929737522905, 13.339714115226],
    [DOC_SITE, 10000, -25000, 50.704799670885, 13.481548518793],
    [{ lat: -33.8688, lon: 151.2093, alt: 50 }, 1234.5, -678.9, -33.874919852920, 151.222642959985],
    [{ lat: 78.2232, lon: 15.6267, alt: 20 }, 5000, 5000, 78.267899550138, 15.846884205442],
    // 141 km from the origin: the tangent plane is 1.6 km above the ellipsoid there.
    [{ lat: 0, lon: 0, alt: 0 }, 100000, 100000, 0.904181774059, 0.898241687850],
    // Across the antimeridian.
    [{ lat: 0, lon: 179.99, alt: 0 }, 2000, 0, 0.000000000000, -179.992033694906],
  ];
  for (const [site, e, n, lat, lon] of cases) {
    // GeographicLib's values are printed to 1e-12°.
    near(siteToWgs84(site)(e, n), { lat, lon }, 2e-12, `${JSON.stringify(site)} (${e}, ${n})`);
  }
});

test("the docs' example alarm position matches its latitude and longitude", () => {
  // docs/live-protocol.md: site 50.9296, 13.34 (x east), alarm at x 20.1, y 15.3 has lat_deg
  // 50.92974 and lon_deg 13.34029 (rounded to 5 decimals there).
  const p = siteToWgs84(DOC_SITE)(20.1, 15.3);
  assert.equal(p.lat.toFixed(5), '50.92974');
  assert.equal(p.lon.toFixed(5), '13.34029');
});

test('agrees with the closed-form reference at any heading and distance', () => {
  const sites = [
    DOC_SITE,
    { lat: -26.2041, lon: 28.0473, alt: 1753, xAxisFromEast: 2.5 }, // Johannesburg, 1753 m up
    { lat: 67.855, lon: 20.225, alt: 500, xAxisFromEast: -0.7 },     // Kiruna
    { lat: 78.2232, lon: 15.6267, alt: 20, xAxisFromEast: Math.PI },
    { lat: -45, lon: -179.999, alt: 0, xAxisFromEast: 1 },
  ];
  const points = [[1, 0], [0, 1], [-0.05, 0.05], [250.5, -31.2], [-3000, 4000], [20000, 15000], [-80000, -60000]];
  for (const site of sites) {
    const f = siteToWgs84(site);
    for (const [x, y] of points) near(f(x, y), reference(site, x, y), TOL_DEG, `${JSON.stringify(site)} (${x}, ${y})`);
  }
});

test('round trip: the point lies on the ellipsoid normal through the returned latitude/longitude', () => {
  // Geodetic coordinates are defined by the normal: the site point, less the ellipsoid point at
  // the answer, must have no east or north component there (only height).
  const site = { lat: 50.9296, lon: 13.34, alt: 400, xAxisFromEast: 0.3 };
  const f = siteToWgs84(site);
  const o = ecef(site.lat, site.lon, site.alt);
  const [e0, n0] = eastNorth(site.lat, site.lon);
  const c = Math.cos(site.xAxisFromEast), s = Math.sin(site.xAxisFromEast);
  for (const [x, y] of [[0.05, 0], [12.3, -4.56], [-500, 800], [30000, -40000], [100000, 0]]) {
    const east = c * x - s * y, north = s * x + c * y;
    const p = [0, 1, 2].map((i) => o[i] + east * e0[i] + north * n0[i]);
    const { lat, lon } = f(x, y);
    const q = ecef(lat, lon, 0);
    const [e, n] = eastNorth(lat, lon);
    const d = [0, 1, 2].map((i) => p[i] - q[i]);
    const de = d[0] * e[0] + d[1] * e[1] + d[2] * e[2];
    const dn = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
    assert.ok(Math.abs(de) < 1e-3 && Math.abs(dn) < 1e-3, `(${x}, ${y}): off the normal by ${de} m east, ${dn} m north`);
  }
});

test('small steps move by the radii of curvature at the origin', () => {
  // 1 m north is 1/M rad of latitude, 1 m east 1/(N cos φ) rad of longitude, with M and N the
  // meridian and prime-vertical radii of WGS84 (plus the site height); exact to first order.
  const phi = DOC_SITE.lat * DEG;
  const w = Math.sqrt(1 - E2 * Math.sin(phi) ** 2);
  const m = (A * (1 - E2)) / w ** 3 + DOC_SITE.alt;
  const n = A / w + DOC_SITE.alt;
  const f = siteToWgs84(DOC_SITE);
  const north = f(0, 10);
  const east = f(10, 0);
  assert.ok(Math.abs(north.lat - DOC_SITE.lat - (10 / m) / DEG) < 1e-10, `${north.lat}`);
  assert.ok(Math.abs(north.lon - DOC_SITE.lon) < 1e-12);
  assert.ok(Math.abs(east.lon - DOC_SITE.lon - (10 / (n * Math.cos(phi))) / DEG) < 1e-10, `${east.lon}`);
});

test('the x axis points x_axis_from_east_rad counter-clockwise from east, y 90° further', () => {
  const east = siteToWgs84({ ...DOC_SITE, xAxisFromEast: 0 });
  const north = siteToWgs84({ ...DOC_SITE, xAxisFromEast: Math.PI / 2 });
  const west = siteToWgs84({ ...DOC_SITE, xAxisFromEast: Math.PI });
  // Heading π/2: +x is north and +y is west.
  near(north(50, 0), east(0, 50), 1e-12, 'x north');
  near(north(0, 50), east(-50, 0), 1e-12, 'y west');
  assert.ok(north(0, 50).lon < DOC_SITE.lon);
  // Heading π: the site is turned round.
  near(west(30, -20), east(-30, 20), 1e-12, 'x west');
  // Any heading: the same as turning the point by hand.
  const th = 0.9;
  const turned = siteToWgs84({ ...DOC_SITE, xAxisFromEast: th });
  near(turned(7, 3), east(7 * Math.cos(th) - 3 * Math.sin(th), 7 * Math.sin(th) + 3 * Math.cos(th)), 1e-12, 'θ 0.9');
});

test('the site height is used; without a height or heading the defaults are 0', () => {
  // 10 km east at 50.93°: 2 km of height moves the point by 10000 · 2000 / N ≈ 3 m of longitude.
  const low = siteToWgs84({ lat: 50.9296, lon: 13.34, alt: 0 })(10000, 0);
  const high = siteToWgs84({ lat: 50.9296, lon: 13.34, alt: 2000 })(10000, 0);
  assert.ok(high.lon < low.lon);
  const dm = (low.lon - high.lon) * DEG * 6.39e6 * Math.cos(50.93 * DEG);
  assert.ok(dm > 2.5 && dm < 3.5, `${dm} m`);
  // The store hands over nulls for fields the hello did not have.
  near(siteToWgs84({ lat: 50.9296, lon: 13.34, alt: null, xAxisFromEast: null })(123, 45),
    siteToWgs84({ lat: 50.9296, lon: 13.34, alt: 0, xAxisFromEast: 0 })(123, 45), 0, 'nulls');
  near(siteToWgs84({ lat: 50.9296, lon: 13.34 })(123, 45),
    siteToWgs84({ lat: 50.9296, lon: 13.34, alt: 0, xAxisFromEast: 0 })(123, 45), 0, 'absent');
});

test('no conversion without a known origin', () => {
  for (const site of [null, undefined, {}, { lat: 50.9 }, { lon: 13.3 }, { lat: null, lon: 13.34 },
    { lat: 50.9, lon: NaN }, { lat: '50.9', lon: '13.3' }, { lat: Infinity, lon: 0 }]) {
    assert.equal(siteToWgs84(site), null, JSON.stringify(site));
  }
});
