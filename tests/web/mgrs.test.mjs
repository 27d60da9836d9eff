// web/mgrs.js under node: the MGRS reference the cursor readout shows, which must be the one the
// station prints for alarms (GeographicLib). Expected values come from three sources that share
// no code with mgrs.js:
// - by hand, from the MGRS rules (zone = floor((lon + 180) / 6) + 1, central meridian at easting
//   500 000 m, northing 0 at the equator and 10 000 000 m just south of it, column letter sets
//   A-H / J-R / S-Z by zone mod 3, row letters A-V without I and O, offset by 5 in even zones);
// - the meridian arc, integrated numerically here (on the central meridian the UTM northing is
//   k0 times the arc length from the equator, independent of Krüger's series);
// - GeographicLib 2.1.2 (UTMUPS::Forward + MGRS::Forward, and TransverseMercatorExact, Lee's
//   exact method rather than a series), run once in C++ and pasted here where marked.
//   node --test tests/web/mgrs.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { toMgrs, toUtm } from '../../web/mgrs.js';

const A = 6378137;
const F = 1 / 298.257223563;
const E2 = F * (2 - F);
const K0 = 0.9996;
const DEG = Math.PI / 180;

// Meridian arc from the equator to latDeg, ∫ a(1 − e²) / (1 − e² sin²φ)^(3/2) dφ, by Simpson's
// rule (4000 steps: error far below a micrometre).
function meridianArc(latDeg) {
  const phi = latDeg * DEG;
  const n = 4000;
  const h = phi / n;
  const m = (p) => (A * (1 - E2)) / (1 - E2 * Math.sin(p) ** 2) ** 1.5;
  let sum = m(0) + m(phi);
  for (let i = 1; i < n; i++) sum += (i % 2 ? 4 : 2) * m(i * h);
  return (sum * h) / 3;
}

test('on the equator at a central meridian the reference is all zeros (by hand)', () => {
  // Zone 31: 0°-6° E, central meridian 3° E. Easting 500 000 m is the 5th 100 km column; zone 31
  // mod 3 = 1 takes the set A-H, so 'E'. Northing 0 is row 'A' (odd zone, no offset). Band N
  // starts at the equator.
  assert.equal(toMgrs(0, 3), '31NEA0000000000');
  // Zone 32 (central meridian 9° E) takes J-R, 5th letter 'N'; an even zone's rows start at 'F'.
  assert.equal(toMgrs(0, 9), '32NNF0000000000');
  // Zone 33 (15° E) takes S-Z, 5th letter 'W'; rows from 'A' again.
  assert.equal(toMgrs(0, 15), '33NWA0000000000');
  const u = toUtm(0, 3);
  assert.deepEqual({ ...u, easting: Math.round(u.easting * 1e6) / 1e6 },
    { zone: 31, north: true, easting: 500000, northing: 0 });
});

test('just south of the equator the false northing begins (by hand)', () => {
  // 1e-6° S is 0.11 m south: northing 10 000 000 − 0.11 m, in the 100th 100 km row, which is
  // row 99 mod 20 = 19 ('V'); the last full metre is 99 999. Band M is the one below N.
  // (The meridian radius at the equator is a(1 − e²) = 6 335 439 m.)
  const u = toUtm(-1e-6, 3);
  assert.equal(u.north, false);
  assert.ok(Math.abs(u.northing - (10000000 - 1e-6 * DEG * 6335439)) < 1e-3, `${u.northing}`);
  assert.equal(toMgrs(-1e-6, 3), '31MEV0000099999');
  assert.equal(toMgrs(-1e-6, 3, 1), '31MEV09');
});

test('on a central meridian the northing is k0 times the meridian arc', () => {
  for (const [lat, lon] of [[10, 3], [45, 3], [60, 9], [-45, 3], [-79.9, -3], [83.9, -177], [-33.3, 147]]) {
    const u = toUtm(lat, lon);
    const arc = K0 * meridianArc(Math.abs(lat));
    const want = lat >= 0 ? arc : 10000000 - arc;
    assert.ok(Math.abs(u.northing - want) < 1e-3, `${lat}, ${lon}: ${u.northing} vs ${want}`);
    assert.ok(Math.abs(u.easting - 500000) < 1e-6, `${lat}, ${lon}: ${u.easting}`);
  }
  // And the letters from it: 45° N, 3° E is 4 982 950.40 m north, row 49 mod 20 = 9 ('K'), in
  // band T (40°-48° N).
  const n = Math.floor(K0 * meridianArc(45) % 100000);
  assert.equal(toMgrs(45, 3), `31TEK00000${String(n).padStart(5, '0')}`);
  assert.equal(toMgrs(45, 3), '31TEK0000082950');
});

// GeographicLib 2.1.2: [lat, lon, MGRS at 1 m, exact TM easting, northing (m, to 0.1 mm)].
const GEOGRAPHICLIB = [
  // docs/live-protocol.md's example alarm (its mgrs field is this string).
  [50.92974, 13.34029, '33UUS8336643323', 383366.3516, 5643323.4413],
  // Prime meridian: Greenwich is 3° from zone 30's and 31's central meridians, on zone 30's side.
  [51.4778, -0.0015, '30UYC0821307224', 708213.9506, 5707224.5426],
  [0, 0, '31NAA6602100000', 166021.4431, 0],
  // Southern hemisphere.
  [-26.2041, 28.0473, '35JPM0463301290', 604633.1433, 7101290.7589], // Johannesburg
  [-34.0833, -70.35, '19HCC7544727785', 375447.9288, 6227785.4335], // El Teniente, Chile
  [-45, -179.999, '01GBL6363212673', 263632.7893, 5012673.4156],    // zone 1, zero-padded
  [0, 179.999, '60NZF3386700000', 833867.1283, 0],
  // The lowest and highest bands: C from 80° S, X up to 84° N.
  [-80, 0, '31CDM4186716915', 441867.7849, 1116915.0441],
  [83.999, -30, '26XMU6499928893', 464999.5341, 9328893.6951],
  [71.999, 20, '34WDE6550989107', 465509.13, 7989107.2267],       // band W: no Svalbard rule
];

test('agrees with GeographicLib (the station) at 1 m, and with the exact transverse Mercator', () => {
  for (const [lat, lon, mgrs, e, n] of GEOGRAPHICLIB) {
    assert.equal(toMgrs(lat, lon), mgrs, `${lat}, ${lon}`);
    // Krüger's series to third order is good to well under a millimetre inside a zone.
    const u = toUtm(lat, lon);
    assert.ok(Math.abs(u.easting - e) < 1e-3 && Math.abs(u.northing - n) < 1e-3,
      `${lat}, ${lon}: ${u.easting}, ${u.northing} vs ${e}, ${n}`);
  }
});

test("Norway's exception: 56°-64° N, 3°-12° E is zone 32", () => {
  // GeographicLib 2.1.2 values. Bergen's longitude (5° E) would be zone 31 by the 6° rule.
  assert.equal(toMgrs(60, 5), '32VKM7697958157');
  assert.equal(toUtm(60, 5).zone, 32);
  // The exception's edges: 3° E and 56° N are in, just west of 3° and 64° N are not.
  assert.equal(toMgrs(56, 3), '32VJH2604922336');
  assert.equal(toMgrs(60, 2.999999), '31VDG9999951411');
  assert.equal(toMgrs(64, 5), '31WEL9781298548');
  assert.equal(toUtm(55.9999, 5).zone, 31);
});

test("Svalbard's exception: 72°-84° N, 0°-42° E in zones 31, 33, 35, 37 only", () => {
  // GeographicLib 2.1.2 values. 8.5° E is zone 32 by the 6° rule, 10° E too; both move.
  assert.equal(toMgrs(78, 8.5), '31XFG2747464359');
  assert.equal(toMgrs(78, 10), '33XUG8408563320');
  // Longyearbyen (Svalbard's coal mines).
  assert.equal(toMgrs(78.2232, 15.6267), '33XWG1427883355');
  // Each zone's span, checked against the exception table (zone only).
  const spans = [[0, 31], [8.99, 31], [9, 33], [20.99, 33], [21, 35], [32.99, 35], [33, 37], [41.99, 37], [42, 38]];
  for (const [lon, zone] of spans) assert.equal(toUtm(80, lon).zone, zone, `80° N ${lon}° E`);
  // Below 72° N the ordinary zones hold.
  assert.equal(toUtm(71.99, 10).zone, 32);
});

test('a point and its mirror across the equator share an easting; northings sum to 10 000 km', () => {
  // The ellipsoid is symmetric about the equator. GeographicLib: 20PJS7107106908 and 20LJP7107193091.
  const n = toUtm(10, -66);
  const s = toUtm(-10, -66);
  assert.ok(Math.abs(n.easting - s.easting) < 1e-6);
  assert.ok(Math.abs(n.northing + s.northing - 10000000) < 1e-6);
  assert.equal(toMgrs(10, -66), '20PJS7107106908');
  assert.equal(toMgrs(-10, -66), '20LJP7107193091');
});

test('lower precisions truncate each coordinate, never round into the next square', () => {
  // MGRS names the square the point is in: 83 366.35 m E at 100 m is 833, not 834.
  const want = ['33UUS84', '33UUS8343', '33UUS833433', '33UUS83364332', '33UUS8336643323'];
  for (let d = 1; d <= 5; d++) assert.equal(toMgrs(50.92974, 13.34029, d), want[d - 1], `${d} digits`);
  // 99 999.94 m E of the square's edge stays in the square at every precision.
  assert.equal(toMgrs(60, 2.999999, 1), '31VDG95');
  assert.equal(toMgrs(60, 2.999999, 3), '31VDG999514');
  // Five digits is the default.
  assert.equal(toMgrs(50.92974, 13.34029), toMgrs(50.92974, 13.34029, 5));
});

test('no reference outside UTM (the polar caps need UPS) or for a non-number', () => {
  for (const lat of [84, 84.0001, 89.9, 90, -80.0001, -85, -90, 91, -1000]) {
    assert.equal(toMgrs(lat, 10), '', `${lat}`);
    assert.equal(toUtm(lat, 10), null, `${lat}`);
  }
  // The edges that are still UTM.
  assert.match(toMgrs(83.99999, 10), /^33X/);
  assert.match(toMgrs(-80, 10), /^32C/);
  for (const [lat, lon] of [[NaN, 10], [50, NaN], [null, 10], [50, undefined], ['50', '13'], [Infinity, 0], [0, -Infinity]]) {
    assert.equal(toMgrs(lat, lon), '', `${lat}, ${lon}`);
    assert.equal(toUtm(lat, lon), null, `${lat}, ${lon}`);
  }
});

test('the antimeridian: -180° is in zone 1', () => {
  assert.equal(toMgrs(0, -180), '01NAA6602100000'); // GeographicLib 2.1.2
});

// GeographicLib (and so the station) puts 180° in zone 1, like -180°: UTM zones are half-open,
// [−180°, −174°) is zone 1 (zone 60 would name the same point, differently from the station).
test('180° E is in zone 1, as the station says', () => {
  assert.equal(toMgrs(0, 180), '01NAA6602100000');
});

// GeographicLib wraps longitudes past ±180° (before the fix mgrs.js returned '' at 181° and
// threw at -181°: zone 0).
test('longitudes past ±180° wrap as in GeographicLib, and never throw', () => {
  assert.equal(toMgrs(0, -181), '60NYF2259500000');
  assert.equal(toMgrs(0, 181), '01NBA7740400000');
});
