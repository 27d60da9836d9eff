// MGRS grid references in the browser, for the position under the cursor: WGS84 to UTM by
// Krüger's series (Karney 2011, to a few nanometres here, far below the 1 m digits), then the
// 100 km square letters. The station computes the same with GeographicLib for alarms; the
// browser test checks that both agree. UTM only (80° S to 84° N); none in the polar caps.

const A = 6378137;
const F = 1 / 298.257223563;
const K0 = 0.9996;
const N = F / (2 - F);
const A_RECT = (A / (1 + N)) * (1 + (N * N) / 4 + (N ** 4) / 64);
const ALPHA = [
  N / 2 - (2 * N * N) / 3 + (5 * N ** 3) / 16,
  (13 * N * N) / 48 - (3 * N ** 3) / 5,
  (61 * N ** 3) / 240,
];
const E2 = 2 * Math.sqrt(N) / (1 + N);  // Eccentricity e = 2 sqrt(n) / (1 + n).
const BANDS = 'CDEFGHJKLMNPQRSTUVWXX';
const COLUMNS = ['ABCDEFGH', 'JKLMNPQR', 'STUVWXYZ'];
const ROWS = 'ABCDEFGHJKLMNPQRSTUV';

function zoneOf(lat, lon) {
  let zone = Math.floor((lon + 180) / 6) + 1;
  if (zone > 60) zone = 60;
  // Norway's and Svalbard's exceptions.
  if (lat >= 56 && lat < 64 && lon >= 3 && lon < 12) zone = 32;
  if (lat >= 72 && lat < 84) {
    if (lon >= 0 && lon < 9) zone = 31;
    else if (lon >= 9 && lon < 21) zone = 33;
    else if (lon >= 21 && lon < 33) zone = 35;
    else if (lon >= 33 && lon < 42) zone = 37;
  }
  return zone;
}

// { zone, north, easting, northing } in metres, or null outside UTM's latitudes.
export function toUtm(lat, lon) {
  if (!Number.isFinite(lat) || !Number.isFinite(lon) || lat < -80 || lat >= 84) return null;
  // Longitude into [-180, 180), as GeographicLib: 180° E is zone 1, 181° E is 179° W.
  lon = ((((lon + 180) % 360) + 360) % 360) - 180;
  const zone = zoneOf(lat, lon);
  const lon0 = (zone - 1) * 6 - 180 + 3;
  const phi = (lat * Math.PI) / 180;
  const dl = ((lon - lon0) * Math.PI) / 180;
  const s = Math.sin(phi);
  const t = Math.sinh(Math.atanh(s) - E2 * Math.atanh(E2 * s));
  const xi = Math.atan2(t, Math.cos(dl));
  const eta = Math.atanh(Math.sin(dl) / Math.sqrt(1 + t * t));
  let x = eta;
  let y = xi;
  for (let j = 1; j <= 3; j++) {
    x += ALPHA[j - 1] * Math.cos(2 * j * xi) * Math.sinh(2 * j * eta);
    y += ALPHA[j - 1] * Math.sin(2 * j * xi) * Math.cosh(2 * j * eta);
  }
  return {
    zone,
    north: lat >= 0,
    easting: 500000 + K0 * A_RECT * x,
    northing: (lat >= 0 ? 0 : 10000000) + K0 * A_RECT * y,
  };
}

// "33UUS6860237012" at 1 m (digits per axis, 1..5), or '' where MGRS needs UPS.
export function toMgrs(lat, lon, digits = 5) {
  const u = toUtm(lat, lon);
  if (!u) return '';
  const band = BANDS[Math.floor((lat + 80) / 8)];
  const col = COLUMNS[(u.zone - 1) % 3][Math.floor(u.easting / 100000) - 1];
  const row = ROWS[(Math.floor(u.northing / 100000) + (u.zone % 2 === 0 ? 5 : 0)) % 20];
  if (!col || !row) return '';
  const scale = 10 ** (5 - digits);
  const e = Math.floor((u.easting % 100000) / scale);
  const n = Math.floor((u.northing % 100000) / scale);
  return `${String(u.zone).padStart(2, '0')}${band}${col}${row}${String(e).padStart(digits, '0')}${String(n).padStart(digits, '0')}`;
}
