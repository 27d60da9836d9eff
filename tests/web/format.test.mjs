// web/format.js under node: what the operator reads for each value, and above all what a missing
// one looks like (a dash, never "NaN", "null" or a made-up zero). No browser, no station:
//   node --test tests/web/format.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  DASH, untrustedFlags, isNum, fmtFixed, fmtMetres, fmtYawDeg, fmtGasValue, fmtLimit, fmtGas,
  fmtLatLon, fmtMgrs, fmtClock, fmtAge, fmtUptime, fmtCount, fmtDistance, parseTime,
} from '../../web/format.js';

// Everything a JSON frame or a failed computation can hand a formatter instead of a number.
const NOT_NUMBERS = [null, undefined, NaN, Infinity, -Infinity, '1.5', '', true, {}, [], [2]];
const DEG = Math.PI / 180;

test('a missing or non-finite value is shown as a dash by every number formatter', () => {
  assert.equal(DASH, '—');
  const formatters = { fmtMetres, fmtYawDeg, fmtGasValue, fmtLimit, fmtGas, fmtClock, fmtAge, fmtUptime, fmtCount };
  for (const [name, f] of Object.entries(formatters)) {
    for (const v of NOT_NUMBERS) assert.equal(f(v), DASH, `${name}(${String(v)})`);
  }
  for (const v of NOT_NUMBERS) {
    assert.equal(isNum(v), false, String(v));
    assert.equal(fmtFixed(v, 3), DASH);
  }
  // A unit never dangles after a dash ("— ppm" would read as a value).
  assert.equal(fmtGas(null, 'ppm'), DASH);
  assert.equal(fmtGas(NaN, '%vol'), DASH);
});

test('zero is a value, not a missing one', () => {
  assert.equal(isNum(0), true);
  assert.equal(fmtMetres(0), '0.00');
  assert.equal(fmtGasValue(0), '0.00');
  assert.equal(fmtGas(0, 'ppm'), '0.00 ppm');
  assert.equal(fmtLimit(0), '0');
  assert.equal(fmtCount(0), '0');
  assert.equal(fmtYawDeg(0), '0°');
  assert.equal(fmtLatLon(0, 0), '0.000000, 0.000000');
  assert.equal(fmtUptime(0), '0:00:00');
  assert.equal(fmtAge(0), 'now');
});

test('site coordinates show centimetres, rounded', () => {
  assert.equal(fmtMetres(12.345678), '12.35');
  assert.equal(fmtMetres(-3.004), '-3.00');
  assert.equal(fmtMetres(100000), '100000.00');
  assert.equal(fmtFixed(1.23456, 4), '1.2346');
});

test('yaw is shown in whole degrees in (-180, 180]', () => {
  const cases = [
    [0, '0°'], [90, '90°'], [-90, '-90°'], [179, '179°'], [180, '180°'], [-180, '180°'],
    [190, '-170°'], [370, '10°'], [-370, '-10°'], [540, '180°'], [720 + 45, '45°'],
    // Rounded first, then wrapped: just short of -180 is 180, never "-180°".
    [-179.8, '180°'], [179.6, '180°'], [-179.4, '-179°'],
    // A tiny negative angle is "0°", not "-0°".
    [-0.4, '0°'], [359.6, '0°'],
  ];
  for (const [deg, want] of cases) assert.equal(fmtYawDeg(deg * DEG), want, `${deg}°`);
  // Many turns of accumulated odometry yaw still land in range.
  assert.equal(fmtYawDeg(100 * 2 * Math.PI + 30 * DEG), '30°');
});

test('gas values keep about three significant digits without exponent notation', () => {
  const cases = [
    [0.05, '0.05'], [0.41, '0.41'], [0.004, '0.00'], [0.999, '1.00'], [1, '1.0'], [2.14, '2.1'],
    [19.5, '19.5'], [20.94, '20.9'], [100, '100'], [123.4, '123'], [1200, '1200'],
    [1e6, '1000000'], [-0.5, '-0.50'], [-150, '-150'],
  ];
  for (const [v, want] of cases) assert.equal(fmtGasValue(v), want, String(v));
  for (const v of [1e-7, 1e6, 12345678]) assert.doesNotMatch(fmtGasValue(v), /e/, String(v));
  assert.equal(fmtGas(0.41, '%vol'), '0.41 %vol');
  assert.equal(fmtGas(24.3, 'ppm'), '24.3 ppm');
  // No unit known: the bare number, no trailing space.
  assert.equal(fmtGas(24.3, ''), '24.3');
  assert.equal(fmtGas(24.3), '24.3');
});

test('configured limits show as written, without padding or float noise', () => {
  const cases = [[1, '1'], [1.5, '1.5'], [19.5, '19.5'], [23.5, '23.5'], [1200, '1200'], [0.5, '0.5'],
    [35, '35'], [0.1 + 0.2, '0.3'], [0.05, '0.05']];
  for (const [v, want] of cases) assert.equal(fmtLimit(v), want, String(v));
});

test('latitude and longitude show six decimals (about 0.1 m), both or neither', () => {
  assert.equal(fmtLatLon(50.92974, 13.34029), '50.929740, 13.340290');
  assert.equal(fmtLatLon(-33.8749198529, 151.2226429599), '-33.874920, 151.222643');
  // Half a position is no position.
  assert.equal(fmtLatLon(50.9, null), DASH);
  assert.equal(fmtLatLon(undefined, 13.3), DASH);
  assert.equal(fmtLatLon(NaN, NaN), DASH);
});

test('MGRS references are split as printed on maps', () => {
  // The example in web/format.js and docs/api.md.
  assert.equal(fmtMgrs('33UUS6860237012'), '33U US 68602 37012');
  // Fewer digits: split in half all the same (toMgrs' lower precisions).
  assert.equal(fmtMgrs('33UUS683370'), '33U US 683 370');
  assert.equal(fmtMgrs('33UUS63'), '33U US 6 3');
  // The 100 km square alone.
  assert.equal(fmtMgrs('33UUS'), '33U US');
  // One-digit zones as some sources write them.
  assert.equal(fmtMgrs('4QFJ12345678'), '4Q FJ 1234 5678');
  // Missing: a dash. Something else: shown as it came rather than dropped.
  assert.equal(fmtMgrs(''), DASH);
  assert.equal(fmtMgrs(null), DASH);
  assert.equal(fmtMgrs(undefined), DASH);
  assert.equal(fmtMgrs(42), DASH);
  assert.equal(fmtMgrs('position unknown'), 'position unknown');
  assert.equal(fmtMgrs('33uus6860237012'), '33uus6860237012');
});

test('the clock shows local 24 h HH:MM:SS, seconds truncated', () => {
  // Built with the local-time constructor so the expectation holds in any time zone.
  assert.equal(fmtClock(new Date(2026, 11, 12, 5, 9, 40, 123).getTime()), '05:09:40');
  assert.equal(fmtClock(new Date(2026, 11, 12, 23, 59, 59, 999).getTime()), '23:59:59');
  assert.equal(fmtClock(new Date(2026, 0, 1, 0, 0, 0).getTime()), '00:00:00');
  assert.equal(fmtClock(new Date(2026, 6, 1, 13, 7, 3).getTime()), '13:07:03');
  // Local, not UTC: in India (UTC+5:30, no summer time) 05:09:40 UTC is 10:39:40. Node applies a
  // change of TZ at once; put it back for the rest of this file.
  const tz = process.env.TZ;
  try {
    process.env.TZ = 'Asia/Kolkata';
    assert.equal(fmtClock(Date.UTC(2026, 11, 12, 5, 9, 40, 123)), '10:39:40');
    assert.equal(fmtClock(Date.UTC(2026, 11, 12, 20, 0, 0)), '01:30:00');
  } finally {
    if (tz === undefined) delete process.env.TZ;
    else process.env.TZ = tz;
  }
});

test('ages step from seconds to minutes, hours and days at their boundaries', () => {
  const cases = [
    [0.999, 'now'], [1, '1 s ago'], [59.9, '59 s ago'], [119.99, '119 s ago'], [120, '2 min ago'],
    [7199, '119 min ago'], [7200, '2 h ago'], [172799, '47 h ago'], [172800, '2 d ago'],
    [10 * 86400 + 5, '10 d ago'],
  ];
  for (const [s, want] of cases) assert.equal(fmtAge(s), want, String(s));
  // A station clock slightly ahead of the reading's: "now", never "-3 s ago".
  assert.equal(fmtAge(-3), 'now');
  assert.equal(fmtAge(-1e9), 'now');
});

test('uptime is H:MM:SS, with days in front past 24 h', () => {
  const cases = [
    [59.9, '0:00:59'], [60, '0:01:00'], [3661, '1:01:01'], [86399, '23:59:59'],
    [86400, '1 d 0:00:00'], [90061.7, '1 d 1:01:01'], [100 * 86400 + 3600, '100 d 1:00:00'],
  ];
  for (const [s, want] of cases) assert.equal(fmtUptime(s), want, String(s));
  assert.equal(fmtUptime(-1), DASH);
});

test('counts are whole numbers', () => {
  assert.equal(fmtCount(4), '4');
  assert.equal(fmtCount(2.5), '3');
  assert.equal(fmtCount(1234567), '1234567');
  assert.equal(fmtCount(-0.4), '0');
});

test('scale-bar distances use cm below a metre and km from 1000 m', () => {
  const cases = [[0.05, '5 cm'], [0.5, '50 cm'], [1, '1 m'], [2, '2 m'], [2.5, '2.5 m'], [50, '50 m'],
    [500, '500 m'], [1000, '1 km'], [2000, '2 km'], [5000, '5 km'], [12500, '12.5 km']];
  for (const [m, want] of cases) assert.equal(fmtDistance(m), want, String(m));
});

test('protocol times parse to epoch ms; anything else is NaN', () => {
  // The form docs/live-protocol.md specifies, checked against Date.UTC.
  assert.equal(parseTime('2026-12-12T05:09:40.123Z'), Date.UTC(2026, 11, 12, 5, 9, 40, 123));
  assert.equal(parseTime('1970-01-01T00:00:00.000Z'), 0);
  for (const v of ['', 'yesterday', '2026-13-45T99:00:00Z', null, undefined, 1797052180, {}]) {
    assert.ok(Number.isNaN(parseTime(v)), String(v));
  }
});

test('only advisory flags leave a sensor trusted', () => {
  assert.deepEqual(untrustedFlags(''), []);
  assert.deepEqual(untrustedFlags(null), []);
  assert.deepEqual(untrustedFlags(undefined), []);
  assert.deepEqual(untrustedFlags('calibrated_on_robot'), []);
  assert.deepEqual(untrustedFlags(['calibrated_on_robot']), []);
  assert.deepEqual(untrustedFlags('bump_overdue'), ['bump_overdue']);
  assert.deepEqual(untrustedFlags('calibrated_on_robot|bump_failed|warming_up'), ['bump_failed', 'warming_up']);
  assert.deepEqual(untrustedFlags(['warming_up', 'calibrated_on_robot', '']), ['warming_up']);
  // Empty pieces of a sloppy join are not flags.
  assert.deepEqual(untrustedFlags('|bump_overdue||'), ['bump_overdue']);
});
