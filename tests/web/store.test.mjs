// web/store.js under node: the dashboard's state as the /live frames of docs/live-protocol.md
// build it (hello, snapshot, robot, gas, alarm, alarm_update, alarm_ack, command, mission,
// planning, stats, and a fresh hello to resync). Frames are written as the document shows them;
// the malformed ones are what a newer, older or broken station might send, and must leave the
// state as it was.
//   node --test tests/web/store.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  ALARM_CAP, COMMAND_CAP, GAS_WINDOW_S, Store, TRAIL_CAP, cleanMission, missionActive,
} from '../../web/store.js';
import { LEVEL_COLOURS, ROBOT_COLOURS } from '../../web/theme.js';
import { siteToWgs84 } from '../../web/geo.js';

const T0 = Date.UTC(2026, 11, 12, 5, 9, 40, 123);
const iso = (ms) => new Date(ms).toISOString();

function hello(extra = {}) {
  return {
    type: 'hello', version: '0.3.0', server_time: iso(T0),
    grid: { resolution_m: 0.05, tile_cells: 64 },
    site: {
      lat_deg: 50.9296, lon_deg: 13.34, alt_m: 400.0, x_axis_from_east_rad: 0.0, source: 'gps_fit',
      fit: { correspondences: 230, rms_residual_m: 2.83, x_axis_sigma_deg: 0.976, origin_sigma_m: 0.69,
        fitted: '2026-12-22T00:57:39.660Z' },
    },
    thresholds: [
      { gas: 'CH4', unit: '%vol', direction: 'rising', a1: 1.0, a2: 1.5, idlh: null },
      { gas: 'O2', unit: '%vol', direction: 'o2', a1: 19.5, a2: 23.5, idlh: null },
      { gas: 'H2S', unit: 'ppm', direction: 'rising', a1: 10, a2: 20, idlh: 100 },
    ],
    ...extra,
  };
}

function robot(id, extra = {}) {
  return {
    id, kind: 'ugv', connected: true,
    pose: { x_m: 1.0, y_m: 2.0, z_m: 0.0, yaw_rad: 0.5 },
    heading_rad: 0.49,
    last_seen: iso(T0),
    gas: {
      CH4: { value: 0.41, unit: '%vol', stamp: iso(T0), sensor_flags: '' },
      H2S: { value: 2.1, unit: 'ppm', stamp: iso(T0), sensor_flags: 'bump_overdue' },
    },
    gps: { lat_deg: 50.93, lon_deg: 13.34, alt_m: 401.2, status: 'fix' },
    status: { battery_pct: 87.5, battery_v: 12.6, link_quality_pct: 92.9, mode: 'autonomous', faults: [] },
    clock_offset_s: -0.0691, rtt_s: 0.0005, clock_rate: 0.0, warnings: 0,
    slam: { particles: 30, processed_scans: 377, resamplings: 12, neff: 27.9, correction_m: 0.118, correction_rad: 0.002 },
    messages_accepted: 1712, messages_rejected: 0,
    ...extra,
  };
}

function alarm(id, extra = {}) {
  return {
    id, time: iso(T0), robot_time: iso(T0 + 68), received: iso(T0 + 100),
    robot: 'ugv1', source: 'station', sensor_id: 'gas-H2S',
    gas: 'H2S', value: 24.3, unit: 'ppm', level: 'A2', threshold: 20.0,
    x_m: 20.1, y_m: 15.3, z_m: 0.0, lat_deg: 50.92974, lon_deg: 13.34029, alt_m: 400.0,
    mgrs: '33UUS8336643323', condition: 'level', state: 'active', peak_value: 31.0,
    peak_x_m: 21.4, peak_y_m: 15.1, peak_time: iso(T0 + 3000), cleared_at: null,
    stored: true, acked_by: null, acked_at: null,
    ...extra,
  };
}

function command(id, extra = {}) {
  return {
    id, robot: 'ugv1', command: 'go_to_pose', args: { x_m: 12.0, y_m: 4.5 },
    state: 'running', message: '', progress_pct: null,
    created: iso(T0 + id * 1000), updated: iso(T0 + id * 1000 + 289), issued_by: 'oscar',
    ...extra,
  };
}

function gas(robotId, name, value, stampMs, extra = {}) {
  return {
    type: 'gas', robot: robotId, gas: name, value, unit: name === 'CH4' ? '%vol' : 'ppm',
    stamp: iso(stampMs), seq: 4711, x_m: 12.5, y_m: 3.0, z_m: 0.0, placement: 'robot_pose',
    sensor_id: `gas-${name}`, calibration_id: 3, sensor_flags: '', ...extra,
  };
}

// A connected store: hello and snapshot, as every connection starts.
function connected(snapshot = {}) {
  const s = new Store();
  s.applyHello(hello(), T0);
  s.applySnapshot({
    type: 'snapshot', robots: [robot('ugv1'), robot('ugv2')], alarms: [], commands: [],
    trajectories: { ugv1: [[0, 0], [0.5, 0], [1, 0]], ugv2: [] }, missions: [], planning_version: 7,
    ...snapshot,
  });
  return s;
}

// What a view reads, to compare a state before and after a frame that must change nothing.
function observable(s) {
  return JSON.stringify({
    robots: s.sortedRobots(), alarms: s.alarms, commands: s.commands, known: s.alarmsKnown,
    gas: [...s.gas].map(([id, g]) => [id, g.newest, [...g.series]]), points: s.readingPoints,
    missions: [...s.missions], planning: s.planningVersion, thresholds: [...s.thresholds], site: s.site,
    grid: s.grid, stats: s.stats,
  });
}

test('before any frame the store is empty and claims nothing', () => {
  const s = new Store();
  assert.equal(s.hello, false);
  assert.equal(s.robots.size, 0);
  assert.deepEqual(s.alarms, []);
  assert.equal(s.site, null);
  assert.equal(s.grid, null);
  // No count yet, rather than a confident "0 alarms".
  assert.equal(s.alarmsTotal(), null);
  assert.equal(s.unackedCount(), 0);
});

test('hello: version, grid, site tie and thresholds', () => {
  const s = new Store();
  s.applyHello(hello(), T0);
  assert.equal(s.hello, true);
  assert.equal(s.version, '0.3.0');
  assert.deepEqual(s.grid, { resolution: 0.05, cells: 64 });
  assert.deepEqual(s.site, {
    lat: 50.9296, lon: 13.34, alt: 400, xAxisFromEast: 0, source: 'gps_fit',
    fit: { fixes: 230, headingSigmaDeg: 0.976, originSigmaM: 0.69 },
  });
  assert.deepEqual([...s.thresholds.keys()], ['CH4', 'O2', 'H2S']);
  assert.equal(s.thresholds.get('O2').oxygen, true);
  // The site as stored is what the cursor readout converts with: docs/live-protocol.md's example
  // alarm at (20.1, 15.3) is at 50.92974, 13.34029.
  const p = siteToWgs84(s.site)(20.1, 15.3);
  assert.equal(`${p.lat.toFixed(5)}, ${p.lon.toFixed(5)}`, '50.92974, 13.34029');
  // After a hello the header may say "0 alarms".
  assert.equal(s.alarmsTotal(), 0);
});

test('hello with missing or bad fields: no grid, no site origin, no thresholds, no crash', () => {
  const s = new Store();
  s.applyHello({ type: 'hello' }, T0);
  assert.equal(s.hello, true);
  assert.equal(s.version, null);
  assert.equal(s.grid, null);
  assert.equal(s.site.lat, null);
  assert.equal(s.site.source, 'configured');
  assert.equal(s.site.fit, null);
  // No origin: the cursor shows no latitude/longitude rather than one at 0°, 0°.
  assert.equal(siteToWgs84(s.site), null);
  assert.equal(s.thresholds.size, 0);
  for (const grid of [{ resolution_m: 0, tile_cells: 64 }, { resolution_m: -0.05, tile_cells: 64 },
    { resolution_m: 0.05, tile_cells: 64.5 }, { resolution_m: 0.05, tile_cells: '64' },
    { resolution_m: 0.05, tile_cells: 0 }, { resolution_m: '0.05', tile_cells: 64 }, null]) {
    s.applyHello(hello({ grid }), T0);
    assert.equal(s.grid, null, JSON.stringify(grid));
  }
  s.applyHello(hello({ version: 3, site: { lat_deg: '50.9', lon_deg: 13.34, source: 'magic', fit: 'yes' } }), T0);
  assert.equal(s.version, null);
  assert.equal(s.site.lat, null);
  assert.equal(s.site.source, 'configured');
  assert.equal(s.site.fit, null);
});

test('snapshot: robots with their pose, gas, status and trail', () => {
  const s = connected();
  const r = s.robots.get('ugv1');
  assert.equal(r.kind, 'ugv');
  assert.equal(r.connected, true);
  assert.deepEqual(r.pose, { x: 1, y: 2, z: 0, yaw: 0.5 });
  assert.equal(r.lastSeenMs, T0);
  assert.deepEqual(r.gas.H2S, { value: 2.1, unit: 'ppm', stamp: iso(T0), flags: 'bump_overdue' });
  assert.deepEqual(r.gps, { lat: 50.93, lon: 13.34, alt: 401.2, status: 'fix' });
  assert.deepEqual(r.status, { batteryPct: 87.5, batteryV: 12.6, linkPct: 92.9, mode: 'autonomous', faults: [] });
  assert.equal(r.clockOffsetS, -0.0691);
  assert.equal(r.slam.particles, 30);
  assert.deepEqual(r.trail, [0, 0, 0.5, 0, 1, 0]);
  assert.deepEqual(s.robots.get('ugv2').trail, []);
  assert.equal(s.planningVersion, 7);
  // Each chart starts with the robot's latest value, stamped on the robot's clock.
  const ch4 = s.gas.get('ugv1').series.get('CH4');
  assert.deepEqual({ t: ch4.t, v: ch4.v, latest: ch4.latest, unit: ch4.unit }, { t: [T0 / 1000], v: [0.41], latest: 0.41, unit: '%vol' });
  // Not received by this page: no "no reading for N s" from the snapshot alone.
  assert.equal(ch4.recvMs, 0);
});

test('robots are listed sorted by id whatever order they come in', () => {
  const s = connected({ robots: [robot('ugv3'), robot('uav1'), robot('ugv1'), robot('ugv2')] });
  assert.deepEqual(s.sortedRobots().map((r) => r.id), ['uav1', 'ugv1', 'ugv2', 'ugv3']);
  // An update does not move a robot in the list; a new one takes its place in order.
  s.applyRobot({ type: 'robot', robot: robot('ugv2', { connected: false }), trail: [] });
  s.applyRobot({ type: 'robot', robot: robot('uav0'), trail: [] });
  assert.deepEqual(s.sortedRobots().map((r) => r.id), ['uav0', 'uav1', 'ugv1', 'ugv2', 'ugv3']);
});

test('a robot keeps its colour across reconnects, whoever else appears', () => {
  const s = connected();
  const c1 = s.robots.get('ugv1').colour;
  const c2 = s.robots.get('ugv2').colour;
  assert.notEqual(c1, c2);
  // The station restarted: another hello and a snapshot in another order, with a newcomer first.
  s.applyHello(hello(), T0 + 60000);
  s.applySnapshot({ type: 'snapshot', robots: [robot('uav1'), robot('ugv2'), robot('ugv1')] });
  assert.equal(s.robots.get('ugv1').colour, c1);
  assert.equal(s.robots.get('ugv2').colour, c2);
  const c3 = s.robots.get('uav1').colour;
  assert.ok(c3 !== c1 && c3 !== c2);
  assert.equal(s.colourOf('ugv1'), c1);
  // Eight robots get eight colours; a ninth has to share.
  const ids = ['a', 'b', 'c', 'd', 'e'];
  for (const id of ids) s.applyRobot({ type: 'robot', robot: robot(id), trail: [] });
  const all = ['ugv1', 'ugv2', 'uav1', ...ids].map((id) => s.robots.get(id).colour);
  assert.equal(new Set(all).size, ROBOT_COLOURS.length);
  s.applyRobot({ type: 'robot', robot: robot('ninth'), trail: [] });
  assert.ok(ROBOT_COLOURS.includes(s.robots.get('ninth').colour));
});

test('robot colours never look like an alarm level', () => {
  const levels = new Set(Object.values(LEVEL_COLOURS).map((c) => c.toLowerCase()));
  for (const c of ROBOT_COLOURS) assert.ok(!levels.has(c.toLowerCase()), c);
});

test('robot frames update the robot and append their trail points', () => {
  const s = connected();
  const r = s.applyRobot({
    type: 'robot', robot: robot('ugv1', { pose: { x_m: 1.5, y_m: 0.2, z_m: 0, yaw_rad: -3.1 } }),
    trail: [[1.5, 0], [1.5, 0.2]],
  });
  assert.equal(r, s.robots.get('ugv1'));
  assert.deepEqual(r.pose, { x: 1.5, y: 0.2, z: 0, yaw: -3.1 });
  assert.deepEqual(r.trail, [0, 0, 0.5, 0, 1, 0, 1.5, 0, 1.5, 0.2]);
  // An empty trail adds nothing.
  s.applyRobot({ type: 'robot', robot: robot('ugv1'), trail: [] });
  assert.equal(r.trail.length, 10);
  // The link closed: the robot stays, marked as disconnected.
  s.applyRobot({ type: 'robot', robot: robot('ugv1', { connected: false }), trail: [] });
  assert.equal(s.robots.get('ugv1').connected, false);
  // The extent covers the trail and the pose.
  assert.deepEqual(r.box, { minX: 0, minY: 0, maxX: 1.5, maxY: 2 });
});

test('trail_reset replaces the trail with the corrected one', () => {
  const s = connected();
  s.applyRobot({ type: 'robot', robot: robot('ugv1'), trail_reset: true, trail: [[0, 0.1], [0.6, 0.1]] });
  assert.deepEqual(s.robots.get('ugv1').trail, [0, 0.1, 0.6, 0.1]);
  // Only an explicit true resets.
  s.applyRobot({ type: 'robot', robot: robot('ugv1'), trail_reset: 'yes', trail: [[1, 0.1]] });
  assert.deepEqual(s.robots.get('ugv1').trail, [0, 0.1, 0.6, 0.1, 1, 0.1]);
});

test('a robot frame replaces the gas map and takes null fields as unknown', () => {
  const s = connected();
  const r = s.applyRobot({
    type: 'robot',
    robot: robot('ugv1', {
      pose: null, gps: null, status: null, slam: null, clock_offset_s: null,
      gas: { CH4: { value: 0.5, unit: '%vol', stamp: iso(T0 + 1000), sensor_flags: '' }, CO: { value: null } },
    }),
    trail: [],
  });
  assert.equal(r.pose, null);
  assert.equal(r.gps, null);
  assert.equal(r.status, null);
  assert.equal(r.slam, null);
  assert.equal(r.clockOffsetS, null);
  // H2S is no longer in the station's list; CO without a value is no reading.
  assert.deepEqual(Object.keys(r.gas), ['CH4']);
});

test('a gas frame that overtook a queued robot frame is not undone by it', () => {
  const s = connected();
  s.applyRobot({ type: 'robot', robot: robot('ugv1'), trail: [] });
  // The station sent this reading after the robot frame below was queued; it arrived first.
  s.applyGas({ type: 'gas', robot: 'ugv1', gas: 'CH4', value: 1.2, unit: '%vol', stamp: iso(T0 + 2000) });
  const r = s.applyRobot({
    type: 'robot',
    robot: robot('ugv1', {
      gas: {
        CH4: { value: 0.9, unit: '%vol', stamp: iso(T0 + 1000), sensor_flags: '' },
        H2S: { value: 3.0, unit: 'ppm', stamp: iso(T0 + 1000), sensor_flags: '' },
      },
    }),
    trail: [],
  });
  assert.equal(r.gas.CH4.value, 1.2);  // The newer reading stays.
  assert.equal(r.gas.H2S.value, 3.0);  // The rest is the frame's.
  // A first reading of a gas the queued frame did not have yet stays too.
  s.applyGas({ type: 'gas', robot: 'ugv1', gas: 'CO', value: 12, unit: 'ppm', stamp: iso(T0 + 3000) });
  const later = s.applyRobot({
    type: 'robot',
    robot: robot('ugv1', { gas: { CH4: { value: 1.0, unit: '%vol', stamp: iso(T0 + 2500), sensor_flags: '' } } }),
    trail: [],
  });
  assert.equal(later.gas.CO.value, 12);
  assert.equal(later.gas.CH4.value, 1.0);
});

test('bad values inside a robot frame are dropped, not shown', () => {
  const s = connected();
  const r = s.applyRobot({
    type: 'robot',
    robot: robot('ugv1', {
      pose: { x_m: 'near', y_m: 2 },
      gps: { lat_deg: null, lon_deg: 13.34 },
      status: { battery_pct: '87%', mode: 7, faults: ['overheat', '', 3, null, 'estop'] },
      gas: 'none', kind: 5, last_seen: 'a while ago',
    }),
    trail: [[2, 2], [3], null, 'x', [NaN, 1], [1, '2'], [{}, 1], [4, 4, 9]],
  });
  assert.equal(r.pose, null);
  assert.equal(r.gps, null);
  assert.deepEqual(r.status, { batteryPct: null, batteryV: null, linkPct: null, mode: '', faults: ['overheat', 'estop'] });
  assert.deepEqual(r.gas, {});
  assert.equal(r.kind, '');
  assert.ok(Number.isNaN(r.lastSeenMs));
  // Only well-formed points, and only x, y of them.
  assert.deepEqual(r.trail.slice(6), [2, 2, 4, 4]);
});

test('robot frames without a usable robot are ignored and change nothing', () => {
  const s = connected();
  const before = observable(s);
  for (const m of [{ type: 'robot' }, { type: 'robot', robot: null }, { type: 'robot', robot: 'ugv1' },
    { type: 'robot', robot: { id: 5 } }, { type: 'robot', robot: { id: '' } }, { type: 'robot', robot: [] },
    { type: 'robot', robot: { kind: 'ugv' }, trail: [[9, 9]] }]) {
    assert.equal(s.applyRobot(m), null, JSON.stringify(m));
  }
  assert.equal(observable(s), before);
});

test('a trail is bounded: the oldest part thinned, the start and the newest points kept', () => {
  const s = connected({ trajectories: {} });
  const n = TRAIL_CAP + 5000;
  for (let i = 0; i < n; i += 10) {
    const pts = [];
    for (let j = i; j < i + 10; j++) pts.push([j, j / 2]);
    s.applyRobot({ type: 'robot', robot: robot('ugv1'), trail: pts });
  }
  const t = s.robots.get('ugv1').trail;
  assert.ok(t.length / 2 <= TRAIL_CAP, `${t.length / 2} points`);
  assert.ok(t.length / 2 >= TRAIL_CAP / 2, `${t.length / 2} points: more than thinned`);
  // Where the robot started, and the newest 5000 points unthinned and in order.
  assert.deepEqual(t.slice(0, 2), [0, 0]);
  const tail = t.slice(-10000);
  for (let k = 0; k < 5000; k++) {
    assert.equal(tail[2 * k], n - 5000 + k);
    assert.equal(tail[2 * k + 1], (n - 5000 + k) / 2);
  }
  // Thinned, not shuffled: x grows along the whole trail.
  for (let k = 2; k < t.length; k += 2) assert.ok(t[k] > t[k - 2]);
  // The extent still covers everything ever driven.
  assert.equal(s.robots.get('ugv1').box.maxX, n - 1);
});

test('gas frames update the latest value and the chart series', () => {
  const s = connected();
  assert.equal(s.applyGas(gas('ugv1', 'H2S', 12.5, T0 + 500)), true);
  const r = s.robots.get('ugv1');
  assert.deepEqual(r.gas.H2S, { value: 12.5, unit: 'ppm', stamp: iso(T0 + 500), flags: '' });
  const g = s.gas.get('ugv1');
  const h2s = g.series.get('H2S');
  assert.deepEqual(h2s.t, [T0 / 1000, (T0 + 500) / 1000]);
  assert.deepEqual(h2s.v, [2.1, 12.5]);
  assert.equal(h2s.latest, 12.5);
  assert.equal(g.newest, (T0 + 500) / 1000);
  // Received now, so its age can be judged.
  assert.ok(h2s.recvMs > 0);
  // Where it was taken, for the map.
  assert.deepEqual(s.readingPoints.at(-1), { x: 12.5, y: 3, robot: 'ugv1', gas: 'H2S', flags: '' });
});

test('a reading the station could not place is drawn as a value, never as a point', () => {
  const s = connected();
  const n = s.readingPoints.length;
  assert.equal(s.applyGas(gas('ugv1', 'CH4', 0.8, T0 + 500, { placement: 'unknown', x_m: null, y_m: null, z_m: null })), true);
  assert.equal(s.readingPoints.length, n);
  assert.equal(s.robots.get('ugv1').gas.CH4.value, 0.8);
  assert.equal(s.gas.get('ugv1').series.get('CH4').latest, 0.8);
});

test('malformed gas frames are refused and change nothing', () => {
  const s = connected();
  s.applyGas(gas('ugv1', 'H2S', 3, T0 + 500));
  const before = observable(s);
  for (const m of [
    { type: 'gas' },
    gas('ugv1', 'H2S', '25', T0), gas('ugv1', 'H2S', null, T0), gas('ugv1', 'H2S', undefined, T0),
    gas('', 'H2S', 25, T0), gas(7, 'H2S', 25, T0), gas('ugv1', '', 25, T0), gas('ugv1', null, 25, T0),
  ]) {
    assert.equal(s.applyGas(m), false, JSON.stringify(m));
  }
  assert.equal(observable(s), before);
});

test('a reading with an unusable stamp shows its value but adds no chart point', () => {
  const s = connected();
  const h2s = s.gas.get('ugv1').series.get('H2S');
  const n = h2s.t.length;
  assert.equal(s.applyGas(gas('ugv1', 'H2S', 40, 0, { stamp: 'garbled' })), true);
  assert.equal(h2s.latest, 40);
  assert.equal(h2s.t.length, n);
  assert.equal(h2s.t.length, h2s.v.length);
});

test('the chart keeps the last GAS_WINDOW_S of robot time, in stamp order', () => {
  const s = connected();
  // 1 Hz for 10 minutes.
  for (let i = 1; i <= 600; i++) s.applyGas(gas('ugv1', 'H2S', i, T0 + i * 1000));
  const g = s.gas.get('ugv1');
  const h2s = g.series.get('H2S');
  assert.equal(g.newest, (T0 + 600000) / 1000);
  assert.equal(h2s.t.at(-1), g.newest);
  assert.ok(h2s.t[0] >= g.newest - GAS_WINDOW_S - 5, `${g.newest - h2s.t[0]} s kept`);
  assert.ok(h2s.t[0] <= g.newest - GAS_WINDOW_S, 'the whole window is kept');
  assert.equal(h2s.t.length, h2s.v.length);
  // A late reading is put in its place; x must stay ascending for uPlot.
  s.applyGas(gas('ugv1', 'H2S', -1, T0 + 550500));
  const i = h2s.t.indexOf((T0 + 550500) / 1000);
  assert.ok(i > 0);
  assert.equal(h2s.v[i], -1);
  for (let k = 1; k < h2s.t.length; k++) assert.ok(h2s.t[k] >= h2s.t[k - 1]);
  assert.equal(h2s.latest, -1);
});

test('a chatty sensor cannot grow a series without bound', () => {
  const s = connected();
  // 100 Hz for 200 s: 20 000 readings, all inside the window.
  for (let i = 1; i <= 20000; i++) s.applyGas(gas('ugv1', 'CH4', i, T0 + i * 10, { x_m: null, y_m: null }));
  const ch4 = s.gas.get('ugv1').series.get('CH4');
  assert.ok(ch4.t.length <= 6000, `${ch4.t.length} points`);
  assert.equal(ch4.v.at(-1), 20000);
  assert.equal(ch4.t.length, ch4.v.length);
});

test('reading points on the map are bounded, newest kept', () => {
  const s = connected();
  for (let i = 0; i < 6000; i++) s.applyGas(gas('ugv1', 'CH4', 0.5, T0 + i * 10, { x_m: i, y_m: 0 }));
  assert.ok(s.readingPoints.length < 6000, `${s.readingPoints.length}`);
  assert.equal(s.readingPoints.at(-1).x, 5999);
  assert.ok(s.readingPoints[0].x > 0);
});

test("a jump in the robot's clock starts that robot's charts over, not another robot's", () => {
  const s = connected();
  for (let i = 1; i <= 10; i++) {
    s.applyGas(gas('ugv1', 'H2S', i, T0 + i * 1000));
    s.applyGas(gas('ugv2', 'H2S', i, T0 + i * 1000));
  }
  // ugv1 rebooted with its clock an hour back.
  s.applyGas(gas('ugv1', 'CH4', 0.3, T0 - 3600000));
  const g1 = s.gas.get('ugv1');
  assert.equal(g1.newest, (T0 - 3600000) / 1000);
  assert.deepEqual(g1.series.get('CH4').t, [(T0 - 3600000) / 1000]);
  assert.deepEqual(g1.series.get('H2S').t, []);
  // The last value still shows.
  assert.equal(g1.series.get('H2S').latest, 10);
  assert.equal(s.gas.get('ugv2').series.get('H2S').t.length, 11);
  // A jump forward past twice the window starts over too.
  s.applyGas(gas('ugv2', 'H2S', 5, T0 + 10000 + 2 * GAS_WINDOW_S * 1000 + 1000));
  assert.equal(s.gas.get('ugv2').series.get('H2S').t.length, 1);
});

// After a snapshot, `newest` (store.js: "robot-clock s of its newest reading", where the chart
// window ends) must be the newest of the robot's readings. A robot whose H2S cell stopped
// reporting 20 min ago still lists that last value in `robot.gas`; seeding it after the current
// CH4 value was taken for a clock jump, which dropped the CH4 point and moved `newest` 20 min
// back (until the next gas frame started the charts over again).
test('a snapshot with one stale sensor keeps the chart at the newest reading', () => {
  const s = new Store();
  s.applyHello(hello(), T0);
  s.applySnapshot({
    type: 'snapshot',
    robots: [robot('ugv1', { gas: {
      CH4: { value: 0.41, unit: '%vol', stamp: iso(T0), sensor_flags: '' },
      H2S: { value: 2.1, unit: 'ppm', stamp: iso(T0 - 1200000), sensor_flags: '' },
    } })],
  });
  const g = s.gas.get('ugv1');
  assert.equal(g.newest, T0 / 1000);
  assert.deepEqual(g.series.get('CH4').t, [T0 / 1000]);
});

test('snapshot alarms keep their newest-first order; an alarm frame goes on top', () => {
  const s = connected({ alarms: [alarm(3), alarm(2, { level: 'A1' }), alarm(1)] });
  assert.deepEqual(s.alarms.map((a) => a.id), ['3', '2', '1']);
  assert.equal(s.alarmsKnown, 3);
  const a = s.applyAlarm({ type: 'alarm', alarm: alarm(4, { level: 'idlh', value: 130, threshold: 100 }) });
  assert.equal(a, s.alarms[0]);
  assert.deepEqual(s.alarms.map((x) => x.id), ['4', '3', '2', '1']);
  // What the alarm row shows.
  assert.equal(a.level, 'IDLH');
  assert.equal(a.timeMs, T0);
  assert.equal(a.robot, 'ugv1');
  assert.equal(a.value, 130);
  assert.equal(a.threshold, 100);
  assert.deepEqual([a.x, a.y, a.lat, a.lon, a.mgrs], [20.1, 15.3, 50.92974, 13.34029, '33UUS8336643323']);
  assert.equal(a.positionKnown, true);
  assert.equal(a.state, 'active');
  assert.equal(a.peak, 31);
  assert.equal(a.ackedBy, null);
  assert.equal(a.stored, true);
  assert.equal(a.source, 'station');
  assert.equal(s.unackedCount(), 4);
  assert.equal(s.alarmsTotal(), 4);
});

test('an alarm already held is not shown twice', () => {
  const s = connected({ alarms: [alarm(3)] });
  assert.equal(s.applyAlarm({ type: 'alarm', alarm: alarm(3) }), null);
  assert.equal(s.applyAlarm({ type: 'alarm', alarm: alarm('3') }), null);
  assert.deepEqual(s.alarms.map((a) => a.id), ['3']);
  assert.equal(s.alarmsKnown, 1);
  // The snapshot itself repeating an id keeps one.
  const t = connected({ alarms: [alarm(5), alarm(5), alarm(4)] });
  assert.deepEqual(t.alarms.map((a) => a.id), ['5', '4']);
});

test('an alarm the database refused is shown, flagged, and never merged with another', () => {
  const s = connected({ alarms: [alarm(null, { stored: false }), alarm(1)] });
  const a = s.applyAlarm({ type: 'alarm', alarm: alarm(null, { stored: false, gas: 'CH4' }) });
  const b = s.applyAlarm({ type: 'alarm', alarm: alarm(null, { stored: false, gas: 'CO' }) });
  assert.ok(a && b);
  assert.equal(s.alarms.length, 4);
  assert.equal(new Set(s.alarms.map((x) => x.id)).size, 4);
  assert.equal(a.stored, false);
  assert.equal(s.alarms[2].stored, false);
  // It cannot be acknowledged (no id), so it is not counted as waiting for one.
  assert.equal(s.unackedCount(), 1);
  assert.equal(s.alarmsTotal(), 4);
  // An older station's snapshot marks a refused alarm by id 0 alone.
  const t = connected({ alarms: [alarm(0)] });
  assert.equal(t.alarms[0].stored, false);
  assert.notEqual(t.alarms[0].id, '0');
});

test('an alarm of unknown position is never given a place', () => {
  const s = connected();
  const a = s.applyAlarm({
    type: 'alarm',
    alarm: alarm(9, { position_known: false, x_m: null, y_m: null, z_m: null, lat_deg: null, lon_deg: null, alt_m: null, mgrs: null }),
  });
  assert.equal(a.positionKnown, false);
  assert.deepEqual([a.x, a.y, a.lat, a.lon, a.mgrs], [null, null, null, null, '']);
  // position_known missing (an older station) but no coordinates: unknown too.
  const b = s.applyAlarm({ type: 'alarm', alarm: alarm(10, { x_m: null }) });
  assert.equal(b.positionKnown, false);
  // Coordinates present but the station says the reading was unplaced: believe the station.
  const c = s.applyAlarm({ type: 'alarm', alarm: alarm(11, { position_known: false }) });
  assert.equal(c.positionKnown, false);
});

test('malformed alarm frames are ignored and change nothing', () => {
  const s = connected({ alarms: [alarm(1)] });
  const before = observable(s);
  for (const m of [{ type: 'alarm' }, { type: 'alarm', alarm: null }, { type: 'alarm', alarm: 'H2S!' },
    { type: 'alarm', alarm: 17 }]) {
    assert.equal(s.applyAlarm(m), null, JSON.stringify(m));
  }
  assert.equal(observable(s), before);
});

test('alarm_ack records who acknowledged and when, on every dashboard', () => {
  const s = connected({ alarms: [alarm(2), alarm(1)] });
  const ackedAt = iso(T0 + 60000);
  const a = s.applyAlarmAck({ type: 'alarm_ack', alarm: alarm(1, { acked_by: 'oscar', acked_at: ackedAt }) });
  assert.equal(a, s.alarms[1]);
  assert.equal(a.ackedBy, 'oscar');
  assert.equal(a.ackedAt, ackedAt);
  assert.equal(a.ackedAtMs, T0 + 60000);
  assert.equal(a.state, 'active');
  assert.equal(s.unackedCount(), 1);
  // The 200 answer to our own POST …/ack has no type; its id matches as a number or a string.
  const b = s.applyAlarmAck({ alarm: alarm('2', { acked_by: 'olga', acked_at: ackedAt, state: 'cleared', cleared_at: ackedAt }) });
  assert.equal(b, s.alarms[0]);
  assert.equal(b.ackedBy, 'olga');
  // A latched alarm whose gas had gone clears with the acknowledgement.
  assert.equal(b.state, 'cleared');
  assert.equal(b.clearedAt, ackedAt);
  assert.equal(s.unackedCount(), 0);
});

test('an acknowledgement that names nobody, or an alarm not held, changes nothing', () => {
  const s = connected({ alarms: [alarm(2), alarm(1)] });
  const before = observable(s);
  for (const m of [
    { type: 'alarm_ack' }, { type: 'alarm_ack', alarm: null }, { type: 'alarm_ack', alarm: 'x' },
    { type: 'alarm_ack', alarm: alarm(1) },                                  // acked_by null
    { type: 'alarm_ack', alarm: alarm(1, { acked_by: '', acked_at: iso(T0) }) },
    { type: 'alarm_ack', alarm: alarm(1, { acked_by: 7, acked_at: iso(T0) }) },
    { type: 'alarm_ack', alarm: alarm(99, { acked_by: 'oscar', acked_at: iso(T0) }) },
    { type: 'alarm_ack', alarm: alarm(null, { acked_by: 'oscar', acked_at: iso(T0) }) },
  ]) {
    assert.equal(s.applyAlarmAck(m), null, JSON.stringify(m));
  }
  assert.equal(observable(s), before);
  assert.equal(s.applyAlarmAck(null), null);
});

test('alarm_update: a new peak, an escalation that takes the acknowledgement back, the clearing', () => {
  const s = connected({ alarms: [alarm(1, { level: 'A1', threshold: 10, value: 12, peak_value: 12 })] });
  s.applyAlarmAck({ type: 'alarm_ack', alarm: alarm(1, { level: 'A1', acked_by: 'oscar', acked_at: iso(T0 + 1000) }) });
  assert.equal(s.unackedCount(), 0);
  // A new peak, still A1, still acknowledged.
  let a = s.applyAlarmUpdate({ type: 'alarm_update', alarm: alarm(1, {
    level: 'A1', threshold: 10, value: 12, peak_value: 18, peak_x_m: 22, peak_y_m: 16,
    acked_by: 'oscar', acked_at: iso(T0 + 1000),
  }) });
  assert.equal(a.peak, 18);
  assert.deepEqual([a.peakX, a.peakY], [22, 16]);
  assert.equal(a.ackedBy, 'oscar');
  // Escalated to A2: a new hazard, not acknowledged any more.
  a = s.applyAlarmUpdate({ type: 'alarm_update', alarm: alarm(1, {
    level: 'a2', threshold: 20, value: 12, peak_value: 24, acked_by: null, acked_at: null,
  }) });
  assert.equal(a.level, 'A2');
  assert.equal(a.threshold, 20);
  assert.equal(a.ackedBy, null);
  assert.equal(a.ackedAt, '');
  assert.equal(s.unackedCount(), 1);
  // The raising reading's value is not the peak's.
  assert.equal(a.value, 12);
  // Acknowledged and the gas gone: cleared.
  a = s.applyAlarmUpdate({ type: 'alarm_update', alarm: alarm(1, {
    level: 'A2', threshold: 20, peak_value: 24, state: 'cleared', cleared_at: iso(T0 + 90000),
    acked_by: 'oscar', acked_at: iso(T0 + 80000),
  }) });
  assert.equal(a.state, 'cleared');
  assert.equal(a.clearedAt, iso(T0 + 90000));
  assert.equal(s.alarms.length, 1);
});

test('alarm_update moves an alarm with SLAM, and keeps its place when the frame has none', () => {
  const s = connected({ alarms: [alarm(1)] });
  let a = s.applyAlarmUpdate({ type: 'alarm_update', alarm: alarm(1, {
    x_m: 20.6, y_m: 15.0, lat_deg: 50.929737, lon_deg: 13.340296, mgrs: '33UUS8336743323',
  }) });
  assert.deepEqual([a.x, a.y, a.lat, a.lon, a.mgrs], [20.6, 15.0, 50.929737, 13.340296, '33UUS8336743323']);
  // Without a position (or with half of one) the alarm stays where it was.
  a = s.applyAlarmUpdate({ type: 'alarm_update', alarm: alarm(1, { x_m: null, y_m: null, lat_deg: null, lon_deg: null, mgrs: null }) });
  assert.deepEqual([a.x, a.y, a.lat, a.lon, a.mgrs], [20.6, 15.0, 50.929737, 13.340296, '33UUS8336743323']);
  a = s.applyAlarmUpdate({ type: 'alarm_update', alarm: alarm(1, { x_m: 99, y_m: 'north' }) });
  assert.deepEqual([a.x, a.y], [20.6, 15.0]);
  // A level or threshold missing from the frame is not wiped.
  a = s.applyAlarmUpdate({ type: 'alarm_update', alarm: { ...alarm(1), level: undefined, threshold: null } });
  assert.equal(a.level, 'A2');
  assert.equal(a.threshold, 20);
});

test('alarm_update for an alarm not held, or malformed, changes nothing', () => {
  const s = connected({ alarms: [alarm(1)] });
  const before = observable(s);
  for (const m of [{ type: 'alarm_update' }, { type: 'alarm_update', alarm: 1 },
    { type: 'alarm_update', alarm: {} }, { type: 'alarm_update', alarm: alarm(2, { level: 'IDLH' }) },
    { type: 'alarm_update', alarm: alarm(null, { level: 'IDLH' }) }]) {
    assert.equal(s.applyAlarmUpdate(m), null, JSON.stringify(m));
  }
  assert.equal(observable(s), before);
});

test('the alarm list is bounded; the count says how many there were', () => {
  const s = connected();
  for (let i = 1; i <= ALARM_CAP + 5; i++) s.applyAlarm({ type: 'alarm', alarm: alarm(i) });
  assert.equal(s.alarms.length, ALARM_CAP);
  assert.equal(s.alarms[0].id, String(ALARM_CAP + 5));
  assert.equal(s.alarms.at(-1).id, '6');
  assert.equal(s.alarmsKnown, ALARM_CAP + 5);
  assert.equal(s.alarmsTotal(), ALARM_CAP + 5);
  // An alarm pushed out cannot be updated here any more.
  assert.equal(s.applyAlarmAck({ type: 'alarm_ack', alarm: alarm(1, { acked_by: 'oscar', acked_at: iso(T0) }) }), null);
});

test("the header's alarm count is the station's, never behind what this page has shown", () => {
  const s = connected({ alarms: [alarm(2), alarm(1)] });
  s.applyStats({ type: 'stats', server_time: iso(T0 + 2000), alarms_total: 5 }, T0 + 2000);
  assert.equal(s.alarmsTotal(), 5);
  // An alarm frame arrives before the next stats frame: 3 shown, the station said 5 earlier.
  s.applyAlarm({ type: 'alarm', alarm: alarm(3) });
  assert.equal(s.alarmsTotal(), 5);
  // The station's count lags this page's: take this page's.
  s.applyStats({ type: 'stats', server_time: iso(T0 + 4000), alarms_total: 1 }, T0 + 4000);
  assert.equal(s.alarmsTotal(), 3);
  // A stats frame without a usable count falls back to this page's.
  s.applyStats({ type: 'stats', server_time: iso(T0 + 6000), alarms_total: '9' }, T0 + 6000);
  assert.equal(s.alarmsTotal(), 3);
});

test('stats: the figures the header shows', () => {
  const s = connected();
  s.applyStats({
    type: 'stats', server_time: iso(T0 + 2000), status: 'degraded', uptime_s: 12.5, robots_connected: 1,
    live_clients: 1, messages_accepted: 1234, messages_rejected: 3, alarms_total: 4, storage_errors: 2,
    dropped_frames: 7, auth_failures: 0, commands_sent: 2, warnings_stored: 1, gas_readings_unplaced: 5,
    storage: { failing: true, alarms_unstored: 1, last_error: 'database or disk is full', last_error_at: iso(T0) },
  }, T0 + 2000);
  assert.equal(s.stats.status, 'degraded');
  assert.equal(s.stats.uptime, 12.5);
  assert.equal(s.stats.storageFailing, true);
  assert.equal(s.stats.storageLastError, 'database or disk is full');
  assert.equal(s.stats.alarmsUnstored, 1);
  assert.equal(s.stats.droppedFrames, 7);
  assert.equal(s.stats.readingsUnplaced, 5);
  // Only an explicit true is a failing database; a missing block is no figure, not a zero.
  s.applyStats({ type: 'stats', server_time: iso(T0 + 4000), storage: { failing: 'no' }, uptime_s: 'long' }, T0 + 4000);
  assert.equal(s.stats.storageFailing, false);
  assert.equal(s.stats.uptime, null);
  s.applyStats({ type: 'stats', server_time: iso(T0 + 6000) }, T0 + 6000);
  assert.equal(s.stats.alarmsUnstored, null);
  assert.equal(s.stats.storageLastError, null);
});

test("the station's clock: the largest offset of the last few samples, recovering from a step", () => {
  const s = new Store();
  // The browser is 5 s behind the station.
  s.applyHello(hello({ server_time: iso(T0) }), T0 - 5000);
  assert.equal(s.clockOffsetMs, 5000);
  assert.equal(s.stationNow(T0), T0 + 5000);
  // A stats frame that sat in the queue for 1.5 s looks like a smaller offset: ignored.
  s.applyStats({ type: 'stats', server_time: iso(T0 + 2000) }, T0 - 3000 + 1500);
  assert.equal(s.clockOffsetMs, 5000);
  // A frame with no usable time is no sample.
  s.applyStats({ type: 'stats', server_time: 'soon' }, T0);
  s.applyStats({ type: 'stats' }, T0);
  assert.equal(s.clockOffsetMs, 5000);
  // The browser's clock was set right (now 0 offset): within a few samples the estimate follows.
  for (let i = 1; i <= 10; i++) s.applyStats({ type: 'stats', server_time: iso(T0 + i * 2000) }, T0 + i * 2000);
  assert.equal(s.clockOffsetMs, 0);
});

test('commands: newest first by id, state changes in place, the POST answer never rolls one back', () => {
  const s = connected({ commands: [command(10), command(9, { state: 'done' })] });
  // By number: id 10 is newer than 9 (a string sort would say otherwise).
  assert.deepEqual(s.commands.map((c) => c.id), ['10', '9']);
  const c11 = s.applyCommand({ type: 'command', command: command(11, { state: 'sent', command: 'stop', args: null }) });
  assert.deepEqual(s.commands.map((c) => c.id), ['11', '10', '9']);
  assert.deepEqual(c11.args, {});
  s.applyCommand({ type: 'command', command: command(11, { state: 'accepted', command: 'stop' }) });
  assert.equal(s.command(11).state, 'accepted');
  assert.equal(s.command('11'), c11);
  assert.equal(s.commands.length, 3);
  // The 202 answer (state sent) arrives after the socket said accepted: keep accepted.
  assert.equal(s.addPostedCommand(command(11, { state: 'sent', command: 'stop' })).state, 'accepted');
  // The answer for a command the socket has not shown yet adds it.
  assert.equal(s.addPostedCommand(command(12, { state: 'sent' })).state, 'sent');
  assert.equal(s.commands[0].id, '12');
  assert.equal(s.commands[0].issuedBy, 'oscar');
  // A late frame for an old command goes to its place, not on top.
  s.applyCommand({ type: 'command', command: command(8, { state: 'timeout' }) });
  assert.deepEqual(s.commands.map((c) => c.id), ['12', '11', '10', '9', '8']);
});

test('commands are bounded, and malformed ones ignored', () => {
  const s = connected();
  for (let i = 1; i <= COMMAND_CAP + 50; i++) s.applyCommand({ type: 'command', command: command(i) });
  assert.equal(s.commands.length, COMMAND_CAP);
  assert.equal(s.commands[0].id, String(COMMAND_CAP + 50));
  assert.equal(s.command(1), null);
  const before = observable(s);
  for (const m of [{ type: 'command' }, { type: 'command', command: null }, { type: 'command', command: 'stop' },
    { type: 'command', command: command('300') }, { type: 'command', command: command(null) }]) {
    assert.equal(s.applyCommand(m), null, JSON.stringify(m));
  }
  assert.equal(s.addPostedCommand({ command: 'stop' }), null);
  assert.equal(observable(s), before);
});

test('missions: the latest per robot; the path drawn while it is under way', () => {
  const s = connected({ missions: [{ robot: 'ugv1', mode: 'goal', state: 'done', path: [] }] });
  assert.equal(s.missions.get('ugv1').state, 'done');
  assert.equal(missionActive(s.missions.get('ugv1')), false);
  const m = s.applyMission({
    type: 'mission',
    mission: {
      robot: 'ugv1', mode: 'explore', state: 'driving', message: '8 frontiers; heading for (16, 12)',
      planner: 'ellipse', goal: { x_m: 16.2, y_m: 12.4 }, path: [[1, 2], [3, 'x'], [5, 6], null],
      length_m: 14.2, remaining_m: 6.1, progress_pct: 57.0, eta_s: 15, command_id: 42, replans: 0,
      goals_reached: 3, frontiers: 8, started_by: 'op1', updated: iso(T0),
    },
  });
  assert.equal(s.missions.get('ugv1'), m);
  assert.deepEqual(m.goal, { x: 16.2, y: 12.4 });
  assert.deepEqual(m.path, [1, 2, 5, 6]);
  assert.equal(m.commandId, '42');
  assert.equal(missionActive(m), true);
  for (const state of ['planning', 'waiting']) assert.equal(missionActive({ ...m, state }), true);
  for (const state of ['done', 'failed', 'stopped', '']) assert.equal(missionActive({ ...m, state }), false);
  assert.equal(missionActive(null), false);
  // Not a mission: nothing replaced.
  for (const bad of [null, 'explore', { state: 'driving' }, { robot: '', state: 'driving' }, { robot: 7 }]) {
    assert.equal(s.applyMission({ type: 'mission', mission: bad }), null);
    assert.equal(cleanMission(bad), null);
  }
  assert.equal(s.missions.get('ugv1'), m);
  assert.equal(cleanMission({ robot: 'ugv2', goal: { x_m: 1 } }).goal, null);
});

test('planning: a new version only once', () => {
  const s = connected();
  assert.equal(s.planningVersion, 7);
  assert.equal(s.applyPlanning({ type: 'planning', version: 7 }), false);
  assert.equal(s.applyPlanning({ type: 'planning', version: 8, objects: 21 }), true);
  assert.equal(s.planningVersion, 8);
  assert.equal(s.applyPlanning({ type: 'planning', version: '9' }), false);
  assert.equal(s.applyPlanning({ type: 'planning' }), false);
  assert.equal(s.planningVersion, 8);
  assert.equal(connected({ planning_version: null }).planningVersion, null);
});

test('resync: a fresh hello discards the state, the snapshot brings it back without duplicates', () => {
  const s = connected({ alarms: [alarm(1)], commands: [command(5)] });
  s.applyRobot({ type: 'robot', robot: robot('ugv1'), trail: [[1.5, 0]] });
  s.applyGas(gas('ugv1', 'H2S', 12, T0 + 1000));
  s.applyAlarm({ type: 'alarm', alarm: alarm(2) });
  const colour = s.robots.get('ugv1').colour;
  // The station dropped frames for this client: hello again, mid-connection.
  s.applyHello(hello({ server_time: iso(T0 + 10000) }), T0 + 10000);
  assert.equal(s.robots.size, 0);
  assert.deepEqual(s.alarms, []);
  assert.deepEqual(s.commands, []);
  assert.equal(s.gas.size, 0);
  assert.deepEqual(s.readingPoints, []);
  assert.equal(s.missions.size, 0);
  assert.equal(s.planningVersion, null);
  assert.equal(s.stats, null);
  assert.equal(s.alarmsTotal(), 0);
  // The whole state again: ugv2 has gone from the station's list, the trail is the station's.
  s.applySnapshot({
    type: 'snapshot', robots: [robot('ugv1')], alarms: [alarm(2), alarm(1)], commands: [command(5)],
    trajectories: { ugv1: [[0, 0], [0.5, 0], [1, 0], [1.5, 0]] }, missions: [], planning_version: 8,
  });
  assert.deepEqual(s.sortedRobots().map((r) => r.id), ['ugv1']);
  assert.deepEqual(s.robots.get('ugv1').trail, [0, 0, 0.5, 0, 1, 0, 1.5, 0]);
  assert.equal(s.robots.get('ugv1').colour, colour);
  assert.deepEqual(s.alarms.map((a) => a.id), ['2', '1']);
  assert.equal(s.alarmsKnown, 2);
  assert.deepEqual(s.commands.map((c) => c.id), ['5']);
  assert.equal(s.planningVersion, 8);
  // An alarm frame for one the snapshot brought is a duplicate.
  assert.equal(s.applyAlarm({ type: 'alarm', alarm: alarm(2) }), null);
});

test('a snapshot with malformed parts keeps the good ones', () => {
  const s = new Store();
  s.applyHello(hello(), T0);
  s.applySnapshot({
    type: 'snapshot',
    robots: [null, 'ugv9', { id: 5 }, { id: '' }, robot('ugv1', { gas: { CH4: { value: 'high' }, H2S: null } })],
    alarms: [null, 'alarm', alarm(1)],
    commands: [null, { id: 'x' }, command(3)],
    trajectories: { ugv1: 'none', '': [[1, 1]] },
    missions: [null, { robot: 'ugv1', state: 'driving' }],
    planning_version: '7',
  });
  assert.deepEqual([...s.robots.keys()], ['ugv1']);
  assert.deepEqual(s.robots.get('ugv1').gas, {});
  assert.deepEqual(s.robots.get('ugv1').trail, []);
  assert.deepEqual(s.alarms.map((a) => a.id), ['1']);
  assert.deepEqual(s.commands.map((c) => c.id), ['3']);
  assert.deepEqual([...s.missions.keys()], ['ugv1']);
  assert.equal(s.planningVersion, null);
  // Nothing at all: an empty, usable state.
  const t = new Store();
  t.applyHello(hello(), T0);
  t.applySnapshot({ type: 'snapshot' });
  assert.equal(t.robots.size, 0);
  assert.deepEqual(t.alarms, []);
  assert.equal(t.applyGas(gas('ugv1', 'CH4', 0.4, T0)), true);
});
