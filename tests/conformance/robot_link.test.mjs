// Conformance of the station to the robot link as docs/robot-link.md (protocol 1, revision
// 2026-12-24) and docs/api.md describe it, tested with a robot written from those documents alone
// (tests/conformance/robot.mjs) against real station processes. The documents are the contract: an
// assertion here quotes the section it comes from, and a failure is a disagreement between the
// station and the document (or a part of the document not built yet).
//
// Run: CANARY_BIN_DIR=$PWD/build/bin CANARY_SOURCE_DIR=$PWD node --test tests/conformance/robot_link.test.mjs
// (ctest: conformance.robot_link). CANARY_KEEP_TEST_DIRS=1 keeps the stations' directories.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { performance } from 'node:perf_hooks';
import { loadSchemas, validateFrame } from '../schema/robot_link_schema.mjs';
import WebSocket from 'ws';
import { Robot, encodeBinary, nowS } from './robot.mjs';
import {
  Station, cli, sourceDir, sleep, waitFor, splitFlags, median, maxInWindow, poseAlong,
} from './support.mjs';

loadSchemas(join(sourceDir, 'docs/schema/robot-link'));

// Every frame of every robot, both directions, with what the test expects of it (test 10).
const recorder = [];
const stations = [];
const covered = []; // the summary printed at the end
const note = (line) => covered.push(line);

function newStation(name) {
  const s = new Station(name);
  stations.push(s);
  return s;
}

// One station for every subtest that does not stop it or fill its robot table.
const shared = newStation('shared');

before(async () => {
  await shared.createUsers();
  await shared.start();
});

after(async () => {
  for (const s of stations) {
    await s.stop();
    s.cleanup();
  }
  console.log(`\n# robot link conformance: covered\n${covered.map((l) => `#  - ${l}`).join('\n')}`);
});

// Wraps a subtest body: on failure, keep the station's directory and show its log's tail.
function withLogs(station, fn) {
  return async (t) => {
    try {
      await fn(t);
    } catch (e) {
      station.failed = true;
      console.log(station.logTail(30));
      throw e;
    }
  };
}

async function makeRobot(station, id, opts = {}) {
  const token = await station.provision(id, opts.kind ?? 'ugv');
  return new Robot({ url: station.robotUrl, id, token, recorder, ...opts });
}

async function connected(station, id, opts = {}) {
  const r = await makeRobot(station, id, opts);
  const { welcome, error, close } = await r.connect();
  assert.ok(welcome, `${id} is welcomed (§ 3.3); got ${JSON.stringify(error ?? close)}`);
  return r;
}

const shorten = (text) => (text.length > 400 ? `${text.slice(0, 400)}… (${text.length} bytes)` : text);

// Robot warnings (§ 5.11) used as probes: each carries a value no other warning has, so the alarm
// it must become can be found in GET /api/alarms.
let warningCounter = 0;
const uniqueWarningValue = () => 100 + ++warningCounter;
function warningData(value, { sensor_id = 'c1', gas = 'CO', unit = 'ppm', x = 1.5, y = 2.5 } = {}) {
  return { sensor_id, gas, value, unit, level: 'A1', threshold: 35, x_m: x, y_m: y };
}

// Sends a warning numbered `seq` and checks § 3.7's promise for it: it is acknowledged (by an ack
// of exactly `seq`: an ack above it would mean the station had decided a higher seq it never
// accepted) and stored as an alarm with source "robot".
async function warningIsStored(station, robot, seq, warn = {}, why = '') {
  const value = uniqueWarningValue();
  const frame = robot.sendFrame(robot.envelope('warning', warningData(value, warn), { seq }));
  const ctx = `${why}\nsent ${JSON.stringify(frame)}`;
  await robot.waitAck(seq, 3000).catch(() => assert.fail(`the warning is acknowledged (§ 3.7); last ack ${robot.maxAck}\n${ctx}`));
  assert.equal(robot.maxAck, seq, `the ack covers the warning and nothing above it (§ 3.7: a refused frame that is not decided moves nothing)\n${ctx}\nacks: ${JSON.stringify(robot.acks.slice(-3).map((a) => a.seq))}`);
  const alarms = await station.robotAlarms(robot.id);
  assert.ok(alarms.some((a) => a.value === value && a.source === 'robot' && a.sensor_id === frame.data.sensor_id),
    `the warning is stored as an alarm with source "robot" (§ 5.11), not dropped as a resend (§ 3.7)\n${ctx}\nalarms of ${robot.id}: ${JSON.stringify(alarms.slice(0, 3))}`);
}

// § 8 for one refused frame. send(S) sends it (numbered S = last decided + 10 where it carries a
// seq) and returns what went over the wire. Checks the error frame's code, its seq (errorSeq: a
// number, null, a list of values where the document leaves it open, or by default S if the frame
// carries a readable seq, else null), the message, and whether the frame was decided (§ 3.7, the
// table's last column): decided, an ack covering S follows on its own; not decided, a warning
// numbered below S (above the last decided seq) is stored and acknowledged ("hazard 2").
async function expectRefusal(station, robot, { code, send, carriesSeq = true, errorSeq, decided,
  messageIncludes = [], warn = {} }) {
  const D = robot.maxAck;
  const S = D + 10;
  const from = robot.received.length;
  const sent = send(S);
  const shown = shorten(typeof sent === 'string' ? sent : Buffer.isBuffer(sent)
    ? `binary ${sent.length} bytes: ${JSON.stringify(sent.subarray(0, 160).toString('latin1'))}` : JSON.stringify(sent));
  let err;
  try {
    err = await robot.nextError(from, 4000);
  } catch {
    const got = robot.received.slice(from).map((f) => f.text).join('\n');
    assert.fail(`sent ${shown}\nexpected an error frame "${code}" (§ 8); received: ${got || '(nothing)'}` +
      `${robot.isOpen ? '' : `\nlink closed: ${JSON.stringify(robot.closes.at(-1))}`}`);
  }
  const ctx = `sent ${shown}\nreceived ${JSON.stringify(err)}`;
  assert.equal(err.code, code, `error code (§ 8)\n${ctx}`);
  const expected = errorSeq === undefined ? (carriesSeq ? S : null) : typeof errorSeq === 'function' ? errorSeq(S) : errorSeq;
  if (Array.isArray(expected)) {
    console.log(`# ${code}: the document leaves the seq open (${JSON.stringify(expected)}); the station named ${JSON.stringify(err.seq)} for ${shown.slice(0, 80)}`);
    assert.ok(expected.includes(err.seq), `error seq one of ${JSON.stringify(expected)} (§ 8)\n${ctx}`);
  } else {
    assert.equal(err.seq, expected, `error seq (§ 8: the frame's seq whenever it could be read, else null)\n${ctx}`);
  }
  for (const m of messageIncludes) assert.ok(err.message.includes(m), `the message names ${m} (§ 2, § 8)\n${ctx}`);
  if (decided) {
    await robot.waitAck(S, 2500).catch(() => assert.fail(
      `the refused frame is decided (§ 3.7, § 8), so an ack covering seq ${S} follows; last ack ${robot.maxAck}\n${ctx}`));
  } else {
    const W = carriesSeq ? S - 1 : D + 1;
    await warningIsStored(station, robot, W, warn,
      `not decided (§ 3.7, § 8): a warning numbered ${W}, below the refused frame's ${carriesSeq ? S : '(unreadable) seq'} and above the last decided ${D}, must be stored\nrefused frame: ${ctx}`);
  }
  robot.nextSeq = Math.max(robot.nextSeq, S + 1);
  return err;
}

const gasText = (robot, S, value = '1.5', extra = '') =>
  `{"v":1,"type":"gas","robot":"${robot.id}","seq":${S},"stamp":${nowS()},"data":{"sensor_id":"c1","gas":"CO","value":${value},"unit":"ppm"${extra}}}`;

// --------------------------------------------------------------------------------------------

test('1. handshake and session (§ 3.1-3.6, § 5.1)', { timeout: 60000 }, withLogs(shared, async (t) => {
  await t.test('welcome fields, time_sync answered, last_seq, one session per robot', async () => {
    const r = await makeRobot(shared, 'h1', { sensors: [{ id: 'laser0', type: 'laser' }, { id: 'c1', type: 'gas', gas: 'CO', unit: 'ppm' }] });
    const from = r.received.length;
    const sentAt = nowS();
    const { welcome, error } = await r.connect();
    assert.ok(welcome, `welcomed: ${JSON.stringify(error)}`);
    // § 3.3: {"v":1,"type":"welcome","station":"canary","version":"0.3.0","protocol":1,"robot":…,"last_seq":N,"server_time":T}
    assert.equal(welcome.v, 1);
    assert.equal(welcome.station, 'canary');
    assert.match(welcome.version, /^\d+\.\d+\.\d+/);
    assert.equal(welcome.protocol, 1);
    assert.equal(welcome.robot, 'h1');
    assert.equal(welcome.last_seq, 0, '§ 3.3: 0 for a boot the station does not know');
    assert.ok(Math.abs(welcome.server_time - sentAt) < 5, `server_time is the station clock: ${welcome.server_time} vs ${sentAt}`);
    // § 3.6: after the welcome the station sends time_sync; the robot answers.
    const sync = await r.waitFor((f) => f.frame?.type === 'time_sync', { from, timeoutMs: 3000, what: 'time_sync after welcome' });
    assert.ok(Math.abs(sync.frame.t1 - nowS()) < 5, 't1 is the station clock');
    assert.ok(r.sent.some((s) => s.type === 'time_reply'), 'the robot answered with time_reply');
    const state = await waitFor(async () => {
      const x = await shared.robot('h1');
      return x && typeof x.clock_offset_s === 'number' ? x : null;
    }, 4000, 'clock_offset_s in /api/robots after a time_reply (§ 3.6)');
    assert.ok(Math.abs(state.clock_offset_s) < 1, `clock offset of a robot on the same host: ${state.clock_offset_s}`);
    assert.equal(typeof state.rtt_s, 'number');
    assert.equal(state.connected, true);

    // § 3.3: last_seq is the highest decided seq of this boot; § 3.4: a new hello replaces the link.
    const g = r.send('gas', { sensor_id: 'c1', gas: 'CO', value: 2, unit: 'ppm', odometry_pose: { x_m: 1, y_m: 1 } });
    await r.waitAck(g.seq);
    const again = new Robot({ url: shared.robotUrl, id: 'h1', token: r.token, bootId: r.bootId, recorder });
    const oldLink = r.ws;
    const oldClosed = r.waitClose(oldLink);
    const second = await again.connect();
    assert.ok(second.welcome, `second link welcomed: ${JSON.stringify(second.error)}`);
    assert.equal(second.welcome.last_seq, g.seq, '§ 3.3: last_seq is the highest seq of this boot the station decided');
    const closed = await oldClosed;
    assert.equal(closed.code, 1008, `§ 3.4: the older link is closed with 1008: ${JSON.stringify(closed)}`);
    assert.match(closed.reason, /replaced/i, '§ 3.4: "replaced by a newer connection"');
    await again.close();
    // § 3.5: a new boot id starts from 0.
    const reboot = new Robot({ url: shared.robotUrl, id: 'h1', token: r.token, bootId: `${r.bootId}-2`, recorder });
    const third = await reboot.connect();
    assert.equal(third.welcome?.last_seq, 0, `§ 3.3: a new boot id is a boot the station does not know: ${JSON.stringify(third)}`);
    await reboot.close();
    note('handshake: welcome fields, time_sync/time_reply and the clock estimate, last_seq per boot, 1008 for a replaced link');
  });

  await t.test('an upgrade with an Origin header is refused with HTTP 403 (§ 1)', async () => {
    const ws = new WebSocket(`${shared.robotUrl}/robot`, { origin: shared.httpUrl });
    const status = await new Promise((resolve) => {
      ws.on('unexpected-response', (req, res) => { resolve(res.statusCode); req.destroy(); });
      ws.on('open', () => { resolve('open'); ws.terminate(); });
      ws.on('error', (e) => resolve(`error ${e.message}`));
    });
    assert.equal(status, 403, `§ 1: a connection that carries an Origin is a web page and gets HTTP 403; got ${status}`);
    note('an upgrade with Origin: 403');
  });

  await t.test('rotating a token keeps the open link and stops the next connection with the old one (§ 3.2)', async () => {
    const r = await connected(shared, 'rot1');
    const oldToken = r.token;
    const rot = await shared.request('POST', '/api/robots', { body: { id: 'rot1', rotate: true }, as: 'admin' });
    assert.ok(rot.status >= 200 && rot.status < 300 && rot.json?.token, `POST /api/robots rotate: ${rot.status} ${rot.text}`);
    assert.notEqual(rot.json.token, oldToken);
    const g = r.send('gas', { sensor_id: 'c1', gas: 'CO', value: 1, unit: 'ppm', odometry_pose: { x_m: 1, y_m: 1 } });
    await r.waitAck(g.seq, 3000).catch(() => assert.fail('§ 3.2: rotating does not close a link opened with the old token'));
    assert.ok(r.isOpen, 'the old link is still open');
    await r.close();
    const stale = new Robot({ url: shared.robotUrl, id: 'rot1', token: oldToken, recorder });
    const a = await stale.connect({ expect: 'session' });
    assert.equal(a.error?.code, 'auth_failed', `§ 3.2: the old token stops the next connection: ${JSON.stringify(a)}`);
    await stale.waitClose();
    const fresh = new Robot({ url: shared.robotUrl, id: 'rot1', token: rot.json.token, bootId: r.bootId, recorder });
    const b = await fresh.connect();
    assert.ok(b.welcome, `the new token is welcomed: ${JSON.stringify(b)}`);
    await fresh.close();
    note('token rotation: the open link stays, the old token is refused next time');
  });

  await t.test('a hello with seq 5 is refused (bad_envelope, seq 5); a good one follows (§ 2)', async () => {
    const r = await makeRobot(shared, 'h5');
    await r.open();
    const from = r.received.length;
    const hello = r.helloFrame({ seq: 5 });
    r.sendFrame(hello, { expect: 'invalid' });
    const err = await r.nextError(from);
    const ctx = `sent a hello with "seq":5\nreceived ${JSON.stringify(err)}`;
    assert.equal(err.code, 'bad_envelope', `§ 2: the unsequenced hello carries exactly 0\n${ctx}`);
    assert.equal(err.seq, 5, ctx);
    const { welcome } = await r.hello();
    assert.ok(welcome, `a good hello on the same link is welcomed\n${ctx}`);
    assert.equal(welcome.last_seq, 0, 'nothing decided');
    await r.close();
  });

  await t.test('a hello with 65 sensors is refused (bad_field, sensors ≤ 64); a good one follows (§ 5.1)', async () => {
    const r = await makeRobot(shared, 'h65');
    await r.open();
    const from = r.received.length;
    const hello = r.helloFrame({}, { sensors: Array.from({ length: 65 }, (_, i) => ({ id: `s${i}`, type: 'gas', gas: 'CO', unit: 'ppm' })) });
    r.sendFrame(hello, { expect: 'invalid' });
    const err = await r.nextError(from);
    const ctx = `sent a hello with 65 sensors\nreceived ${JSON.stringify(err)}`;
    assert.equal(err.code, 'bad_field', ctx);
    assert.ok(err.message.includes('data.sensors'), `the message names data.sensors\n${ctx}`);
    assert.equal(err.seq, 0, ctx);
    const { welcome } = await r.hello();
    assert.ok(welcome, `a good hello on the same link is welcomed\n${ctx}`);
    await r.close();
  });

  await t.test('a hello without sensors is welcomed (§ 5.1)', async () => {
    const r = await makeRobot(shared, 'h2'); // sensors undefined: the field is left out
    const hello = r.helloFrame();
    assert.equal('sensors' in hello.data, false);
    const { welcome, error } = await r.connect({ hello });
    assert.ok(welcome, `§ 5.1: sensors is optional, absent means none; sent ${JSON.stringify({ ...hello, data: { ...hello.data, token: '…' } })}, got ${JSON.stringify(error)}`);
    await r.close();
    note('hello without sensors');
  });

  await t.test('a sensor of an unknown type: listed unsupported, its data refused by name (§ 5.1)', async () => {
    const r = await makeRobot(shared, 'h3', { sensors: [{ id: 'radar0', type: 'radar' }, { id: 'c1', type: 'gas', gas: 'CO', unit: 'ppm' }] });
    const { welcome, error } = await r.connect();
    assert.ok(welcome, `§ 5.1: an unknown sensor type does not stop the hello; got ${JSON.stringify(error)}`);
    const state = await shared.robot('h3');
    const radar = state?.declared_sensors?.find((s) => s.id === 'radar0');
    assert.ok(radar, `declared_sensors lists radar0: ${JSON.stringify(state?.declared_sensors)}`);
    assert.equal(radar.type, 'radar');
    assert.equal(radar.supported, false, `radar0 is "supported": false: ${JSON.stringify(radar)}`);
    assert.equal(state.declared_sensors.find((s) => s.id === 'c1')?.supported, true, 'a gas sensor is supported');
    const err = await expectRefusal(shared, r, {
      code: 'unknown_type', decided: false, messageIncludes: ['radar0'],
      send: (S) => r.sendFrame({ v: 1, type: 'radar_scan', robot: 'h3', seq: S, stamp: nowS(), data: { sensor_id: 'radar0', ranges_m: [1, 2, 3] } }, { expect: 'invalid' }),
    });
    assert.match(err.message, /radar/, 'the message says the sensor type');
    await r.close();
    note('unknown sensor type: welcomed, declared_sensors supported:false, radar_scan refused naming radar0');
  });
}));

// --------------------------------------------------------------------------------------------

test('2. every message type of §§ 5-6 is accepted and acknowledged, with its effects', { timeout: 60000 }, withLogs(shared, async () => {
  const id = 'all1';
  const r = await connected(shared, id, {
    sensors: [
      { id: 'laser0', type: 'laser' }, { id: 'cam0', type: 'camera' }, { id: 'depth0', type: 'depth' },
      { id: 'gps0', type: 'gps' }, { id: 'imu0', type: 'imu' }, { id: 'compass0', type: 'compass' },
      { id: 'odom0', type: 'odometry' },
      { id: 'gas0', type: 'gas', gas: 'CO', unit: 'ppm', sensor_kind: 'electrochemical' },
    ],
  });
  const from = r.received.length;
  const pose = { x_m: 3.25, y_m: 1.5, z_m: 0, yaw_rad: 0.3 };
  const sent = {};
  sent.odometry = r.send('odometry', { ...pose, linear_mps: 0, angular_radps: 0 });
  sent.status = r.send('status', { battery_pct: 87.5, battery_v: 24.2, link_quality_pct: 91, mode: 'autonomous', faults: [] });
  sent.heading = r.send('heading', { yaw_rad: 0.3 });
  sent.imu = r.send('imu', { orientation_xyzw: [0, 0, Math.sin(0.15), Math.cos(0.15)], angular_velocity_radps: [0, 0, 0.02], linear_acceleration_mps2: [0, 0, 9.81] });
  sent.gps = r.send('gps', { status: 0, lat_deg: 50.92965, lon_deg: 13.34005, alt_m: 401.5, position_covariance_m2: [4, 0, 0, 0, 4, 0, 0, 0, 9], covariance_type: 2 });
  const n = 181;
  sent.laser_scan = r.send('laser_scan', {
    sensor_id: 'laser0', angle_min_rad: -Math.PI / 2, angle_max_rad: Math.PI / 2, angle_increment_rad: Math.PI / (n - 1),
    time_increment_s: 0, scan_time_s: 0.1, range_min_m: 0.1, range_max_m: 30,
    ranges_m: Array.from({ length: n }, (_, i) => (i % 37 === 0 ? null : 4 + 0.5 * Math.sin(i / 9))), intensities: [],
  });
  sent.gas = r.send('gas', { sensor_id: 'gas0', gas: 'CO', value: 3.5, unit: 'ppm', sensor_kind: 'electrochemical',
    raw: { value: 12.5, unit: 'nA', temperature_c: 21.5, humidity_pct: 40, uptime_s: 900 }, odometry_pose: { ...pose } });
  const warnValue = uniqueWarningValue();
  sent.warning = r.send('warning', { ...warningData(warnValue, { sensor_id: 'gas0', x: pose.x_m, y: pose.y_m }), z_m: 0, odometry_pose: { ...pose } });
  sent.heartbeat = r.send('heartbeat', { uptime_s: 12 });
  // § 2: unknown fields are ignored, in the envelope and in the payload.
  sent.unknown_fields = r.sendFrame({ ...r.envelope('status', { battery_pct: 87.5, mode: 'autonomous', vendor_mode: 'eco', vendor: { a: [1, 2] } }), trace_id: 'abc-123', v1_extension: { x: 1 } });
  // § 6.1: the simulator's rig, 640 × 480 mono8: left then right image.
  const w = 640;
  const h = 480;
  const blob = Buffer.alloc(2 * w * h);
  let s = 12345;
  for (let i = 0; i < blob.length; i++) { s = (s * 1103515245 + 12345) & 0x7fffffff; blob[i] = ((i % w) ^ (Math.floor(i / w) % h)) & 0xf0 | (s >> 27); }
  sent.stereo_frame = r.sendBinary('stereo_frame', { camera_id: 'cam0', calibration: 'canary-sim-stereo-v1', encoding: 'mono8',
    width: w, height: h, left_bytes: w * h, right_bytes: w * h }, blob);
  // § 6.2: 64 points, xyz float32 little-endian, in the base frame.
  const points = 64;
  const cloud = Buffer.alloc(points * 12);
  for (let i = 0; i < points; i++) {
    cloud.writeFloatLE(1 + (i % 8) * 0.25, i * 12);
    cloud.writeFloatLE(-1 + Math.floor(i / 8) * 0.25, i * 12 + 4);
    cloud.writeFloatLE(0.5, i * 12 + 8);
  }
  sent.point_cloud = r.sendBinary('point_cloud', { sensor_id: 'depth0', frame: 'base', fields: 'xyz', points }, cloud);

  // command_state answering a real operator command (§ 7.1): the robot answers accepted, running, done.
  const post = await shared.request('POST', `/api/robots/${id}/commands`, { body: { command: 'go_to_pose', args: { x_m: 4, y_m: 2 } } });
  assert.equal(post.status, 202, `POST /api/robots/${id}/commands: ${post.text}`);
  const commandId = String(post.json.command.id);
  const cmd = await r.waitFor((f) => f.frame?.type === 'command', { from, timeoutMs: 5000, what: 'the command frame' });
  assert.equal(String(cmd.frame.command_id), commandId, '§ 7.1 / live-protocol: the command id is the database id');
  assert.equal(cmd.frame.command, 'go_to_pose');
  await waitFor(() => r.commands.get(cmd.frame.command_id) === 'done', 3000, 'the robot to finish the command');
  await r.drainOutbox(5000);
  const lastSeq = Math.max(...r.sent.filter((x) => x.seq > 0).map((x) => x.seq));
  await r.waitAck(lastSeq, 5000).catch(() => assert.fail(`every sequenced message is acknowledged (§ 3.7): sent up to ${lastSeq}, ack ${r.maxAck}`));
  // A time_sync comes every 5 s (§ 3.6): the automatic reply is the time_reply of this robot.
  await r.waitFor(() => r.sent.some((x) => x.type === 'time_reply'), { timeoutMs: 7000, what: 'a time_reply' });
  await sleep(300);
  const errors = r.received.slice(from).filter((f) => f.frame?.type === 'error');
  assert.deepEqual(errors.map((e) => e.text), [], 'no message was refused');

  const st = await waitFor(async () => {
    const x = await shared.robot(id);
    return x?.pose && x.status && x.imu && x.gps && x.stereo_frames >= 1 && x.point_clouds >= 1 ? x : null;
  }, 5000, `${id}'s state in /api/robots`).catch(async (e) => assert.fail(`${e.message}: ${JSON.stringify(await shared.robot(id))}`));
  const ctx = JSON.stringify(st);
  // Odometry and heading agree and the laser scan is the first: the pose is the odometry.
  assert.ok(Math.hypot(st.pose.x_m - pose.x_m, st.pose.y_m - pose.y_m) < 0.1, `pose follows the odometry: ${ctx}`);
  assert.ok(Math.abs(st.pose.yaw_rad - pose.yaw_rad) < 0.05, `yaw follows the odometry: ${ctx}`);
  assert.equal(st.status.mode, 'autonomous');
  assert.equal(st.status.battery_pct, 87.5);
  assert.ok(Math.abs(st.heading_rad - 0.3) < 0.01, `heading_rad: ${st.heading_rad}`);
  assert.deepEqual(st.imu.angular_velocity_radps, [0, 0, 0.02]);
  assert.ok(Math.abs(st.gps.lat_deg - 50.92965) < 1e-6 && Math.abs(st.gps.lon_deg - 13.34005) < 1e-6, `gps: ${JSON.stringify(st.gps)}`);
  assert.equal(st.gas?.CO?.value, 3.5, `gas: ${JSON.stringify(st.gas)}`);
  assert.equal(st.stereo_frames, 1);
  assert.equal(st.point_clouds, 1);
  assert.ok(st.bulk_bytes >= blob.length + cloud.length, `bulk_bytes ${st.bulk_bytes}`);
  assert.ok(st.warnings >= 1, `warnings ${st.warnings}`);
  assert.equal(st.messages_rejected, 0, `messages_rejected: ${JSON.stringify(st.rejected_by_code)}`);
  assert.ok(st.declared_sensors?.every((x) => x.supported === true), `every declared sensor supported: ${JSON.stringify(st.declared_sensors)}`);
  const alarms = await shared.robotAlarms(id);
  assert.ok(alarms.some((a) => a.value === warnValue && a.source === 'robot' && a.level === 'A1'), `the warning is an alarm: ${JSON.stringify(alarms)}`);
  const commands = await shared.getJson(`/api/commands?robot=${id}&limit=10`);
  const c = commands.commands.find((x) => String(x.id) === commandId);
  assert.equal(c?.state, 'done', `the command's state follows command_state: ${JSON.stringify(c)}`);
  const readings = await shared.readings(id);
  assert.equal(readings.rows.filter((x) => x.sensor_id === 'gas0').length, 1, 'the gas reading is in the readings export once');
  await r.close();
  note(`every message type: ${Object.keys(sent).join(', ')}, command_state, time_reply accepted and acknowledged; effects in /api/robots, /api/alarms, /api/commands, the readings export`);
}));

test('2b. commands: resent after a reconnect, answered, and the HTTP answers of § 7.1', { timeout: 30000 }, withLogs(shared, async () => {
  const id = 'cmd1';
  const r = await connected(shared, id, { commandHandler: 'none' });
  const h0 = await shared.health();
  const post = await shared.request('POST', `/api/robots/${id}/commands`, { body: { command: 'follow_path', args: { path: [[1, 1], [2, 1], [2, 2]] } } });
  assert.equal(post.status, 202, post.text);
  const commandId = String(post.json.command.id);
  const first = await r.waitFor((f) => f.frame?.type === 'command' && String(f.frame.command_id) === commandId, { timeoutMs: 5000, what: 'the command' });
  // The robot does not answer, and its link drops: the station resends the command (under 60 s old).
  await r.reset();
  r.commandHandler = 'auto';
  const from = r.received.length;
  assert.ok((await r.connect()).welcome);
  const again = await r.waitFor((f) => f.frame?.type === 'command' && String(f.frame.command_id) === commandId, { from, timeoutMs: 5000, what: 'the command resent after the reconnect' })
    .catch(() => assert.fail(`§ 7.1: a command still unanswered after a reconnect is resent if under 60 s old; first sent ${first.text}, nothing after the reconnect`));
  assert.deepEqual(again.frame.args, first.frame.args, 'the same command');
  await waitFor(() => r.commands.get(again.frame.command_id) === 'done', 3000, 'the robot to finish the command');
  await r.drainOutbox();
  const c = await waitFor(async () => {
    const list = await shared.getJson(`/api/commands?robot=${id}&limit=5`);
    const x = list.commands.find((y) => String(y.id) === commandId);
    return x?.state === 'done' ? x : null;
  }, 3000, 'the command to be done in /api/commands').catch(async (e) => assert.fail(`${e.message}: ${JSON.stringify(await shared.getJson(`/api/commands?robot=${id}&limit=5`))}`));
  assert.equal(c.state, 'done');
  const h1 = await shared.health();
  assert.ok(h1.commands_sent - h0.commands_sent >= 2, `commands_sent counts the resend: ${h0.commands_sent} -> ${h1.commands_sent}`);
  const bad = await shared.request('POST', `/api/robots/${id}/commands`, { body: { command: 'go_to_pose', args: { x_m: 'far' } } });
  assert.equal(bad.status, 400, `§ 7.1: 400 bad arguments: ${bad.status} ${bad.text}`);
  await r.close();
  await sleep(200);
  const down = await shared.request('POST', `/api/robots/${id}/commands`, { body: { command: 'stop' } });
  assert.equal(down.status, 409, `§ 7.1: 409 robot not connected: ${down.status} ${down.text}`);
  const unknown = await shared.request('POST', '/api/robots/no_such_robot/commands', { body: { command: 'stop' } });
  assert.equal(unknown.status, 404, `§ 7.1: 404 unknown robot: ${unknown.status} ${unknown.text}`);
  note('commands: resent after a reconnect, answered accepted/running/done, 400/404/409');
}));

// --------------------------------------------------------------------------------------------

test('3. every error code of § 8, with its seq and whether it decides', { timeout: 120000 }, withLogs(shared, async (t) => {
  const E = await connected(shared, 'err1', { sensors: [{ id: 'c1', type: 'gas', gas: 'CO', unit: 'ppm' }] });
  const codesSeen = new Set();
  // § 3.1: a link that says nothing is closed (1008) 10-12 s after connecting; checked at the end.
  const quiet = new Robot({ url: shared.robotUrl, id: 'quiet1', token: 'x'.repeat(64), recorder, autoHeartbeat: false });
  await quiet.open();
  const silent = { openedAt: performance.now() };
  silent.closed = quiet.waitClose(quiet.ws, 30000).then((c) => ({ ...c, at: performance.now() }),
    (e) => ({ code: null, error: e.message, at: performance.now() }));
  const refuse = async (opts) => { const e = await expectRefusal(shared, E, opts); codesSeen.add(e.code); return e; };

  await t.test('too_large: a text frame over 256 KiB', async () => {
    // § 8: a frame refused before it is parsed (too_large) has no seq in its error.
    await refuse({ code: 'too_large', decided: false, errorSeq: null,
      send: (S) => { const text = gasText(E, S, '1.5', `,"pad":"${'x'.repeat(300 * 1024)}"`); E.sendRaw(text, { expect: 'invalid' }); return text; } });
  });

  await t.test('bad_json: not JSON, and JSON that is not an object', async () => {
    await refuse({ code: 'bad_json', decided: false, carriesSeq: true, errorSeq: null,
      send: (S) => { const text = `{"v":1,"type":"warning","robot":"err1","seq":${S},`; E.sendRaw(text); return text; } });
    await refuse({ code: 'bad_json', decided: false, carriesSeq: false, send: () => { E.sendRaw('[1,2]'); return '[1,2]'; } });
    await refuse({ code: 'bad_json', decided: false, carriesSeq: false, send: () => { E.sendRaw('{"v":1,'); return '{"v":1,'; } });
  });

  await t.test('bad_envelope: each envelope field', async (tt) => {
    const env = (S, over) => ({ v: 1, type: 'gas', robot: 'err1', seq: S, stamp: nowS(), data: { sensor_id: 'c1', gas: 'CO', value: 1, unit: 'ppm' }, ...over });
    const cases = [
      ['no data object', (S) => { const f = env(S); delete f.data; return f; }, {}],
      ['data not an object', (S) => env(S, { data: [1, 2] }), {}],
      ['stamp of 5e9 (beyond 2100)', (S) => env(S, { stamp: 5e9 }), { messageIncludes: ['stamp'] }],
      ['stamp 0', (S) => env(S, { stamp: 0 }), {}],
      ['no stamp', (S) => { const f = env(S); delete f.stamp; return f; }, {}],
      ['a bad robot id', (S) => env(S, { robot: 'err 1!' }), {}],
      ['no robot', (S) => { const f = env(S); delete f.robot; return f; }, {}],
      ['no type', (S) => { const f = env(S); delete f.type; return f; }, {}],
      ['seq 0 on a sequenced type', () => env(0), { errorSeq: 0, carriesSeq: false }],
      ['a seq on a heartbeat', (S) => ({ v: 1, type: 'heartbeat', robot: 'err1', seq: S, stamp: nowS(), data: {} }), {}],
      ['a seq on a time_reply', (S) => ({ v: 1, type: 'time_reply', robot: 'err1', seq: S, stamp: nowS(), data: { t1: nowS(), t2: nowS(), t3: nowS() } }), {}],
      ['seq as a string', (S) => env(String(S)), { errorSeq: null }],
      ['seq 1.5', () => env(1.5), { errorSeq: null, carriesSeq: false }],
      ['seq -1', () => env(-1), { errorSeq: null, carriesSeq: false }],
      ['a robot id of 33 characters', (S) => env(S, { robot: 'r'.repeat(33) }), {}],
      ['a negative stamp', (S) => env(S, { stamp: -5 }), {}],
      ['seq 2^53 (beyond 2^53-1)', () => env(2 ** 53), { errorSeq: null, carriesSeq: false }],
      ['no seq', () => { const f = env(0); delete f.seq; return f; }, { errorSeq: null, carriesSeq: false }],
    ];
    for (const [what, make, opts] of cases) {
      await tt.test(what, async () => {
        await refuse({ code: 'bad_envelope', decided: false, ...opts, send: (S) => E.sendFrame(make(S), { expect: 'invalid' }) });
      });
    }
    // § 2: NaN in an envelope field is refused naming the field, with the message's seq.
    await tt.test('stamp NaN', async () => {
      await refuse({ code: 'bad_envelope', decided: false, messageIncludes: ['stamp'],
        send: (S) => { const text = `{"v":1,"type":"gas","robot":"err1","seq":${S},"stamp":NaN,"data":{"sensor_id":"c1","gas":"CO","value":1,"unit":"ppm"}}`; E.sendRaw(text); return text; } });
    });
    await tt.test('seq 1e999', async () => {
      await refuse({ code: 'bad_envelope', decided: false, carriesSeq: false, errorSeq: null,
        send: () => { const text = `{"v":1,"type":"gas","robot":"err1","seq":1e999,"stamp":${nowS()},"data":{"sensor_id":"c1","gas":"CO","value":1,"unit":"ppm"}}`; E.sendRaw(text); return text; } });
    });
    await tt.test('seq Infinity', async () => {
      await refuse({ code: 'bad_envelope', decided: false, carriesSeq: false, errorSeq: null,
        send: () => { const text = `{"v":1,"type":"gas","robot":"err1","seq":Infinity,"stamp":${nowS()},"data":{"sensor_id":"c1","gas":"CO","value":1,"unit":"ppm"}}`; E.sendRaw(text); return text; } });
    });
  });

  await t.test('unsupported_version: v 2 after the welcome; the link stays open (§ 3.1)', async () => {
    await refuse({ code: 'unsupported_version', decided: false,
      send: (S) => E.sendFrame({ v: 2, type: 'gas', robot: 'err1', seq: S, stamp: nowS(), data: { sensor_id: 'c1', gas: 'CO', value: 1, unit: 'ppm' } }, { expect: 'invalid' }) });
    await refuse({ code: 'unsupported_version', decided: false,
      send: (S) => E.sendFrame({ v: 0, type: 'warning', robot: 'err1', seq: S, stamp: nowS(), data: warningData(55) }, { expect: 'invalid' }) });
    // "a following good message is accepted": the warning of expectRefusal, plus a gas reading.
    const g = E.send('gas', { sensor_id: 'c1', gas: 'CO', value: 1, unit: 'ppm', odometry_pose: { x_m: 1, y_m: 1 } });
    await E.waitAck(g.seq);
  });

  await t.test('unsupported_version: a hello in version 2, then one in version 1 on the same link (§ 3.1)', async () => {
    const r = await makeRobot(shared, 'ver1');
    await r.open();
    const from = r.received.length;
    const hello = r.helloFrame({ v: 2 });
    r.sendFrame(hello, { expect: 'invalid' });
    const err = await r.nextError(from);
    const ctx = `sent ${JSON.stringify({ ...hello, data: { ...hello.data, token: '…' } })}\nreceived ${JSON.stringify(err)}`;
    assert.equal(err.code, 'unsupported_version', ctx);
    assert.equal(err.seq, 0, `§ 8: the hello's seq 0 is readable\n${ctx}`);
    const { welcome } = await r.hello();
    assert.ok(welcome, `§ 3.1: the link stays open and a version 1 hello is welcomed\n${ctx}`);
    await r.close();
    codesSeen.add(err.code);
  });

  await t.test('unknown_type: an unknown type, a binary type in text, a text type in binary', async () => {
    await refuse({ code: 'unknown_type', decided: false,
      send: (S) => E.sendFrame({ v: 1, type: 'radar_scan', robot: 'err1', seq: S, stamp: nowS(), data: { sensor_id: 'radar9' } }, { expect: 'invalid' }) });
    await refuse({ code: 'unknown_type', decided: false,
      send: (S) => E.sendFrame({ v: 1, type: 'stereo_frame', robot: 'err1', seq: S, stamp: nowS(), data: { camera_id: 'cam0', calibration: 'canary-sim-stereo-v1', encoding: 'mono8', width: 1, height: 1, left_bytes: 1, right_bytes: 1 } }, { expect: 'invalid' }) });
    await refuse({ code: 'unknown_type', decided: false,
      send: (S) => {
        const header = JSON.stringify({ v: 1, type: 'gas', robot: 'err1', seq: S, stamp: nowS(), data: { sensor_id: 'c1', gas: 'CO', value: 1, unit: 'ppm' } });
        const bytes = encodeBinary(header, Buffer.alloc(0));
        E.sendRawBinary(bytes, { header, blobBytes: 0, expect: 'invalid' });
        return bytes;
      } });
  });

  await t.test('bad_field: NaN, Infinity, -Infinity, 1e999 and other bad payload fields (§ 2)', async (tt) => {
    for (const v of ['NaN', 'Infinity', '-Infinity', '1e999', '-1e999']) {
      await tt.test(`value ${v}`, async () => {
        await refuse({ code: 'bad_field', decided: true, messageIncludes: ["'data.value'"],
          send: (S) => { const text = gasText(E, S, v); E.sendRaw(text); return text; } });
      });
    }
    await tt.test('NaN in a field the station would otherwise ignore', async () => {
      await refuse({ code: 'bad_field', decided: true, messageIncludes: ["'data.vendor_extra'"],
        send: (S) => { const text = gasText(E, S, '1', ',"vendor_extra":NaN'); E.sendRaw(text); return text; } });
    });
    await tt.test('NaN in an array (laser ranges)', async () => {
      await refuse({ code: 'bad_field', decided: true, messageIncludes: ["'data.ranges_m"],
        send: (S) => { const text = `{"v":1,"type":"laser_scan","robot":"err1","seq":${S},"stamp":${nowS()},"data":{"sensor_id":"laser0","angle_min_rad":-0.1,"angle_max_rad":0.1,"angle_increment_rad":0.1,"range_min_m":0.1,"range_max_m":30,"ranges_m":[1.5,NaN,1.5]}}`; E.sendRaw(text); return text; } });
    });
    // § 2: "wherever it is (also in a field it would otherwise ignore)": an unknown field of the
    // envelope itself. Whether that is bad_field or bad_envelope the document leaves open; the
    // decision must follow the code (bad_field decides, bad_envelope does not).
    await tt.test('NaN in an unknown envelope field', async () => {
      const D = E.maxAck;
      const S = D + 10;
      const from = E.received.length;
      const text = `{"v":1,"type":"gas","robot":"err1","seq":${S},"stamp":${nowS()},"trace":NaN,"data":{"sensor_id":"c1","gas":"CO","value":1,"unit":"ppm"}}`;
      E.sendRaw(text);
      const err = await E.nextError(from);
      const ctx = `sent ${text}\nreceived ${JSON.stringify(err)}`;
      assert.ok(['bad_field', 'bad_envelope'].includes(err.code), ctx);
      assert.equal(err.seq, S, ctx);
      assert.ok(err.message.includes('trace'), `names the field\n${ctx}`);
      codesSeen.add(err.code);
      if (err.code === 'bad_field') await E.waitAck(S, 2500);
      else await warningIsStored(shared, E, S - 1, {}, `not decided\n${ctx}`);
      E.nextSeq = Math.max(E.nextSeq, S + 1);
    });
    await tt.test('Infinity inside odometry_pose', async () => {
      await refuse({ code: 'bad_field', decided: true, messageIncludes: ["'data.odometry_pose.x_m'"],
        send: (S) => { const text = gasText(E, S, '1', ',"odometry_pose":{"x_m":Infinity,"y_m":1}'); E.sendRaw(text); return text; } });
    });
    const fields = [
      ['value of the wrong type', { value: 'high' }, "'data.value'"],
      ['value out of range', { value: 2e6 }, "'data.value'"],
      ['unit missing', { unit: undefined }, "'data.unit'"],
      ['%vol over 100', { unit: '%vol', value: 150 }, "'data.value'"],
    ];
    for (const [what, over, field] of fields) {
      await tt.test(what, async () => {
        await refuse({ code: 'bad_field', decided: true, messageIncludes: [field],
          send: (S) => E.sendFrame({ v: 1, type: 'gas', robot: 'err1', seq: S, stamp: nowS(), data: { sensor_id: 'c1', gas: 'CO', value: 1, unit: 'ppm', ...over } }, { expect: 'invalid' }) });
      });
    }
  });

  await t.test('bad_binary: each malformed binary frame (§ 6)', async (tt) => {
    const cloudHeader = (S, points = 4) => JSON.stringify({ v: 1, type: 'point_cloud', robot: 'err1', seq: S, stamp: nowS(), data: { sensor_id: 'depth0', frame: 'base', fields: 'xyz', points } });
    const blob4 = Buffer.alloc(4 * 12, 0);
    const cases = [
      // The magic and the header length come before the header: § 8 does not say whether the
      // station reads a seq after a wrong magic or an out-of-range length, so both are accepted.
      ['wrong magic', (S) => { const h = cloudHeader(S); return [encodeBinary(h, blob4, { magic: 'CNRX' }), h, 'skip']; }, { errorSeq: (S) => [S, null] }],
      ['header length 1', () => [encodeBinary('{', Buffer.alloc(0)), '{', 'skip'], { carriesSeq: false }],
      ['header length over 65536', (S) => { const h = cloudHeader(S) + ' '.repeat(70000); return [encodeBinary(h, blob4), h, 'invalid']; }, { errorSeq: (S) => [S, null] }],
      ['header not JSON', (S) => { const h = `{"seq":${S}, not json`; return [encodeBinary(h, blob4), h, 'invalid']; }, { errorSeq: null }],
      ['too short (5 bytes)', () => [Buffer.from('CNRY\x01', 'latin1'), '', 'skip'], { carriesSeq: false }],
      ['header length beyond the frame', () => [encodeBinary('{"v":1}', Buffer.alloc(0), { headerLength: 500 }), '', 'skip'], { carriesSeq: false }],
    ];
    for (const [what, make, opts] of cases) {
      await tt.test(`${what}: not decided`, async () => {
        await refuse({ code: 'bad_binary', decided: false, ...opts,
          send: (S) => { const [bytes, header, expect] = make(S); E.sendRawBinary(bytes, { header, blobBytes: Math.max(0, bytes.length - 8 - Buffer.byteLength(header)), expect }); return bytes; } });
      });
    }
    // "a blob of the wrong length under a whole envelope: yes" (decided).
    await tt.test('point_cloud blob of the wrong length: decided', async () => {
      await refuse({ code: 'bad_binary', decided: true,
        send: (S) => { const h = cloudHeader(S, 64); const bytes = encodeBinary(h, Buffer.alloc(100)); E.sendRawBinary(bytes, { header: h, blobBytes: 100, expect: 'invalid' }); return bytes; } });
    });
    await tt.test('stereo_frame blob of the wrong length: decided', async () => {
      await refuse({ code: 'bad_binary', decided: true,
        send: (S) => {
          const h = JSON.stringify({ v: 1, type: 'stereo_frame', robot: 'err1', seq: S, stamp: nowS(), data: { camera_id: 'cam0', calibration: 'canary-sim-stereo-v1', encoding: 'mono8', width: 640, height: 480, left_bytes: 307200, right_bytes: 307200 } });
          const bytes = encodeBinary(h, Buffer.alloc(1000));
          E.sendRawBinary(bytes, { header: h, blobBytes: 1000, expect: 'invalid' });
          return bytes;
        } });
    });
  });

  await t.test('hello_required: a message before the hello; the hello still works', async () => {
    const r = await makeRobot(shared, 'hr1');
    await r.open();
    const from = r.received.length;
    const frame = r.sendFrame({ v: 1, type: 'gas', robot: 'hr1', seq: 5, stamp: nowS(), data: { sensor_id: 'c1', gas: 'CO', value: 1, unit: 'ppm' } }, { expect: 'session' });
    const err = await r.nextError(from);
    const ctx = `sent ${JSON.stringify(frame)}\nreceived ${JSON.stringify(err)}`;
    assert.equal(err.code, 'hello_required', ctx);
    assert.equal(err.seq, 5, `§ 8: the frame's seq is readable\n${ctx}`);
    const { welcome } = await r.hello();
    assert.ok(welcome, `the link stays open; the hello is welcomed\n${ctx}`);
    assert.equal(welcome.last_seq, 0, `§ 3.7: a frame refused with hello_required decides nothing\n${ctx}\n${JSON.stringify(welcome)}`);
    await r.close();
    codesSeen.add(err.code);
  });

  await t.test('auth_failed: wrong token, unknown robot, wrong kind; closed with 1008', async () => {
    const before = (await shared.health()).auth_failures;
    const logFrom = shared.logText().length;
    const token = await shared.provision('auth1', 'ugv');
    const cases = [
      ['wrong token', { id: 'auth1', token: 'f'.repeat(64), kind: 'ugv' }],
      ['unknown robot', { id: 'nobody_here', token, kind: 'ugv' }],
      ['wrong kind', { id: 'auth1', token, kind: 'uav' }],
    ];
    for (const [what, who] of cases) {
      const r = new Robot({ url: shared.robotUrl, recorder, ...who });
      await r.open();
      const closing = r.waitClose();
      const from = r.received.length;
      const hello = r.helloFrame();
      r.sendFrame(hello, { expect: 'session' });
      const err = await r.nextError(from).catch(() => null);
      const ctx = `${what}: sent ${JSON.stringify({ ...hello, data: { ...hello.data, token: `${hello.data.token.slice(0, 6)}…` } })}\nreceived ${JSON.stringify(err)}`;
      assert.equal(err?.code, 'auth_failed', ctx);
      assert.equal(err.seq, null, `§ 8: seq null for auth_failed\n${ctx}`);
      const closed = await closing;
      assert.equal(closed.code, 1008, `§ 3.2: the link is closed (1008)\n${ctx}\nclose ${JSON.stringify(closed)}`);
    }
    const after = (await shared.health()).auth_failures;
    assert.equal(after - before, 3, `§ 3.2: counted in auth_failures (${before} -> ${after})`);
    // § 3.2: "the station logs the attempt with the peer's address".
    const logged = shared.logText().slice(logFrom).split('\n').filter((l) => /auth/i.test(l) && l.includes('127.0.0.1'));
    assert.ok(logged.length >= 3, `§ 3.2: each refused hello is logged with the peer's address; log lines: ${JSON.stringify(logged)}`);
    codesSeen.add('auth_failed');
  });

  await t.test('robot_mismatch: another robot in the envelope, a second hello naming another robot', async () => {
    await refuse({ code: 'robot_mismatch', decided: false,
      send: (S) => E.sendFrame({ v: 1, type: 'warning', robot: 'someone_else', seq: S, stamp: nowS(), data: warningData(77) }, { expect: 'session' }) });
    const other = await shared.provision('rm2', 'ugv');
    await refuse({ code: 'robot_mismatch', decided: false, carriesSeq: false, errorSeq: 0,
      send: () => E.sendFrame({ v: 1, type: 'hello', robot: 'rm2', seq: 0, stamp: nowS(), data: { kind: 'ugv', token: other, boot_id: 'rm2-boot' } }, { expect: 'session' }) });
  });

  await t.test('unit_mismatch: H2S in %LEL, stored but not judged', async () => {
    await refuse({ code: 'unit_mismatch', decided: true,
      send: (S) => E.sendFrame({ v: 1, type: 'gas', robot: 'err1', seq: S, stamp: nowS(), data: { sensor_id: 'h2s1', gas: 'H2S', value: 10, unit: '%LEL', odometry_pose: { x_m: 1, y_m: 1 } } }) });
    const readings = await shared.readings('err1');
    assert.ok(readings.rows.some((x) => x.gas === 'H2S' && x.unit === '%LEL' && Number(x.value) === 10),
      `§ 8: "the reading is stored and mapped": ${JSON.stringify(readings.rows.filter((x) => x.gas === 'H2S'))}`);
  });

  await t.test('implausible_motion: odometry implying more than 50 m/s', async () => {
    const t0 = nowS();
    const o = E.sendFrame(E.envelope('odometry', { x_m: 1, y_m: 1, yaw_rad: 0 }, { stamp: t0 - 1 }));
    await E.waitAck(o.seq);
    await refuse({ code: 'implausible_motion', decided: true,
      send: (S) => E.sendFrame({ v: 1, type: 'odometry', robot: 'err1', seq: S, stamp: t0, data: { x_m: 400, y_m: 1, yaw_rad: 0 } }) });
  });

  await t.test('unknown_command: a command_state for a command never sent', async () => {
    await refuse({ code: 'unknown_command', decided: true,
      send: (S) => E.sendFrame({ v: 1, type: 'command_state', robot: 'err1', seq: S, stamp: nowS(), data: { command_id: 'never-sent-987654', state: 'done' } }) });
  });

  await t.test('uncalibrated_signal: raw and no value for a sensor without a calibration', async () => {
    await refuse({ code: 'uncalibrated_signal', decided: true,
      send: (S) => E.sendFrame({ v: 1, type: 'gas', robot: 'err1', seq: S, stamp: nowS(), data: { sensor_id: 'raw1', gas: 'CO', unit: 'ppm', raw: { value: 12.5, unit: 'nA', temperature_c: 20 } } }) });
  });

  // signal_out_of_range, signal_unit_mismatch, bad_signal and calibration_gas_mismatch need a
  // calibration of the sensor at the station; calibrations are made with `canary-calibrate fit`
  // (docs/CALIBRATION.md), and the HTTP API (docs/api.md) can record bump tests but create no
  // calibration, so a robot-side suite cannot provoke them.
  await t.test('signal_out_of_range, signal_unit_mismatch, bad_signal, calibration_gas_mismatch', { skip: 'need a station calibration, which the HTTP API cannot create' }, () => {});

  await t.test('too_many_gases: a 17th gas', async () => {
    const g = await connected(shared, 'gases1');
    const gases = ['CO', 'H2S', 'SO2', 'NO2', 'NH3', 'HCN', 'Cl2', 'NO', 'PH3', 'HCl', 'CO2', 'C6H6', 'CH2O', 'O3', 'HF', 'C2H4O'];
    for (const [i, gas] of gases.entries()) g.send('gas', { sensor_id: `g${i + 1}`, gas, value: 0, unit: 'ppm', odometry_pose: { x_m: 1, y_m: 1 } });
    await g.drainOutbox();
    assert.deepEqual(g.errorsReceived(), [], '16 gases are accepted');
    await expectRefusal(shared, g, { code: 'too_many_gases', decided: true, warn: { sensor_id: 'g1', gas: 'CO' },
      send: (S) => g.sendFrame({ v: 1, type: 'gas', robot: 'gases1', seq: S, stamp: nowS(), data: { sensor_id: 'g17', gas: 'AsH3', value: 0, unit: 'ppm' } }) });
    await g.close();
    codesSeen.add('too_many_gases');
  });

  await t.test('too_many_sensors: a 33rd gas channel', async () => {
    const c = await connected(shared, 'chan1');
    for (let i = 1; i <= 32; i++) c.send('gas', { sensor_id: `c${i}`, gas: 'CO', value: 0, unit: 'ppm', odometry_pose: { x_m: 1, y_m: 1 } });
    await c.drainOutbox();
    assert.deepEqual(c.errorsReceived(), [], '32 channels are accepted');
    await expectRefusal(shared, c, { code: 'too_many_sensors', decided: true, warn: { sensor_id: 'c1' },
      send: (S) => c.sendFrame({ v: 1, type: 'gas', robot: 'chan1', seq: S, stamp: nowS(), data: { sensor_id: 'c33', gas: 'CO', value: 0, unit: 'ppm' } }) });
    await c.close();
    codesSeen.add('too_many_sensors');
  });

  await t.test('too_many_robots: the 65th robot is refused, its link stays open (own station)', async () => {
    const fleet = newStation('fleet');
    try {
      await fleet.createUsers();
      await fleet.start();
      const tokens = [];
      for (let i = 1; i <= 65; i++) tokens.push(await fleet.provision(`f${i}`, 'ugv'));
      for (let i = 1; i <= 64; i++) {
        const r = new Robot({ url: fleet.robotUrl, id: `f${i}`, token: tokens[i - 1], recorder, autoHeartbeat: false });
        const { welcome, error } = await r.connect();
        assert.ok(welcome, `robot ${i} of 64 is welcomed: ${JSON.stringify(error)}`);
        await r.close();
      }
      const last = new Robot({ url: fleet.robotUrl, id: 'f65', token: tokens[64], recorder });
      const { welcome, error, close } = await last.connect({ expect: 'session' });
      const ctx = `sent the hello of f65 after 64 robots had said hello\nreceived ${JSON.stringify(error ?? welcome ?? close)}`;
      assert.equal(error?.code, 'too_many_robots', ctx);
      assert.equal(error.seq, 0, `§ 8: the hello's seq 0 is readable\n${ctx}`);
      await sleep(500);
      assert.ok(last.isOpen, `§ 8: "link stays open, not welcomed"\n${ctx}\nclose ${JSON.stringify(last.closes.at(-1))}`);
      // Not welcomed: anything but a hello gets hello_required (§ 3.1).
      const from = last.received.length;
      last.sendFrame({ v: 1, type: 'gas', robot: 'f65', seq: 1, stamp: nowS(), data: { sensor_id: 'c1', gas: 'CO', value: 0, unit: 'ppm' } }, { expect: 'session' });
      const next = await last.nextError(from);
      assert.equal(next.code, 'hello_required', `the refused robot is not welcomed: ${JSON.stringify(next)}`);
      await last.close();
      codesSeen.add('too_many_robots');
    } catch (e) {
      fleet.failed = true;
      console.log(fleet.logTail(20));
      throw e;
    } finally {
      await fleet.stop();
    }
  });

  // § 1's close conditions (not error codes, but the same table of promises).
  await t.test('close 1009: a binary frame over 4 MiB after the welcome (§ 1)', async () => {
    const big = await connected(shared, 'big1');
    const h = JSON.stringify(big.envelope('point_cloud', { sensor_id: 'depth0', frame: 'base', fields: 'xyz', points: 349526 }));
    const bytes = encodeBinary(h, Buffer.alloc(349526 * 12));
    const closing = big.waitClose();
    big.sendRawBinary(bytes, { header: h, blobBytes: 349526 * 12, expect: 'invalid' });
    const closed = await closing;
    assert.equal(closed.code, 1009, `§ 1: a frame over 4 MiB closes the link with 1009\nsent a binary frame of ${bytes.length} bytes (header ${h})\nthe link ended with ${JSON.stringify(closed)} (1006: no close frame reached the robot)`);
  });

  await t.test('close 1009: a frame over 64 KiB before the hello (§ 1)', async () => {
    const early = await makeRobot(shared, 'big2');
    await early.open();
    const closing = early.waitClose();
    const text = JSON.stringify(early.helloFrame({}, { pad: 'y'.repeat(70 * 1024) }));
    early.sendRaw(text, { expect: 'session' }); // schema-valid; refused for its size before the hello
    const closed = await closing;
    assert.equal(closed.code, 1009, `§ 1: before the hello a frame over 64 KiB closes the link (1009)\nsent a ${text.length}-byte hello\nthe link ended with ${JSON.stringify(closed)}`);
  });

  await t.test('close 1008: no hello within 10 s (checked every 2 s: 10-12 s) (§ 3.1)', async () => {
    // The silent link was opened at the start of this test; its wait overlaps the others.
    const closed = await silent.closed;
    const after = (closed.at - silent.openedAt) / 1000;
    assert.equal(closed.code, 1008, `a silent link is closed with 1008: ${JSON.stringify(closed)}`);
    assert.ok(after >= 9.9 && after <= 12.5, `closed after ${after.toFixed(2)} s (§ 3.1: 10-12 s)`);
  });

  await t.test('§ 8: each refusal is counted by code, for the robot and in /api/health', async () => {
    await sleep(200);
    const mine = {};
    for (const e of E.errorsReceived()) mine[e.code] = (mine[e.code] ?? 0) + 1;
    const st = await shared.robot('err1');
    assert.deepEqual(st.rejected_by_code, mine, `err1's rejected_by_code in /api/robots equals the error frames it received`);
    assert.equal(st.messages_rejected, Object.values(mine).reduce((a, b) => a + b, 0), 'messages_rejected is their sum');
    const health = await shared.health();
    for (const [code, n] of Object.entries(mine)) assert.ok((health.rejected_by_code?.[code] ?? 0) >= n, `/api/health rejected_by_code.${code} >= ${n}: ${JSON.stringify(health.rejected_by_code)}`);
  });

  await E.close();
  note(`error codes provoked and checked (code, seq, decided or not): ${[...codesSeen].sort().join(', ')}; calibration codes skipped (no API for calibrations)`);
}));

// --------------------------------------------------------------------------------------------

test('4. sequencing: hazard 2, and resends (§ 3.7)', { timeout: 30000 }, withLogs(shared, async (t) => {
  await t.test('hazard 2: a heartbeat numbered 42 must not make warning 34 a resend', async () => {
    const r = await connected(shared, 'hz2', { sensors: [{ id: 'c1', type: 'gas', gas: 'CO', unit: 'ppm' }] });
    assert.equal(r.welcome.last_seq, 0);
    const from = r.received.length;
    const hb = r.sendFrame({ v: 1, type: 'heartbeat', robot: 'hz2', seq: 42, stamp: nowS(), data: { uptime_s: 3 } }, { expect: 'invalid' });
    const err = await r.nextError(from);
    const ctx = `sent ${JSON.stringify(hb)}\nreceived ${JSON.stringify(err)}`;
    assert.equal(err.code, 'bad_envelope', ctx);
    assert.equal(err.seq, 42, `§ 8: the seq is named\n${ctx}`);
    // § 3.3: the welcome of a new link says what is decided: nothing yet.
    await sleep(200);
    await r.close();
    const again = await r.connect();
    assert.equal(again.welcome?.last_seq, 0, `§ 3.3, § 3.7: the refused heartbeat decided nothing: ${JSON.stringify(again)}\n${ctx}`);
    await warningIsStored(shared, r, 34, {}, `hazard 2: after ${JSON.stringify(hb)} was refused`);
    await r.close();
    note('hazard 2: heartbeat seq 42 refused (bad_envelope, seq 42); warning 34 stored and acknowledged');
  });

  await t.test('a resend is dropped quietly, counted and acknowledged again, also a refused one', async () => {
    const r = await connected(shared, 'dup1', { sensors: [{ id: 'c1', type: 'gas', gas: 'CO', unit: 'ppm' }] });
    const g = r.send('gas', { sensor_id: 'c1', gas: 'CO', value: 4.25, unit: 'ppm', odometry_pose: { x_m: 1, y_m: 2 } });
    await r.waitAck(g.seq);
    const refusedText = gasText(r, g.seq + 1, 'NaN');
    r.sendRaw(refusedText);
    await r.waitAck(g.seq + 1);
    r.nextSeq = g.seq + 2;
    const before = await shared.robot('dup1');
    const from = r.received.length;
    const acksBefore = r.acks.length;
    // The same two frames again, as a robot resends what it was not sure of.
    r.sendFrame(JSON.parse(r.sent.find((x) => x.seq === g.seq).text));
    r.sendRaw(refusedText, { expect: 'invalid' });
    await r.waitFor(() => r.acks.length > acksBefore, { timeoutMs: 3000, what: 'an ack of the resends' })
      .catch(() => assert.fail(`§ 3.7: a resend is acknowledged again; no ack after resending seq ${g.seq} and ${g.seq + 1}`));
    await sleep(300);
    const errors = r.received.slice(from).filter((f) => f.frame?.type === 'error').map((f) => f.text);
    assert.deepEqual(errors, [], `§ 3.7: resends are dropped quietly, also one the station had refused (resent ${refusedText})`);
    assert.equal(r.acks.at(-1).seq, g.seq + 1, 'acknowledged again up to the refused one');
    const after = await shared.robot('dup1');
    assert.equal(after.duplicates - before.duplicates, 2, `§ 3.7: counted in duplicates (${before.duplicates} -> ${after.duplicates})`);
    const rows = (await shared.readings('dup1')).rows.filter((x) => Number(x.value) === 4.25);
    assert.equal(rows.length, 1, 'the reading is stored once');
    // § 5.11: a warning is stored exactly once per (robot, boot, seq), resent or not.
    const value = uniqueWarningValue();
    const w = r.send('warning', warningData(value));
    await r.waitAck(w.seq);
    r.sendFrame(JSON.parse(r.sent.find((x) => x.seq === w.seq).text));
    const acks = r.acks.length;
    await r.waitFor(() => r.acks.length > acks, { timeoutMs: 3000, what: 'the ack of the resent warning' });
    const stored = (await shared.robotAlarms('dup1')).filter((a) => a.value === value);
    assert.equal(stored.length, 1, `§ 5.11: the resent warning is stored once: ${JSON.stringify(stored)}`);
    await r.close();
    note('resends: dropped quietly, counted in duplicates, acknowledged again (also a refused frame)');
  });
}));

// --------------------------------------------------------------------------------------------
// Hazard 1: readings that arrive late must be placed where they were taken.

const EXPORT_COLUMNS = ['id', 'time', 'received', 'robot', 'boot_id', 'seq', 'sensor_id', 'gas', 'value', 'unit',
  'x_m', 'y_m', 'z_m', 'lat_deg', 'lon_deg', 'placement', 'raw_value', 'raw_unit', 'temperature_c', 'humidity_pct',
  'uptime_s', 'cross_correction', 'calibration_id', 'sensor_flags', 'sensor_trusted', 'revisions'];

// A robot driving a polyline at `speed`, sending odometry at 10 Hz (bulk: dropped while the link is
// down) and a gas reading per channel at 2 Hz (reliable: into the outbox, link or not). A channel
// with `withPose` carries the robot's odometry pose (§ 5.10), the true pose: without laser or
// compass the station's correction of the odometry is none.
class Drive {
  constructor(robot, { path, speed = 0.5, channels }) {
    Object.assign(this, { robot, path, speed, channels });
    this.readings = [];
    this.timer = null;
  }

  poseAt(t) { return poseAlong(this.path, (t - this.t0) * this.speed); }

  start() {
    this.t0 = nowS();
    this.nextOdometry = this.t0;
    for (const c of this.channels) { c.next = this.t0 + (c.offset ?? 0); c.k = 0; }
    this.timer = setInterval(() => this.tick(), 20);
  }

  tick() {
    const now = nowS();
    const r = this.robot;
    while (this.nextOdometry <= now) {
      const p = this.poseAt(this.nextOdometry);
      r.send('odometry', { x_m: p.x, y_m: p.y, z_m: 0, yaw_rad: p.yaw, linear_mps: this.speed, angular_radps: 0 }, { stamp: this.nextOdometry });
      this.nextOdometry += 0.1;
    }
    for (const c of this.channels) {
      while (c.next <= now) {
        const stamp = c.next;
        const p = this.poseAt(stamp);
        c.k++;
        // Each value is unique per channel, so a row can be told apart even without a seq column.
        const value = Math.round((c.base + c.k * 0.01) * 100) / 100;
        const data = { sensor_id: c.sensor, gas: c.gas, value, unit: 'ppm' };
        if (c.withPose) data.odometry_pose = { x_m: p.x, y_m: p.y, z_m: 0, yaw_rad: p.yaw };
        const f = r.send('gas', data, { stamp });
        this.readings.push({ sensor: c.sensor, value, stamp, pose: p, seq: f.seq, withPose: !!c.withPose });
        c.next += 0.5;
      }
    }
  }

  stop() { clearInterval(this.timer); }
}

// Matches the export's rows to the readings sent and lists every disagreement with § 3.10 and the
// export's documented columns. `unknownWindows`: [from, to] stamps during which a reading without
// a pose must be stored with its position unknown.
function placementProblems(exp, robot, readings, { unknownWindows = [] } = {}) {
  const problems = [];
  const missing = EXPORT_COLUMNS.filter((c) => !exp.header.includes(c));
  if (missing.length) problems.push(`readings export lacks the columns ${missing.join(', ')} (header: ${exp.header.join(',')})`);
  const col = (row, name, ...fallbacks) => [name, ...fallbacks].map((n) => row[n]).find((v) => v !== undefined);
  const bySeq = exp.header.includes('seq') && exp.header.includes('boot_id');
  const rows = exp.rows.filter((x) => x.robot === robot.id);
  const find = (rd) => rows.filter((x) => (bySeq
    ? x.boot_id === robot.bootId && Number(x.seq) === rd.seq
    : x.sensor_id === rd.sensor && Math.abs(Number(x.value) - rd.value) < 1e-9));
  let placedOk = 0;
  let unknown = 0;
  for (const rd of readings) {
    const found = find(rd);
    const what = `${rd.sensor} seq ${rd.seq} stamp ${rd.stamp.toFixed(3)} taken at (${rd.pose.x.toFixed(3)}, ${rd.pose.y.toFixed(3)})`;
    if (found.length !== 1) {
      problems.push(`${what}: stored ${found.length} times (§ 3.7, § 5.10: exactly once per (boot_id, seq))`);
      if (!found.length) continue;
    }
    const row = found[0];
    const xs = col(row, 'x_m', 'local_x_m');
    const ys = col(row, 'y_m', 'local_y_m');
    const placement = row.placement;
    const duringWindow = unknownWindows.some(([a, b]) => rd.stamp > a && rd.stamp < b);
    if (xs === '' || ys === '' || xs === undefined) {
      unknown++;
      if (rd.withPose) problems.push(`${what}: stored with an unknown position though it carried odometry_pose (§ 3.10 rule 1)`);
      if (placement !== undefined && placement !== 'unknown') problems.push(`${what}: no position but placement "${placement}"`);
      for (const c of ['z_m', 'lat_deg', 'lon_deg']) if (row[c]) problems.push(`${what}: unknown position but ${c} = ${row[c]} (x_m..lon_deg must be empty)`);
      continue;
    }
    const x = Number(xs);
    const y = Number(ys);
    const off = Math.hypot(x - rd.pose.x, y - rd.pose.y);
    if (x === 0 && y === 0) problems.push(`${what}: stored at the origin (0, 0) (§ 3.10: never 0, 0)`);
    else if (off > 0.1) problems.push(`${what}: stored at (${x}, ${y}), ${off.toFixed(2)} m from where it was taken (placement "${placement}")`);
    else placedOk++;
    if (rd.withPose && placement !== 'robot_pose') problems.push(`${what}: placement "${placement}", not "robot_pose" (§ 3.10 rule 1)`);
    if (!rd.withPose && duringWindow) problems.push(`${what}: taken without a pose while the link was down, stored at (${x}, ${y}) (placement "${placement}"), not with its position unknown (§ 3.10 rules 2-4)`);
    if (placement === 'unknown') problems.push(`${what}: placement "unknown" but a position (${x}, ${y})`);
  }
  const extra = rows.length - readings.length;
  if (extra > 0) problems.push(`${extra} more rows than readings sent (duplicates)`);
  return { problems, placedOk, unknown, rows: rows.length };
}

test('5. hazard 1: a link cut; late readings are placed where they were taken (§ 3.10)', { timeout: 90000 }, withLogs(shared, async () => {
  const r = await makeRobot(shared, 'cut1', { sensors: [{ id: 'gA', type: 'gas', gas: 'CO', unit: 'ppm' }, { id: 'gB', type: 'gas', gas: 'H2S', unit: 'ppm' }, { id: 'odom', type: 'odometry' }] });
  const h0 = await shared.health();
  assert.ok((await r.connect()).welcome);
  const drive = new Drive(r, {
    path: [[2, 1], [4, 1], [4, 3], [2, 3], [2, 1.5]],
    channels: [
      { sensor: 'gA', gas: 'CO', base: 1, withPose: true, offset: 0.05 },
      { sensor: 'gB', gas: 'H2S', base: 0.5, withPose: false, offset: 0.3 },
    ],
  });
  drive.start();
  await sleep(5000);
  const cutAt = nowS();
  const ackAtCut = r.maxAck;
  await r.reset(); // TCP RST, no close frame (§ 1: the same to the robot as 1001)
  await sleep(4000);
  const { welcome } = await r.connect();
  const backAt = nowS();
  assert.ok(welcome, 'welcomed again after the cut');
  await sleep(3000);
  drive.stop();
  await r.drainOutbox(15000);
  const h1 = await shared.health();
  const exp = await shared.readings('cut1');
  console.log(`# readings export header: ${exp.header.join(',')}`);
  const cutReadings = drive.readings.filter((x) => x.stamp > cutAt && x.stamp < backAt);
  const { problems, placedOk, unknown, rows } = placementProblems(exp, r, drive.readings, { unknownWindows: [[cutAt, backAt]] });
  if (!('gas_readings_unplaced' in h1)) problems.push('/api/health has no gas_readings_unplaced (§ 3.10)');
  else if (h1.gas_readings_unplaced - (h0.gas_readings_unplaced ?? 0) !== unknown) {
    problems.push(`/api/health gas_readings_unplaced rose by ${h1.gas_readings_unplaced - (h0.gas_readings_unplaced ?? 0)}, the export has ${unknown} readings of this robot with an unknown position`);
  }
  if (!('gas_readings_placed' in h1)) problems.push('/api/health has no gas_readings_placed (§ 3.10)');
  if (r.ackWentBackwards.length) problems.push(`acks went backwards: ${JSON.stringify(r.ackWentBackwards)}`);
  console.log(`# link cut: ${drive.readings.length} readings (${cutReadings.length} taken during the ${(backAt - cutAt).toFixed(1)} s cut, ack ${ackAtCut} at the cut, welcome.last_seq ${welcome.last_seq}); export ${rows} rows, ${placedOk} within 0.1 m, ${unknown} unknown; ${problems.length} problems`);
  assert.deepEqual(problems, [], `§ 3.10 placement after a link cut:\n${problems.join('\n')}`);
  await r.close();
  note('hazard 1, link cut: odometry 10 Hz, readings 2 Hz with and without odometry_pose, 4 s TCP reset, resend; placement, exactly once, gas_readings_unplaced');
}));

test('5b. warnings: placed by odometry_pose, else at x_m, y_m (§ 3.10, § 5.11)', { timeout: 20000 }, withLogs(shared, async () => {
  const r = await connected(shared, 'wp1', { sensors: [{ id: 'c1', type: 'gas', gas: 'CO', unit: 'ppm' }] });
  r.send('odometry', { x_m: 2.5, y_m: 3.5, yaw_rad: 0.5 });
  const withPose = uniqueWarningValue();
  const without = uniqueWarningValue();
  r.send('warning', { ...warningData(withPose, { x: 20, y: 20 }), odometry_pose: { x_m: 2.5, y_m: 3.5, yaw_rad: 0.5 } });
  r.send('warning', warningData(without, { x: 7, y: 8 }));
  await r.drainOutbox();
  const alarms = await shared.robotAlarms('wp1');
  const a = alarms.find((x) => x.value === withPose);
  const b = alarms.find((x) => x.value === without);
  assert.ok(a && b, `both warnings stored: ${JSON.stringify(alarms)}`);
  assert.ok(Math.hypot(a.x_m - 2.5, a.y_m - 3.5) <= 0.1, `§ 5.11: a warning with odometry_pose is placed by rule 1 (at 2.5, 3.5 with no correction), not at its x_m, y_m (20, 20): ${JSON.stringify(a)}`);
  assert.ok(Math.hypot(b.x_m - 7, b.y_m - 8) <= 0.01, `§ 3.10: a warning without odometry_pose is stored at its x_m, y_m (7, 8): ${JSON.stringify(b)}`);
  await r.close();
  note('warnings: odometry_pose places them (rule 1), else x_m, y_m');
}));

// § 3.10 rules 2-4 at their edges, each reading sent after the odometry or fix that could place it.
test('5c. placement rules 2-4 at their edges; an unplaced reading alarms without a position (§ 3.10)', { timeout: 30000 }, withLogs(shared, async () => {
  const problems = [];
  const h0 = await shared.health();
  const mapCount = async (gas) => (await shared.getJson('/api/gasmaps')).gases?.find((g) => g.gas === gas)?.readings ?? 0;
  const co0 = await mapCount('CO');
  // Rule 2 (odometry history): t0 is 7.5 s ago, so all of it is within the 10 s kept.
  const r = await connected(shared, 'pl1', { sensors: [{ id: 'p1', type: 'gas', gas: 'CO', unit: 'ppm' }] });
  const t0 = nowS() - 7.5;
  const odo = [[0, 1, 1], [2, 3, 1], [4, 6, 6], [7, 6.02, 6]]; // [t - t0, x, y]: moved, moved, stood still
  for (const [dt, x, y] of odo) r.send('odometry', { x_m: x, y_m: y, yaw_rad: 0 }, { stamp: t0 + dt });
  const cases = [
    { dt: 1.0, expect: null, why: 'between odometry 2 s apart that moved 2 m, 1 s from each: not placed' },
    { dt: 2.3, expect: [3, 1], why: 'nearest odometry 0.3 s away on the same link (the next one 1.7 s later, 5.8 m on): its pose' },
    { dt: 2.6, expect: null, why: 'nearest odometry 0.6 s away, the next 1.4 s: not placed' },
    { dt: 5.5, expect: [6.01, 6], why: 'between odometry 3 s apart within 5 cm (stood still): interpolated' },
    { dt: 7.3, expect: [6.02, 6], why: 'the newest odometry 0.3 s before it, none after: its pose' },
  ];
  cases.forEach((c, i) => { c.value = 0.11 + i * 0.01; c.frame = r.send('gas', { sensor_id: 'p1', gas: 'CO', value: c.value, unit: 'ppm' }, { stamp: t0 + c.dt }); });
  // Rule 3 (GPS): robots without odometry, a fix 8 m east and 5 m north of the site origin.
  const site = h0.site_frame;
  const lat = site.lat_deg + 5 / 111229;
  const lon = site.lon_deg + 8 / (111544 * Math.cos(site.lat_deg * Math.PI / 180));
  const rot = site.x_axis_from_east_rad ?? 0;
  const gxy = [8 * Math.cos(rot) + 5 * Math.sin(rot), -8 * Math.sin(rot) + 5 * Math.cos(rot)];
  const fix = { status: 0, lat_deg: lat, lon_deg: lon, alt_m: site.alt_m ?? 400 };
  const g = await connected(shared, 'pl2', { sensors: [{ id: 'p2', type: 'gas', gas: 'CO', unit: 'ppm' }, { id: 'gps0', type: 'gps' }] });
  const tg = nowS() - 4;
  g.send('gps', fix, { stamp: tg });
  const gcases = [
    { dt: 0.5, expect: gxy, placement: 'gps', why: 'a fix 0.5 s away on the same link' },
    { dt: 1.6, expect: null, why: 'the fix 1.6 s away: not placed' },
  ];
  gcases.forEach((c, i) => { c.value = 0.21 + i * 0.01; c.frame = g.send('gas', { sensor_id: 'p2', gas: 'CO', value: c.value, unit: 'ppm' }, { stamp: tg + c.dt }); });
  // The same fix followed by a message without a fix (status -1) 2.5 s later, before the readings.
  const g2 = await connected(shared, 'pl4', { sensors: [{ id: 'p4', type: 'gas', gas: 'CO', unit: 'ppm' }, { id: 'gps0', type: 'gps' }] });
  g2.send('gps', fix, { stamp: tg });
  g2.send('gps', { status: -1, lat_deg: 0, lon_deg: 0, alt_m: 0 }, { stamp: tg + 2.5 });
  const g2cases = [
    { dt: 0.5, expect: gxy, placement: 'gps', why: 'a fix 0.5 s away on the same link (a no-fix message came after it)' },
    { dt: 2.6, expect: null, why: 'only a no-fix message near: not placed' },
  ];
  g2cases.forEach((c, i) => { c.value = 0.31 + i * 0.01; c.frame = g2.send('gas', { sensor_id: 'p4', gas: 'CO', value: c.value, unit: 'ppm' }, { stamp: tg + c.dt }); });
  // Rule 4: a reading nothing places, high enough for the station's own alarm.
  const u = await connected(shared, 'pl3', { sensors: [{ id: 'p3', type: 'gas', gas: 'H2S', unit: 'ppm' }] });
  const hot = u.send('gas', { sensor_id: 'p3', gas: 'H2S', value: 150, unit: 'ppm' });
  await Promise.all([r.drainOutbox(), g.drainOutbox(), g2.drainOutbox(), u.drainOutbox()]);
  for (const x of [r, g, g2, u]) for (const e of x.errorsReceived()) problems.push(`${x.id} refused: ${JSON.stringify(e)}`);

  const check = async (robot, list, rule) => {
    const exp = await shared.readings(robot.id);
    for (const c of list) {
      const row = exp.rows.find((x) => Number(x.seq) === c.frame.seq && x.boot_id === robot.bootId);
      const what = `${robot.id} reading seq ${c.frame.seq} (${c.why})`;
      if (!row) { problems.push(`${what}: not in the export`); continue; }
      const placed = row.x_m !== '' && row.y_m !== '';
      if (c.expect === null) {
        if (placed || row.placement !== 'unknown') problems.push(`${what}: stored at (${row.x_m}, ${row.y_m}) placement "${row.placement}", expected unknown`);
      } else if (!placed) {
        problems.push(`${what}: stored with position unknown (placement "${row.placement}"), expected (${c.expect.map((v) => v.toFixed(2)).join(', ')}) by ${rule}`);
      } else {
        const off = Math.hypot(Number(row.x_m) - c.expect[0], Number(row.y_m) - c.expect[1]);
        if (off > (rule === 'gps' ? 0.5 : 0.01)) problems.push(`${what}: stored at (${row.x_m}, ${row.y_m}), ${off.toFixed(3)} m from (${c.expect.map((v) => v.toFixed(3)).join(', ')})`);
        if (row.placement !== (c.placement ?? rule)) problems.push(`${what}: placement "${row.placement}", expected "${c.placement ?? rule}"`);
      }
    }
    return exp;
  };
  const exports = [await check(r, cases, 'odometry'), await check(g, gcases, 'gps'), await check(g2, g2cases, 'gps'), await shared.readings('pl3')];
  // The counters and the maps must agree with what the station says it did (placement column),
  // so a placement disagreement above is not counted twice.
  const rowsAll = exports.flatMap((e) => e.rows);
  const unplaced = rowsAll.filter((x) => x.placement === 'unknown').length;
  const placedCo = rowsAll.filter((x) => x.gas === 'CO' && x.x_m !== '').length;

  const alarm = (await shared.getJson('/api/alarms?robot=pl3&source=station&limit=10')).alarms[0];
  if (!alarm) problems.push(`the unplaced H2S reading of 150 ppm (${JSON.stringify(hot)}) raised no station alarm (§ 3.10 rule 4: its value still counts)`);
  else if (alarm.x_m !== null || alarm.y_m !== null || (alarm.lat_deg ?? null) !== null || (alarm.lon_deg ?? null) !== null) {
    problems.push(`§ 3.10 rule 4: an alarm raised by an unplaced reading has its position unknown; got x_m ${alarm.x_m}, y_m ${alarm.y_m}, lat_deg ${alarm.lat_deg}, lon_deg ${alarm.lon_deg}`);
  }
  const h1 = await shared.health();
  const dUnplaced = (h1.gas_readings_unplaced ?? NaN) - (h0.gas_readings_unplaced ?? NaN);
  if (dUnplaced !== unplaced) problems.push(`/api/health gas_readings_unplaced rose by ${dUnplaced}; the export has ${unplaced} readings with placement unknown`);
  const co1 = await waitFor(async () => { const n = await mapCount('CO'); return n - co0 >= placedCo ? n : null; }, 3000, 'the gas map').catch(async () => mapCount('CO'));
  if (co1 - co0 !== placedCo) problems.push(`/api/gasmaps CO readings rose by ${co1 - co0}; the export has ${placedCo} placed CO readings (the unplaced ones are kept out of the maps, § 3.10 rule 4)`);
  console.log(`# placement edges: ${rowsAll.length} readings, ${unplaced} stored unknown; ${problems.length} problems`);
  assert.deepEqual(problems, [], problems.join('\n'));
  for (const x of [r, g, g2, u]) await x.close();
  note('placement rules at their edges: 1 s interpolation limit, stood-still interpolation, nearest within 0.5 s, GPS within 1 s, unknown otherwise; unplaced alarm without a position, out of the gas maps');
}));

test('6. hazard 1: a station restart; buffered readings are placed where they were taken (§ 1, § 3.10)', { timeout: 90000 }, async () => {
  const st = newStation('restart');
  try {
    await st.createUsers();
    await st.start();
    const r = await makeRobot(st, 'rs1', { sensors: [{ id: 'gA', type: 'gas', gas: 'CO', unit: 'ppm' }] });
    assert.ok((await r.connect()).welcome);
    const drive = new Drive(r, { path: [[1, 2], [3.5, 2], [3.5, 4], [1.5, 4]], channels: [{ sensor: 'gA', gas: 'CO', base: 2, withPose: true, offset: 0.05 }] });
    drive.start();
    await sleep(4000);
    const closing = r.waitClose();
    const stopAt = nowS();
    const exitPromise = st.stop('SIGTERM');
    const closed = await closing;
    const ackedBeforeStop = r.maxAck;
    const acked = drive.readings.filter((x) => x.seq <= ackedBeforeStop);
    const exit = await exitPromise;
    const problems = [];
    if (closed.code !== 1001) problems.push(`§ 1: a graceful stop (SIGTERM) closes the link with 1001 "station shutting down"; got ${JSON.stringify(closed)}`);
    if (exit.code !== 0) problems.push(`the station exits 0 after SIGTERM: ${JSON.stringify(exit)}`);
    await sleep(1500); // readings keep going into the outbox meanwhile
    await st.start();
    const { welcome } = await r.connectWithRetry({ url: st.robotUrl });
    const backAt = nowS();
    if (welcome.last_seq < ackedBeforeStop) problems.push(`§ 3.7: the decided seq is persisted across a restart: welcome.last_seq ${welcome.last_seq} < ${ackedBeforeStop} acknowledged before the stop`);
    await sleep(2500);
    drive.stop();
    await r.drainOutbox(15000);
    // § 3.7: the last decided seq is persisted per (robot, boot), so a reading acknowledged before
    // the stop and sent again now is a resend: dropped quietly, counted, acknowledged again.
    if (acked.length) {
      const old = r.sent.find((x) => x.seq === acked.at(-1).seq);
      const from = r.received.length;
      const acksBefore = r.acks.length;
      r.sendFrame(JSON.parse(old.text));
      await r.waitFor(() => r.acks.length > acksBefore, { timeoutMs: 3000, what: 'the ack of the resend' })
        .catch(() => problems.push(`§ 3.7: a resend after the restart (seq ${acked.at(-1).seq}) is acknowledged again; no ack came`));
      await sleep(200);
      const errs = r.received.slice(from).filter((f) => f.frame?.type === 'error').map((f) => f.text);
      if (errs.length) problems.push(`§ 3.7: a resend after the restart is dropped quietly; got ${errs.join(' ')}`);
      const dup = (await st.robot('rs1'))?.duplicates;
      if (dup !== 1) problems.push(`§ 3.7: the resend after the restart is counted in duplicates: ${dup}`);
    }
    const exp = await st.readings('rs1');
    const result = placementProblems(exp, r, drive.readings);
    problems.push(...result.problems);
    const buffered = drive.readings.filter((x) => x.stamp > stopAt && x.stamp < backAt).length;
    console.log(`# restart: ${drive.readings.length} readings, ${acked.length} acknowledged before the stop, ${buffered} buffered while it was down (${(backAt - stopAt).toFixed(1)} s); close ${closed.code}; export ${result.rows} rows, ${result.placedOk} within 0.1 m; ${problems.length} problems`);
    assert.deepEqual(problems, [], `station restart:\n${problems.join('\n')}`);
    await r.close();
    note('hazard 1, station restart: 1001 on SIGTERM, last_seq persisted, buffered readings placed, none stored twice');
  } catch (e) {
    st.failed = true;
    console.log(st.logTail(30));
    throw e;
  } finally {
    await st.stop();
  }
});

// --------------------------------------------------------------------------------------------

test('7. a TCP reset mid-burst: resent exactly once, acks monotonic and spaced (§ 3.7, § 3.8)', { timeout: 60000 }, withLogs(shared, async () => {
  const r = await connected(shared, 'burst1', { sensors: [{ id: 'b1', type: 'gas', gas: 'CO', unit: 'ppm' }] });
  const reading = (k) => ({ sensor_id: 'b1', gas: 'CO', value: k / 100, unit: 'ppm', odometry_pose: { x_m: 1.5, y_m: 1.5 } });
  const problems = [];
  for (let k = 1; k <= 100; k++) {
    const f = r.send('gas', reading(k));
    assert.equal(f.seq, k, 'the robot numbers its readings 1..300');
  }
  await new Promise((res) => setImmediate(res));
  const ackAtReset = r.maxAck;
  await r.reset();
  for (let k = 101; k <= 300; k++) r.send('gas', reading(k)); // into the outbox
  const { welcome } = await r.connect(); // resends everything above welcome.last_seq
  assert.ok(welcome);
  if (welcome.last_seq < ackAtReset) problems.push(`welcome.last_seq ${welcome.last_seq} below the ack ${ackAtReset} received before the reset`);
  const resent = r.sent.filter((x) => x.resend && x.session === r.session).length;
  await r.drainOutbox(20000);
  // A further 2 s at 200 readings a second (seq 301..700), so the station always has something
  // new to acknowledge and the spacing of its acks shows.
  const sustainedFrom = r.acks.length;
  for (let i = 0; i < 20; i++) {
    for (let j = 0; j < 20; j++) r.send('gas', reading(301 + i * 20 + j));
    await sleep(100);
  }
  await r.drainOutbox(20000);
  // § 3.7: acks go "only when there is something new to acknowledge": a quiet link (heartbeats,
  // which are unsequenced) gets none.
  await sleep(300);
  const idleFrom = r.acks.length;
  await sleep(3600);
  if (r.acks.length !== idleFrom) problems.push(`acks on a link with nothing new to acknowledge: ${JSON.stringify(r.acks.slice(idleFrom).map((a) => a.seq))}`);
  // § 3.6: time_sync after the welcome and every 5 s (this link has lasted more than 5.5 s).
  const syncs = r.received.filter((f) => f.session === r.session && f.frame?.type === 'time_sync').map((f) => f.t);
  const syncGaps = syncs.slice(1).map((t, i) => (t - syncs[i]) / 1000);
  if (syncs.length < 2) problems.push(`§ 3.6: ${syncs.length} time_sync on a link of more than 5.5 s`);
  else if (syncGaps.some((g) => g < 4.5 || g > 5.5)) problems.push(`§ 3.6: time_sync every 5 s; gaps ${syncGaps.map((g) => g.toFixed(2)).join(', ')} s`);
  const exp = await shared.readings('burst1');
  const bySeq = exp.header.includes('seq');
  if (!bySeq) problems.push(`readings export has no seq column (header ${exp.header.join(',')}); rows matched by value instead`);
  const count = new Map();
  for (const row of exp.rows.filter((x) => x.sensor_id === 'b1')) {
    const k = bySeq ? Number(row.seq) : Math.round(Number(row.value) * 100);
    count.set(k, (count.get(k) ?? 0) + 1);
  }
  const wrong = [];
  for (let k = 1; k <= 700; k++) if (count.get(k) !== 1) wrong.push(`${k}:${count.get(k) ?? 0}`);
  if (wrong.length) problems.push(`seqs not stored exactly once (seq:count): ${wrong.slice(0, 40).join(' ')}${wrong.length > 40 ? ` … (${wrong.length})` : ''}`);
  if (r.ackWentBackwards.length) problems.push(`the ack went backwards: ${JSON.stringify(r.ackWentBackwards)}`);
  // § 3.7: at most one ack per 100 ms per link, as sent (ten in any second; arrival may bunch).
  const spacing = [];
  const perSession = new Map();
  for (const a of r.acks) perSession.set(a.session, [...(perSession.get(a.session) ?? []), a.t]);
  let worstWindow = 0;
  for (const times of perSession.values()) {
    for (let i = 1; i < times.length; i++) spacing.push(times[i] - times[i - 1]);
    // Sent at most one per 100 ms, so ten fit in 900 ms and an eleventh needs 1000: in 950 ms
    // more than ten means two left less than 100 ms apart (arrival jitter allowed for).
    worstWindow = Math.max(worstWindow, maxInWindow(times, 950));
  }
  const med = median(spacing);
  const sustained = r.acks.slice(sustainedFrom).map((a) => a.t);
  const sustainedSpacing = sustained.slice(1).map((t, i) => t - sustained[i]);
  console.log(`# burst: ack ${ackAtReset} at the reset, welcome.last_seq ${welcome.last_seq}, ${resent} resent; ${r.acks.length} acks; spacing ms: median ${med.toFixed(1)}, min ${Math.min(...spacing).toFixed(1)}, max ${Math.max(...spacing).toFixed(1)}; sustained phase: ${sustained.length} acks, median ${median(sustainedSpacing).toFixed(1)} ms; most acks in 1 s: ${worstWindow}`);
  console.log(`# burst: ack spacing (ms) ${spacing.map((x) => x.toFixed(0)).join(' ')}`);
  // The reported fault was two acks 58 ms apart: each gap must be near 100 ms, not just the median
  // (70 ms leaves room for loopback jitter on a loaded machine).
  const minSpacing = Math.min(...spacing);
  if (!(med >= 90)) problems.push(`median ack spacing ${med.toFixed(1)} ms < 90 ms (§ 3.7: at most one ack per 100 ms per link)`);
  if (!(minSpacing >= 70)) problems.push(`two acks ${minSpacing.toFixed(1)} ms apart (§ 3.7: at most one ack per 100 ms per link)`);
  if (worstWindow > 10) problems.push(`${worstWindow} acks within 950 ms (§ 3.7: at most one per 100 ms as sent)`);
  assert.deepEqual(problems, [], problems.join('\n'));
  await r.close();
  note(`reset mid-burst: 300 readings with a TCP reset after 100, then 400 at 200/s; exactly once, monotonic acks, median spacing ${med.toFixed(0)} ms, at most ${worstWindow} per second`);
}));

// --------------------------------------------------------------------------------------------

test('8. onboard_calibration: advisory calibrated_on_robot, sensor trusted; the flags of § 5.10', { timeout: 30000 }, withLogs(shared, async () => {
  const now = nowS();
  const day = 86400;
  const gasSensor = (id, gas, onboard) => ({ id, type: 'gas', gas, unit: 'ppm', sensor_kind: 'electrochemical', ...(onboard ? { onboard_calibration: onboard } : {}) });
  // What § 5.10 says each sensor's readings carry. exact: these flags and no others.
  const expected = {
    mg1: { onboard: { calibrated_at: now - 10 * day, bump_tested_at: now - 3600, bump_passed: true }, exact: ['calibrated_on_robot'], trusted: true },
    mg2: { onboard: null, gas: 'H2S', includes: ['no_calibration', 'calibration_overdue', 'bump_overdue'], excludes: ['calibrated_on_robot'], trusted: false },
    mg3: { onboard: { calibrated_at: now - 10 * day, bump_tested_at: now - 3600, bump_passed: false }, exact: ['bump_failed', 'calibrated_on_robot'], trusted: false },
    mg4: { onboard: {}, exact: ['bump_overdue', 'calibrated_on_robot'], trusted: false }, // no date: not overdue
    mg5: { onboard: { calibrated_at: now - 200 * day, bump_tested_at: now - 3600 }, exact: ['calibrated_on_robot', 'calibration_overdue'], trusted: false },
    mg6: { onboard: { calibrated_at: now - 10 * day, bump_tested_at: now - 3600 }, exact: ['calibrated_on_robot', 'warming_up'], trusted: false, raw: { value: 5, unit: 'nA', uptime_s: 10 } },
  };
  const r = await connected(shared, 'onb1', { sensors: Object.entries(expected).map(([id, e]) => gasSensor(id, e.gas ?? 'CO', e.onboard)) });
  for (const [id, e] of Object.entries(expected)) {
    for (let i = 0; i < 2; i++) {
      r.send('gas', { sensor_id: id, gas: e.gas ?? 'CO', value: 1 + i, unit: 'ppm', ...(e.raw ? { raw: e.raw } : {}), odometry_pose: { x_m: 1, y_m: 1 + i } });
    }
  }
  r.send('warning', { sensor_id: 'mg1', gas: 'CO', value: 60, unit: 'ppm', level: 'A1', threshold: 35, x_m: 1, y_m: 3, odometry_pose: { x_m: 1, y_m: 3 } });
  r.send('warning', { sensor_id: 'mg2', gas: 'H2S', value: 15, unit: 'ppm', level: 'A1', threshold: 10, x_m: 1, y_m: 3, odometry_pose: { x_m: 1, y_m: 3 } });
  await r.drainOutbox();
  const problems = [];
  for (const e of r.errorsReceived()) problems.push(`refused: ${JSON.stringify(e)}`);
  const exp = await shared.readings('onb1');
  for (const c of ['sensor_flags', 'sensor_trusted']) if (!exp.header.includes(c)) problems.push(`readings export lacks ${c} (header ${exp.header.join(',')})`);
  const isTrue = (v) => /^(true|1)$/i.test(v ?? '');
  const isFalse = (v) => /^(false|0)$/i.test(v ?? '');
  const describe = (id) => `${id} (${JSON.stringify(expected[id].onboard)})`;
  for (const [id, e] of Object.entries(expected)) {
    const rows = exp.rows.filter((x) => x.sensor_id === id);
    if (rows.length !== 2) problems.push(`${id}: ${rows.length} readings in the export, sent 2`);
    for (const row of rows) {
      const flags = splitFlags(row.sensor_flags).sort();
      if (e.exact && flags.join('|') !== [...e.exact].sort().join('|')) problems.push(`${describe(id)}: sensor_flags "${row.sensor_flags}", § 5.10 says exactly ${e.exact.join('|')}`);
      for (const f of e.includes ?? []) if (!flags.includes(f)) problems.push(`${describe(id)}: sensor_flags "${row.sensor_flags}" lack ${f}`);
      for (const f of e.excludes ?? []) if (flags.includes(f)) problems.push(`${describe(id)}: sensor_flags "${row.sensor_flags}" carry ${f}`);
      if (e.trusted ? !isTrue(row.sensor_trusted) : !isFalse(row.sensor_trusted)) problems.push(`${describe(id)}: sensor_trusted "${row.sensor_trusted}", expected ${e.trusted}`);
    }
  }
  const alarms = await shared.alarmsCsv('onb1');
  const w1 = alarms.rows.find((x) => x.sensor_id === 'mg1' && x.source === 'robot');
  const w2 = alarms.rows.find((x) => x.sensor_id === 'mg2' && x.source === 'robot');
  if (!w1) problems.push(`the mg1 warning is not in the alarm CSV export: ${JSON.stringify(alarms.rows)}`);
  else {
    const untrusting = splitFlags(w1.sensor_flags).filter((f) => f !== 'calibrated_on_robot');
    if (untrusting.length) problems.push(`the mg1 warning is "sensor flagged" in the alarm CSV: sensor_flags "${w1.sensor_flags}" (§ 5.10: a declared sensor is trusted)`);
  }
  if (!w2) problems.push('the mg2 warning is not in the alarm CSV export');
  else if (!splitFlags(w2.sensor_flags).includes('no_calibration')) problems.push(`the mg2 warning's sensor_flags "${w2.sensor_flags}" lack no_calibration`);
  // § 5.10: "its alarms say 'sensor flagged' in every export" (api.md: GeoJSON sensor_trusted,
  // CAP "SENSOR FLAGGED" in the description); a declared sensor's do not.
  const geo = JSON.parse(await shared.getText('/api/alarms/export?format=geojson&robot=onb1'));
  for (const [sensor, trusted] of [['mg1', true], ['mg2', false]]) {
    const f = geo.features?.find((x) => x.properties?.sensor_id === sensor && x.properties?.source === 'robot');
    if (!f) problems.push(`GeoJSON alarm export: no ${sensor} warning`);
    else if (f.properties.sensor_trusted !== trusted) problems.push(`GeoJSON alarm export: the ${sensor} warning has sensor_trusted ${f.properties.sensor_trusted}, expected ${trusted}`);
  }
  const jsonAlarms = await shared.robotAlarms('onb1');
  for (const [sensor, flagged] of [['mg1', false], ['mg2', true]]) {
    const a = jsonAlarms.find((x) => x.sensor_id === sensor);
    if (!a) { problems.push(`/api/alarms: no ${sensor} warning`); continue; }
    const cap = await shared.getText(`/api/alarms/${a.id}/cap`);
    if (/SENSOR FLAGGED/i.test(cap) !== flagged) problems.push(`CAP of the ${sensor} warning ${flagged ? 'lacks' : 'says'} "SENSOR FLAGGED"`);
  }
  const st = await shared.robot('onb1');
  const s1 = st?.sensors?.find((x) => x.sensor_id === 'mg1');
  if (s1?.state !== 'ok') problems.push(`/api/robots: mg1 state "${s1?.state}" flags ${JSON.stringify(s1?.flags)} (§ 10.5: "calibrated on robot" and no flag)`);
  const s2 = st?.sensors?.find((x) => x.sensor_id === 'mg2');
  if (s2?.state !== 'flagged') problems.push(`/api/robots: mg2 state "${s2?.state}" (no calibration: flagged)`);
  assert.deepEqual(problems, [], problems.join('\n'));
  await r.close();
  note('onboard_calibration: calibrated_on_robot alone keeps a sensor trusted; bump_failed, bump_overdue (no bump date), calibration_overdue (200 days), warming_up; no_calibration without it; alarm CSV flags');
}));

// --------------------------------------------------------------------------------------------

test('9. robots add: the token alone on stdout (§ 3.2)', { timeout: 60000 }, async () => {
  const st = newStation('cli'); // only its directory: no station process
  const first = await cli(['robots', 'add', 'cli7', '--kind', 'ugv'], { db: st.db });
  const ctx = (r) => `exit ${r.status}\nstdout ${JSON.stringify(r.stdout)}\nstderr ${JSON.stringify(r.stderr)}`;
  assert.equal(first.status, 0, ctx(first));
  assert.match(first.stdout, /^[0-9a-f]{64}\n?$/, `one line, 64 hex digits: ${ctx(first)}`);
  assert.ok(first.stderr.trim().length > 0, `what happened goes to stderr: ${ctx(first)}`);
  const again = await cli(['robots', 'add', 'cli7', '--kind', 'ugv'], { db: st.db });
  assert.equal(again.status, 1, `the robot exists already: exit 1\n${ctx(again)}`);
  assert.equal(again.stdout, '', `nothing on stdout\n${ctx(again)}`);
  assert.ok(again.stderr.trim().length > 0, `the reason on stderr\n${ctx(again)}`);
  const bad = await cli(['robots', 'add', 'cli8', '--kind', 'boat'], { db: st.db });
  assert.equal(bad.status, 2, `bad arguments: exit 2\n${ctx(bad)}`);
  assert.equal(bad.stdout, '', `nothing on stdout\n${ctx(bad)}`);
  // A database under a regular file cannot be opened (a missing directory would be created).
  writeFileSync(join(st.dir, 'not-a-directory'), 'x');
  const nodb = await cli(['robots', 'add', 'cli9', '--kind', 'ugv'], { db: join(st.dir, 'not-a-directory', 'x.db') });
  assert.equal(nodb.status, 2, `the database cannot be opened: exit 2\n${ctx(nodb)}`);
  assert.equal(nodb.stdout, '', `nothing on stdout\n${ctx(nodb)}`);
  const rotate = await cli(['robots', 'rotate', 'cli7'], { db: st.db });
  assert.equal(rotate.status, 0, ctx(rotate));
  assert.match(rotate.stdout, /^[0-9a-f]{64}\n?$/, `rotate: same output\n${ctx(rotate)}`);
  assert.notEqual(rotate.stdout.trim(), first.stdout.trim(), 'a new token');
  const list = await cli(['robots', 'list'], { db: st.db });
  assert.equal(list.status, 0, ctx(list));
  const line = list.stdout.split('\n').find((l) => l.split('\t')[0] === 'cli7');
  assert.ok(line, `robots list has cli7: ${ctx(list)}`);
  assert.equal(line.split('\t')[1], 'ugv', `tab-separated id, kind, provisioned, last seen: ${JSON.stringify(line)}`);
  assert.ok(line.split('\t').length >= 4, `four tab-separated fields: ${JSON.stringify(line)}`);
  note('robots add/rotate/list output and exit codes');
});

// --------------------------------------------------------------------------------------------

test('10. every recorded frame validates against the schemas (both directions)', { timeout: 30000 }, () => {
  const problems = [];
  const counts = { rx: 0, tx: 0, invalidOnPurpose: 0, session: 0, skipped: 0 };
  for (const { record, expect, robot } of recorder) {
    if (expect === 'skip') { counts.skipped++; continue; }
    const r = validateFrame(record);
    const text = shorten(record.text ?? record.binary_header ?? '');
    const summary = r.errors.map((e) => `${e.instancePath || '/'} ${e.message}`).join('; ');
    if (record.dir === 'tx') {
      counts.tx++;
      if (!r.ok) problems.push(`station frame to ${robot} does not validate: ${summary}\n  ${text}`);
    } else if (expect === 'valid') {
      counts.rx++;
      if (!r.ok) problems.push(`robot frame (${robot}) does not validate: ${summary}\n  ${text}`);
    } else if (expect === 'invalid') {
      counts.invalidOnPurpose++;
      if (r.ok) problems.push(`a frame sent invalid on purpose passes the schemas (they are too lax?): ${text}`);
    } else {
      counts.session++;
    }
  }
  console.log(`# schema validation: ${counts.rx} robot frames, ${counts.tx} station frames valid-checked; ${counts.invalidOnPurpose} invalid on purpose, ${counts.session} refused for session reasons, ${counts.skipped} raw binary not representable`);
  assert.ok(counts.rx > 100 && counts.tx > 100, 'the suite recorded traffic');
  assert.deepEqual(problems, [], problems.slice(0, 30).join('\n'));
  note(`schema validation of ${counts.rx + counts.tx} frames (${counts.invalidOnPurpose} invalid on purpose checked to fail)`);
});
