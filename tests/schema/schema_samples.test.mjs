// The robot link schemas (docs/schema/robot-link/) against hand-written
// frames taken from docs/robot-link.md: every valid sample passes, every
// invalid one fails with an error naming the field. No binaries needed:
//   node --test tests/schema/schema_samples.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readdirSync, readFileSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, relative } from 'node:path';
import Ajv2020 from 'ajv/dist/2020.js';
import {
  DEFAULT_SCHEMA_DIR, loadSchemas, validateFrame, checkCapture, validateCapture, formatSummary,
} from './robot_link_schema.mjs';

const STAMP = 1797052180.25;
let nextSeq = 1;

// A capture record of a robot text frame.
function rx(type, data, envelope = {}) {
  const seq = ['hello', 'heartbeat', 'time_reply'].includes(type) ? 0 : nextSeq++;
  const frame = { v: 1, type, robot: 'ugv1', seq, stamp: STAMP, data, ...envelope };
  return { t: 1797052180.3, dir: 'rx', session: 1, text: JSON.stringify(frame) };
}
// A capture record of a robot binary frame.
function rxBinary(type, data, blobBytes, extra = {}) {
  const header = JSON.stringify({ v: 1, type, robot: 'ugv1', seq: nextSeq++, stamp: STAMP, data });
  return {
    t: 1797052180.3, dir: 'rx', session: 1, binary_header: header, blob_bytes: blobBytes,
    frame_bytes: 8 + Buffer.byteLength(header) + blobBytes, ...extra,
  };
}
// A capture record of a station frame.
function tx(frame) {
  return { t: 1797052180.4, dir: 'tx', session: 1, text: JSON.stringify({ v: 1, ...frame }) };
}
// A record whose frame text is given verbatim.
function raw(dir, text) {
  return { t: 1797052180.3, dir, session: 1, text };
}

function expectValid(record, what) {
  const r = validateFrame(record);
  assert.ok(r.ok, `${what} should be valid: ${JSON.stringify(r.errors)}\n${record.text ?? record.binary_header}`);
}
// Some error must name 'field': a string is a path (one or more segments,
// "ranges_m/1") within the error's instancePath, or the property a
// "required" error names; a RegExp must match an error's message.
function names(e, field) {
  if (field instanceof RegExp) return field.test(e.message);
  return `${e.instancePath}/`.includes(`/${field}/`) || e.message.includes(`'${field}'`);
}
function expectInvalid(record, field, what) {
  const r = validateFrame(record);
  assert.equal(r.ok, false, `${what} should be invalid`);
  const named = r.errors.some((e) => names(e, field));
  assert.ok(named, `${what}: no error names ${field}: ${JSON.stringify(r.errors)}`);
}

// --- Valid samples, from the spec's examples and tables. -------------------

const hello = {
  kind: 'ugv', token: 'Qm9vdHN0cmFwVG9rZW4tZm9yLXVndjEtMDEyMzQ1Njc4OQ', boot_id: 'ugv1-boot.2026_11-03',
  software: 'canary-sim 0.2.0',
  sensors: [
    { id: 'laser0', type: 'laser' },
    { id: 'ch4', type: 'gas', gas: 'CH4', unit: '%LEL', sensor_kind: 'catalytic' },
    { id: 'h2s', type: 'gas', gas: 'H2S', unit: 'ppm', sensor_kind: 'electrochemical' },
    { id: 'compass', type: 'compass', gas: null, unit: null, sensor_kind: null },
    { id: 'cam0', type: 'camera' }, { id: 'tof', type: 'depth' }, { id: 'gnss', type: 'gps' },
    { id: 'wheel', type: 'odometry' }, { id: 'imu0', type: 'imu' },
  ],
};
const laser = {
  sensor_id: 'laser0', angle_min_rad: -1.5, angle_max_rad: 1.5, angle_increment_rad: 0.5,
  time_increment_s: 0.0001, scan_time_s: 0.1, range_min_m: 0.1, range_max_m: 30,
  ranges_m: [1.2, 2, null, 30.5, 0, 4.5, 12], intensities: [1, 2, 0, 3, 4, 5, 6],
};
const gas = { sensor_id: 'ch4', gas: 'CH4', value: 12.5, unit: '%LEL', sensor_kind: 'catalytic' };
const warning = {
  sensor_id: 'h2s', gas: 'H2S', value: 12, unit: 'ppm', level: 'A2', threshold: 10,
  x_m: 12.0, y_m: -4.5, z_m: 0.3, lat_deg: 50.9, lon_deg: 13.34,
};
const stereo = {
  camera_id: 'cam0', calibration: 'euroc_v1_01', encoding: 'mono8', width: 752, height: 480,
  left_bytes: 752 * 480, right_bytes: 752 * 480,
};
const cloud = { sensor_id: 'tof', frame: 'base', fields: 'xyz', points: 100, width: 10, height: 10 };
const command = (name, args) => tx({
  type: 'command', command_id: '17', command: name, args, issued: 1797052180.2,
});

const validSamples = {
  'robot/hello': [rx('hello', hello), rx('hello', { ...hello, software: null, sensors: [] }),
    rx('hello', { ...hello, kind: 'uav', token: 'x'.repeat(16), boot_id: 'a' }),
    // sensors may be left out; a newer robot's sensor type is listed, not refused.
    rx('hello', { kind: 'ugv', token: hello.token, boot_id: 'b' }),
    rx('hello', { ...hello, sensors: [{ id: 'radar0', type: 'radar' }] }),
    rx('hello', { ...hello, sensors: [{ id: 'g', type: 'gas', gas: 'CO', unit: 'ppm', onboard_calibration: {} },
      { id: 'h', type: 'gas', onboard_calibration: { calibrated_at: 1790000000, bump_tested_at: 1797000000, bump_passed: false } }] })],
  'robot/heartbeat': [rx('heartbeat', { uptime_s: 12.5 }), rx('heartbeat', {}), rx('heartbeat', { uptime_s: null })],
  'robot/time_reply': [rx('time_reply', { t1: 1797052180.1, t2: 1797052180.2, t3: 1797052180.2 })],
  'robot/status': [
    rx('status', { battery_pct: 87.5, battery_v: 24.1, link_quality_pct: 90, mode: 'autonomous', faults: ['laser_timeout'] }),
    rx('status', { battery_pct: 0, mode: 'emergency_stop' }),
    ...['idle', 'manual', 'returning', 'stopped', 'fault'].map((mode) => rx('status', { battery_pct: 100, mode, faults: [] })),
  ],
  'robot/odometry': [
    rx('odometry', { x_m: 12.0, y_m: 4.5, z_m: 0, yaw_rad: 1.57, linear_mps: 0.8, angular_radps: -0.1 }),
    rx('odometry', { x_m: -100000, y_m: 100000, yaw_rad: -4 * Math.PI, z_m: null }),
  ],
  'robot/laser_scan': [
    rx('laser_scan', laser),
    rx('laser_scan', { ...laser, ranges_m: laser.ranges_m.slice(0, 6), intensities: null }), // -1 is allowed
    rx('laser_scan', { ...laser, intensities: [] }), // § 5.6: empty means none
    rx('laser_scan', { sensor_id: 'l', angle_min_rad: 1, angle_max_rad: -1, angle_increment_rad: -1,
      range_min_m: 0, range_max_m: 1000, ranges_m: [1, 2, 3] }),
    rx('laser_scan', { ...laser, ranges_m: new Array(8192).fill(1), intensities: undefined,
      angle_min_rad: -Math.PI, angle_max_rad: Math.PI, angle_increment_rad: (2 * Math.PI) / 8191 }),
  ],
  'robot/imu': [
    rx('imu', { orientation_xyzw: [0, 0, Math.SQRT1_2, Math.SQRT1_2], angular_velocity_radps: [0.01, -0.02, 0.3],
      linear_acceleration_mps2: [0.1, 0, 9.81] }),
    rx('imu', { orientation_xyzw: null, angular_velocity_radps: [0, 0, 0], linear_acceleration_mps2: [0, 0, 0] }),
    rx('imu', { orientation_xyzw: [0, 0, 0, 1.009], angular_velocity_radps: [100, -100, 0],
      linear_acceleration_mps2: [1000, -1000, 0] }),
  ],
  'robot/heading': [rx('heading', { yaw_rad: -0.25 })],
  'robot/gps': [
    rx('gps', { status: 0, lat_deg: 50.9, lon_deg: 13.34, alt_m: 412.5,
      position_covariance_m2: [1, 0, 0, 0, 1, 0, 0, 0, 4], covariance_type: 2 }),
    rx('gps', { status: -1, lat_deg: -90, lon_deg: 180, alt_m: -10000 }),
  ],
  'robot/gas': [
    rx('gas', gas), rx('gas', { sensor_id: 'h2s', gas: 'H2S', value: 1000000, unit: 'ppm' }),
    rx('gas', { sensor_id: 'o2', gas: 'O2', value: 100, unit: '%vol', sensor_kind: 'paramagnetic' }),
    rx('gas', { sensor_id: 'voc', gas: 'C3H8', value: 250, unit: 'ppb', sensor_kind: null }),
    // A raw signal alone, and beside a value.
    rx('gas', { sensor_id: 'co', gas: 'CO', unit: 'ppm', sensor_kind: 'electrochemical',
      raw: { value: 7.42, unit: 'uA', temperature_c: 21.5, humidity_pct: 40, uptime_s: 600 } }),
    rx('gas', { sensor_id: 'so2', gas: 'SO2', value: 3.1, unit: 'ppm', raw: { value: -12.5, unit: 'mV' } }),
    // With the robot's own odometry pose (§ 3.10), bare and with a covariance.
    rx('gas', { ...gas, odometry_pose: { x_m: 12.5, y_m: -3.25 } }),
    rx('gas', { ...gas, odometry_pose: { x_m: 1, y_m: 2, z_m: 1.8, yaw_rad: -0.5,
      covariance: [0.04, 0.001, 0, 0.001, 0.04, 0, 0, 0, 0.01] } }),
    rx('gas', { ...gas, odometry_pose: null }),
  ],
  'robot/warning': [rx('warning', warning),
    rx('warning', { ...warning, unit: '%vol', value: 2.5, lat_deg: null, lon_deg: null, z_m: null, level: 'IDLH' }),
    rx('warning', { ...warning, odometry_pose: { x_m: 3, y_m: 4, yaw_rad: 1 } })],
  'robot/command_state': [
    rx('command_state', { command_id: '17', state: 'accepted' }),
    rx('command_state', { command_id: '17', state: 'running', progress_pct: 42, message: null }),
    rx('command_state', { command_id: '18', state: 'rejected', message: 'no path to the goal' }),
    ...['done', 'failed', 'cancelled'].map((state) => rx('command_state', { command_id: '17', state })),
  ],
  'robot/stereo_frame': [
    rxBinary('stereo_frame', stereo, 2 * 752 * 480),
    rxBinary('stereo_frame', { ...stereo, encoding: 'png', left_bytes: 1000, right_bytes: 1200 }, 2200),
  ],
  'robot/point_cloud': [
    rxBinary('point_cloud', cloud, 100 * 12),
    rxBinary('point_cloud', { sensor_id: 'tof', frame: 'site', fields: 'xyzi', points: 349525 }, 349525 * 16, { frame_bytes: undefined }),
  ],
  'station/welcome': [raw('tx',
    '{"v":1,"type":"welcome","station":"canary","version":"0.2.0","protocol":1,"robot":"ugv1","last_seq":0,"server_time":1797052180.2}')],
  'station/ack': [tx({ type: 'ack', seq: 42 }), tx({ type: 'ack', seq: 0 })],
  'station/error': [
    raw('tx', '{"v":1,"type":"error","code":"bad_field","message":"field \'data.value\' must be a number","seq":17}'),
    tx({ type: 'error', code: 'bad_json', message: 'not a JSON object', seq: null }),
  ],
  'station/time_sync': [tx({ type: 'time_sync', t1: 1797052180.2 })],
  'station/command': [
    raw('tx', '{"v":1,"type":"command","command_id":"17","command":"go_to_pose","args":{"x_m":12.0,"y_m":4.5},"issued":1797052180.2}'),
    command('go_to_pose', { x_m: 1, y_m: 2, yaw_rad: 3 }),
    command('follow_path', { path: [[0, 0], [1.5, 2], [3, 4]] }),
    command('stop', {}), command('return_home', {}), command('explore', {}),
    command('explore', { bounds: { min_x_m: -10, min_y_m: -5, max_x_m: 40, max_y_m: 25 } }),
    command('set_thresholds', { thresholds: [{ gas: 'CH4', unit: '%LEL', a1: 10, a2: 20, idlh: 50 },
      { gas: 'O2', unit: '%vol', a1: 19.5, a2: 18 }] }),
  ],
};

// --- Invalid samples: [record, field the error must name, what]. ----------

const env = (type, data, envelope) => rx(type, data, envelope);
const invalidSamples = {
  'robot/hello': [
    [rx('hello', { ...hello, token: 'short' }), 'token', 'token under 16'],
    [rx('hello', { ...hello, token: 'x'.repeat(129) }), 'token', 'token over 128'],
    [rx('hello', { ...hello, kind: 'ship' }), 'kind', 'unknown kind'],
    [rx('hello', { ...hello, boot_id: 'boot id!' }), 'boot_id', 'boot_id pattern'],
    [rx('hello', { ...hello, boot_id: 'b'.repeat(65) }), 'boot_id', 'boot_id over 64'],
    [rx('hello', { kind: 'ugv', token: hello.token, sensors: [] }), 'boot_id', 'boot_id missing'],
    [rx('hello', { ...hello, sensors: [{ id: 'x', type: 'sonar array' }] }), 'sensors/0/type', 'sensor type not a name'],
    [rx('hello', { ...hello, sensors: [{ id: 'x', type: 'laser', onboard_calibration: {} }] }), 'sensors/0/type', 'onboard calibration of a laser'],
    [rx('hello', { ...hello, sensors: [{ id: 'x', type: 'gas', onboard_calibration: { bump_passed: true } }] }), 'sensors/0/onboard_calibration', 'bump_passed without bump_tested_at'],
    [rx('gas', { sensor_id: 'g', gas: 'CH4', value: 1, unit: 'ppm', odometry_pose: { x_m: 1 } }), 'odometry_pose', 'odometry pose without y_m'],
    [rx('gas', { sensor_id: 'g', gas: 'CH4', value: 1, unit: 'ppm', odometry_pose: { x_m: 1, y_m: 2, covariance: [-1, 0, 0, 0, 1, 0, 0, 0, 1] } }), 'odometry_pose', 'negative variance'],
    [rx('hello', { ...hello, sensors: new Array(65).fill({ id: 'x', type: 'gas' }) }), 'sensors', 'over 64 sensors'],
    [rx('hello', { ...hello, sensors: [{ id: 'x', type: 'gas', unit: 'mg/m3' }] }), 'sensors/0/unit', 'sensor unit enum'],
    [rx('hello', { ...hello, software: 's'.repeat(65) }), 'software', 'software over 64'],
    [rx('hello', hello, { seq: 5 }), 'seq', 'hello with seq 5'],
  ],
  'robot/heartbeat': [
    [rx('heartbeat', { uptime_s: -1 }), 'uptime_s', 'negative uptime'],
    [rx('heartbeat', { uptime_s: '12' }), 'uptime_s', 'string uptime'],
    [rx('heartbeat', {}, { seq: 3 }), 'seq', 'heartbeat with seq 3'],
  ],
  'robot/time_reply': [
    [rx('time_reply', { t1: 1797052180.1, t2: 1797052180.2 }), 't3', 't3 missing'],
    [rx('time_reply', { t1: 1797052180.1, t2: 1797052180.2, t3: 1797052180.1 }), 't3', 't3 before t2'],
    [rx('time_reply', { t1: 'now', t2: 1797052180.2, t3: 1797052180.3 }), 't1', 'string t1'],
    [rx('time_reply', { t1: 1, t2: 2, t3: 3 }, { seq: 9 }), 'seq', 'time_reply with seq 9'],
  ],
  'robot/status': [
    [rx('status', { battery_pct: 101, mode: 'idle' }), 'battery_pct', 'battery over 100'],
    [rx('status', { battery_pct: 50, mode: 'sleeping' }), 'mode', 'unknown mode'],
    [rx('status', { battery_pct: 50 }), 'mode', 'mode missing'],
    [rx('status', { battery_pct: 50, mode: 'idle', faults: new Array(17).fill('f') }), 'faults', 'over 16 faults'],
    [rx('status', { battery_pct: 50, mode: 'idle', faults: ['f'.repeat(65)] }), 'faults/0', 'fault over 64'],
    [rx('status', { battery_pct: 50, mode: 'idle', link_quality_pct: -1 }), 'link_quality_pct', 'negative link quality'],
  ],
  'robot/odometry': [
    [rx('odometry', { x_m: 100001, y_m: 0, yaw_rad: 0 }), 'x_m', 'x beyond 100 km'],
    [rx('odometry', { x_m: 0, y_m: 0, yaw_rad: 13 }), 'yaw_rad', 'yaw beyond 4π'],
    [rx('odometry', { x_m: 0, yaw_rad: 0 }), 'y_m', 'y missing'],
    [rx('odometry', { x_m: 0, y_m: 0, yaw_rad: 0, linear_mps: 51 }), 'linear_mps', 'linear over 50'],
    [rx('odometry', { x_m: 0, y_m: 0, yaw_rad: 0, angular_radps: -21 }), 'angular_radps', 'angular over 20'],
    [rx('odometry', { x_m: 0, y_m: 0, yaw_rad: 0, z_m: 10001 }), 'z_m', 'z beyond 10 km'],
    [rx('odometry', { x_m: 'NaN', y_m: 0, yaw_rad: 0 }), 'x_m', 'NaN as a string'],
  ],
  'robot/laser_scan': [
    [rx('laser_scan', { ...laser, ranges_m: [1, 2, 3], intensities: null }), 'ranges_m', 'wrong length (extra check)'],
    [rx('laser_scan', { ...laser, ranges_m: [...laser.ranges_m, 1, 1], intensities: null }), 'ranges_m', 'length +2 (extra check)'],
    [rx('laser_scan', { ...laser, range_max_m: 0.05 }), 'range_max_m', 'range_max below range_min (extra check)'],
    [rx('laser_scan', { ...laser, range_max_m: 0.1 }), 'range_max_m', 'range_max equal to range_min (extra check)'],
    [rx('laser_scan', { ...laser, angle_increment_rad: 0 }), 'angle_increment_rad', 'zero increment'],
    [rx('laser_scan', { ...laser, angle_increment_rad: 4 }), 'angle_increment_rad', 'increment over π'],
    [rx('laser_scan', { ...laser, angle_min_rad: -7 }), 'angle_min_rad', 'angle beyond 2π'],
    [rx('laser_scan', { ...laser, ranges_m: [1, -2, 1, 1, 1, 1, 1] }), 'ranges_m/1', 'negative range'],
    [rx('laser_scan', { ...laser, ranges_m: [1, 'inf', 1, 1, 1, 1, 1] }), 'ranges_m/1', 'string range'],
    [rx('laser_scan', { ...laser, ranges_m: [], intensities: null }), 'ranges_m', 'empty ranges'],
    [rx('laser_scan', { ...laser, ranges_m: new Array(8193).fill(1), intensities: null, angle_min_rad: 0,
      angle_max_rad: 8192 * 0.0005, angle_increment_rad: 0.0005 }), 'ranges_m', 'over 8192 ranges'],
    [rx('laser_scan', { ...laser, intensities: [1, 2] }), 'intensities', 'intensities length (extra check)'],
    [rx('laser_scan', { ...laser, intensities: [1, 2, null, 3, 4, 5, 6] }), 'intensities/2', 'null intensity'],
    [rx('laser_scan', { ...laser, range_min_m: 1001 }), 'range_min_m', 'range_min over 1000'],
    [rx('laser_scan', { ...laser, scan_time_s: 61 }), 'scan_time_s', 'scan time over 60'],
    [rx('laser_scan', { ...laser, time_increment_s: 1.5 }), 'time_increment_s', 'time increment over 1'],
    [rx('laser_scan', { ...laser, sensor_id: undefined }), 'sensor_id', 'sensor_id missing'],
  ],
  'robot/imu': [
    [rx('imu', { orientation_xyzw: [0, 0, 0, 0.5], angular_velocity_radps: [0, 0, 0], linear_acceleration_mps2: [0, 0, 9.8] }),
      'orientation_xyzw', 'quaternion not unit (extra check)'],
    [rx('imu', { orientation_xyzw: [0, 0, 0, 1.02], angular_velocity_radps: [0, 0, 0], linear_acceleration_mps2: [0, 0, 9.8] }),
      'orientation_xyzw', 'quaternion 2 % long'],
    [rx('imu', { orientation_xyzw: [0, 0, 1], angular_velocity_radps: [0, 0, 0], linear_acceleration_mps2: [0, 0, 9.8] }),
      'orientation_xyzw', 'quaternion of 3'],
    [rx('imu', { angular_velocity_radps: [0, 0], linear_acceleration_mps2: [0, 0, 9.8] }),
      'angular_velocity_radps', 'angular velocity of 2'],
    [rx('imu', { angular_velocity_radps: [0, 0, 101], linear_acceleration_mps2: [0, 0, 9.8] }),
      'angular_velocity_radps/2', 'angular velocity over 100'],
    [rx('imu', { angular_velocity_radps: [0, 0, 0], linear_acceleration_mps2: [0, '0', 9.8] }),
      'linear_acceleration_mps2/1', 'string acceleration'],
    [rx('imu', { angular_velocity_radps: [0, 0, 0] }), 'linear_acceleration_mps2', 'acceleration missing'],
  ],
  'robot/heading': [
    [rx('heading', { yaw_rad: -12.6 }), 'yaw_rad', 'yaw beyond 4π'],
    [rx('heading', {}), 'yaw_rad', 'yaw missing'],
    [rx('heading', { yaw_rad: null }), 'yaw_rad', 'yaw null'],
  ],
  'robot/gps': [
    [rx('gps', { status: 3, lat_deg: 0, lon_deg: 0, alt_m: 0 }), 'status', 'status 3'],
    [rx('gps', { status: 0.5, lat_deg: 0, lon_deg: 0, alt_m: 0 }), 'status', 'fractional status'],
    [rx('gps', { status: 0, lat_deg: 91, lon_deg: 0, alt_m: 0 }), 'lat_deg', 'latitude over 90'],
    [rx('gps', { status: 0, lat_deg: 0, lon_deg: -181, alt_m: 0 }), 'lon_deg', 'longitude under -180'],
    [rx('gps', { status: 0, lat_deg: 0, lon_deg: 0, alt_m: -10001 }), 'alt_m', 'altitude under -10 km'],
    [rx('gps', { status: 0, lat_deg: 0, lon_deg: 0 }), 'alt_m', 'altitude missing'],
    [rx('gps', { status: 0, lat_deg: 0, lon_deg: 0, alt_m: 0, position_covariance_m2: [1, 0, 0, 0, 1, 0, 0, 0] }),
      'position_covariance_m2', 'covariance of 8'],
    [rx('gps', { status: 0, lat_deg: 0, lon_deg: 0, alt_m: 0, covariance_type: 4 }), 'covariance_type', 'covariance type 4'],
  ],
  'robot/gas': [
    [rx('gas', { ...gas, unit: '%vol', value: 100.5 }), 'value', 'value over 100 %vol'],
    [rx('gas', { ...gas, unit: '%LEL', value: 101 }), 'value', 'value over 100 %LEL'],
    [rx('gas', { ...gas, unit: 'ppm', value: 1000001 }), 'value', 'value over 10^6'],
    [rx('gas', { ...gas, value: -1 }), 'value', 'negative value'],
    [rx('gas', { ...gas, value: '12' }), 'value', 'string value'],
    [rx('gas', { ...gas, unit: 'mg/m3' }), 'unit', 'unknown unit'],
    [rx('gas', { ...gas, sensor_kind: 'optical' }), 'sensor_kind', 'unknown sensor kind'],
    [rx('gas', { ...gas, gas: 'CH 4' }), 'gas', 'formula pattern'],
    [rx('gas', { ...gas, gas: 'C'.repeat(17) }), 'gas', 'formula over 16'],
    [rx('gas', { ...gas, sensor_id: '' }), 'sensor_id', 'empty sensor_id'],
    [rx('gas', { ...gas, sensor_id: 's'.repeat(33) }), 'sensor_id', 'sensor_id over 32'],
    [rx('gas', { gas: 'CH4', value: 1, unit: 'ppm' }), 'sensor_id', 'sensor_id missing'],
    [rx('gas', { sensor_id: 'co', gas: 'CO', unit: 'ppm' }), /value|raw/, 'neither value nor raw'],
    [rx('gas', { ...gas, raw: { value: 3, unit: 'mA' } }), 'unit', 'unknown signal unit'],
    [rx('gas', { ...gas, raw: { unit: 'uA' } }), 'raw', 'raw value missing'],
    [rx('gas', { ...gas, raw: { value: 3, unit: 'uA', temperature_c: 400 } }), 'temperature_c',
      'cell temperature over 150 C'],
  ],
  'robot/warning': [
    [rx('warning', { ...warning, level: 'A3' }), 'level', 'unknown level'],
    [rx('warning', { ...warning, x_m: undefined }), 'x_m', 'x missing'],
    [rx('warning', { ...warning, threshold: -1 }), 'threshold', 'negative threshold'],
    [rx('warning', { ...warning, unit: '%vol', value: 150 }), 'value', 'value over 100 %vol'],
    [rx('warning', { ...warning, lon_deg: undefined }), 'lon_deg', 'lat without lon'],
    [rx('warning', { ...warning, lat_deg: 95 }), 'lat_deg', 'latitude over 90'],
  ],
  'robot/command_state': [
    [rx('command_state', { command_id: '17', state: 'sent' }), 'state', 'station-only state'],
    [rx('command_state', { command_id: '', state: 'done' }), 'command_id', 'empty command_id'],
    [rx('command_state', { command_id: 'c'.repeat(65), state: 'done' }), 'command_id', 'command_id over 64'],
    [rx('command_state', { command_id: '17', state: 'running', progress_pct: 100.1 }), 'progress_pct', 'progress over 100'],
    [rx('command_state', { command_id: '17', state: 'failed', message: 'm'.repeat(257) }), 'message', 'message over 256'],
    [rx('command_state', { state: 'done' }), 'command_id', 'command_id missing'],
  ],
  'robot/stereo_frame': [
    [rxBinary('stereo_frame', { ...stereo, left_bytes: 1000 }, 1000 + 752 * 480), 'left_bytes', 'mono8 left_bytes ≠ w×h (extra check)'],
    [rxBinary('stereo_frame', stereo, 2 * 752 * 480 - 1), 'blob_bytes', 'blob length ≠ left + right (extra check)'],
    [rxBinary('stereo_frame', { ...stereo, encoding: 'bayer' }, 2 * 752 * 480), 'encoding', 'unknown encoding'],
    [rxBinary('stereo_frame', { ...stereo, width: 4097, left_bytes: 4097, right_bytes: 4097, encoding: 'png' }, 8194), 'width', 'width over 4096'],
    [rxBinary('stereo_frame', { ...stereo, calibration: '' }, 2 * 752 * 480), 'calibration', 'empty calibration'],
    [rx('stereo_frame', stereo), 'type', 'stereo_frame as a text frame'],
    [rxBinary('stereo_frame', stereo, 2 * 752 * 480, { frame_bytes: 12 }), 'frame_bytes', 'frame_bytes ≠ 8 + H + blob'],
  ],
  'robot/point_cloud': [
    [rxBinary('point_cloud', cloud, 100 * 16), 'blob_bytes', 'blob length ≠ points × 12 (extra check)'],
    [rxBinary('point_cloud', { ...cloud, width: 10, height: 9 }, 100 * 12), 'width', 'organized cloud w×h ≠ points (extra check)'],
    [rxBinary('point_cloud', { ...cloud, points: 349526, width: null, height: null }, 349526 * 12), 'points', 'over 349,525 points'],
    [rxBinary('point_cloud', { ...cloud, points: 0, width: null, height: null }, 0), 'points', 'zero points'],
    [rxBinary('point_cloud', { ...cloud, frame: 'map' }, 100 * 12), 'frame', 'unknown frame'],
    [rxBinary('point_cloud', { ...cloud, fields: 'xyzrgb' }, 100 * 12), 'fields', 'unknown fields'],
    [rxBinary('heading', { yaw_rad: 0 }, 0), 'type', 'binary frame of a text type'],
  ],
  'station/welcome': [
    [tx({ type: 'welcome', station: 'canary', version: '0.2.0', protocol: 2, robot: 'ugv1', last_seq: 0, server_time: 1797052180 }),
      'protocol', 'protocol 2'],
    [tx({ type: 'welcome', station: 'canary', version: '0.2.0', protocol: 1, robot: 'ugv1', server_time: 1797052180 }),
      'last_seq', 'last_seq missing'],
    [tx({ type: 'welcome', station: 'canary', version: '0.2.0', protocol: 1, robot: 'ugv 1', last_seq: 0, server_time: 1797052180 }),
      'robot', 'robot id pattern'],
    [raw('tx', '{"type":"welcome","station":"canary","version":"0.2.0","protocol":1,"robot":"ugv1","last_seq":0,"server_time":1797052180}'),
      'v', 'v missing'],
  ],
  'station/ack': [
    [tx({ type: 'ack', seq: -1 }), 'seq', 'negative seq'],
    [tx({ type: 'ack', seq: '42' }), 'seq', 'string seq'],
    [tx({ type: 'ack' }), 'seq', 'seq missing'],
    [tx({ type: 'ack', seq: 2 ** 53 }), 'seq', 'seq over 2^53-1'],
  ],
  'station/error': [
    [tx({ type: 'error', code: 'stale_seq', message: 'x', seq: 3 }), 'code', 'retired code'],
    [tx({ type: 'error', code: 'bad_field', message: 'x' }), 'seq', 'seq missing (must be integer or null)'],
    [tx({ type: 'error', code: 'bad_field', message: 'x', seq: 1.5 }), 'seq', 'fractional seq'],
    [tx({ type: 'error', code: 'bad_field', seq: 3 }), 'message', 'message missing'],
  ],
  'station/time_sync': [
    [tx({ type: 'time_sync' }), 't1', 't1 missing'],
    [tx({ type: 'time_sync', t1: 0 }), 't1', 't1 zero'],
    [tx({ type: 'time_sync', t1: '1797052180' }), 't1', 'string t1'],
  ],
  'station/command': [
    [command('dance', {}), 'command', 'unknown command'],
    [command('go_to_pose', { x_m: 1 }), 'y_m', 'go_to_pose without y_m'],
    [command('go_to_pose', { x_m: 1, y_m: 2, yaw_rad: 20 }), 'yaw_rad', 'go_to_pose yaw beyond 4π'],
    [command('follow_path', { path: [] }), 'path', 'empty path'],
    [command('follow_path', { path: [[1, 2, 3]] }), 'path/0', 'path point of 3'],
    [command('follow_path', { path: new Array(1001).fill([0, 0]) }), 'path', 'path over 1000 points'],
    [command('explore', { bounds: { min_x_m: 0, min_y_m: 0, max_x_m: 10 } }), 'max_y_m', 'bounds incomplete'],
    [command('explore', { bounds: { min_x_m: 10, min_y_m: 0, max_x_m: 5, max_y_m: 10 } }), 'max_x_m', 'bounds inverted (extra check)'],
    [command('set_thresholds', { thresholds: [] }), 'thresholds', 'no thresholds'],
    [command('set_thresholds', { thresholds: [{ gas: 'CH4', unit: 'ppm', a1: 10 }] }), 'a2', 'threshold without a2'],
    [command('set_thresholds', { thresholds: [{ gas: 'CH4', unit: 'mg', a1: 1, a2: 2 }] }), 'unit', 'threshold unit enum'],
    [command('set_thresholds', { thresholds: new Array(17).fill({ gas: 'CH4', unit: 'ppm', a1: 1, a2: 2 }) }), 'thresholds', 'over 16 thresholds'],
    [command('stop', null), 'args', 'args null'],
    [tx({ type: 'command', command_id: '17', command: 'stop', args: {} }), 'issued', 'issued missing'],
    [tx({ type: 'command', command_id: '', command: 'stop', args: {}, issued: 1797052180 }), 'command_id', 'empty command_id'],
  ],
};

// Envelope rules, shown on odometry (any robot type would do).
const odo = { x_m: 1, y_m: 2, yaw_rad: 0 };
const envelopeInvalid = [
  [env('odometry', odo, { v: 2 }), 'v', 'v 2'],
  [env('odometry', odo, { v: '1' }), 'v', 'v as a string'],
  [env('odometry', odo, { robot: 'ugv 1' }), 'robot', 'robot id with a space'],
  [env('odometry', odo, { robot: 'r'.repeat(33) }), 'robot', 'robot id over 32'],
  [env('odometry', odo, { robot: '' }), 'robot', 'empty robot id'],
  [env('odometry', odo, { seq: -1 }), 'seq', 'negative seq'],
  [env('odometry', odo, { seq: 1.5 }), 'seq', 'fractional seq'],
  [env('odometry', odo, { seq: 0 }), 'seq', 'seq 0 on a sequenced type'],
  [env('heartbeat', {}, { seq: 42 }), 'seq', 'a seq on an unsequenced type'],
  [env('odometry', odo, { seq: 2 ** 53 }), 'seq', 'seq 2^53'],
  [env('odometry', odo, { stamp: 0 }), 'stamp', 'stamp 0'],
  [env('odometry', odo, { stamp: 4102444800 }), 'stamp', 'stamp 4102444800'],
  [env('odometry', odo, { stamp: '1797052180' }), 'stamp', 'string stamp'],
  [env('odometry', odo, { stamp: undefined }), 'stamp', 'stamp missing'],
  [env('odometry', undefined), 'data', 'data missing'],
  [env('odometry', [1, 2]), 'data', 'data an array'],
  [env('flying_saucer', {}), 'type', 'unknown robot type'],
  [raw('rx', '{"v":1,"type":"odometry","robot":"ugv1","seq":1,"stamp":NaN,"data":{}}'), /not JSON/, 'NaN (not JSON)'],
  [raw('rx', '[1,2,3]'), /not a JSON object/, 'not an object'],
  [raw('rx', JSON.stringify({ v: 1, type: 'gas', robot: 'ugv1', seq: 1, stamp: STAMP,
    data: { ...gas, sensor_id: 'x'.repeat(300 * 1024) } })), /over 256 KiB/, 'text frame over 256 KiB'],
  [raw('tx', '{"v":1,"type":"pong"}'), 'type', 'unknown station type'],
];

test('every schema file compiles in Ajv strict mode and is listed in index.json', () => {
  const { index, robot, station } = loadSchemas(DEFAULT_SCHEMA_DIR);
  const listed = new Set([index.envelope, ...Object.values(index.robot), ...Object.values(index.station)]);
  const onDisk = [];
  const walk = (d) => {
    for (const name of readdirSync(d)) {
      const p = join(d, name);
      if (statSync(p).isDirectory()) walk(p);
      else if (name.endsWith('.json') && name !== 'index.json') onDisk.push(relative(DEFAULT_SCHEMA_DIR, p));
    }
  };
  walk(DEFAULT_SCHEMA_DIR);
  assert.deepEqual(onDisk.sort(), [...listed].sort());
  assert.deepEqual(Object.keys(robot).sort(), ['command_state', 'gas', 'gps', 'heading', 'heartbeat', 'hello',
    'imu', 'laser_scan', 'odometry', 'point_cloud', 'status', 'stereo_frame', 'time_reply', 'warning']);
  assert.deepEqual(Object.keys(station).sort(), ['ack', 'command', 'error', 'time_sync', 'welcome']);
  // Independently of loadSchemas: a fresh strict Ajv compiles each file.
  const ajv = new Ajv2020({ strict: true });
  const docs = [...listed].map((f) => JSON.parse(readFileSync(join(DEFAULT_SCHEMA_DIR, f), 'utf8')));
  for (const d of docs) {
    assert.equal(d.$schema, 'https://json-schema.org/draft/2020-12/schema');
    assert.equal(d.additionalProperties, undefined, `${d.$id} must not refuse unknown fields`);
    ajv.addSchema(d);
  }
  for (const d of docs) assert.equal(typeof ajv.getSchema(d.$id), 'function', d.$id);
  // No additionalProperties: false anywhere (unknown fields are ignored, § 2).
  for (const f of listed) {
    assert.doesNotMatch(readFileSync(join(DEFAULT_SCHEMA_DIR, f), 'utf8'), /"additionalProperties"\s*:\s*false/, f);
  }
});

test('valid samples from the spec validate', () => {
  for (const [schema, samples] of Object.entries(validSamples)) {
    assert.ok(samples.length > 0, schema);
    samples.forEach((s, i) => expectValid(s, `${schema} sample ${i}`));
  }
  // Every message schema has samples.
  const { index } = loadSchemas();
  const all = [...Object.keys(index.robot).map((t) => `robot/${t}`), ...Object.keys(index.station).map((t) => `station/${t}`)];
  assert.deepEqual(Object.keys(validSamples).sort(), all.sort());
  assert.deepEqual(Object.keys(invalidSamples).sort(), all.sort());
});

test('unknown fields are ignored in the envelope and in data', () => {
  expectValid(rx('odometry', { ...odo, covariance: [1, 2, 3] }, { priority: 'high' }), 'extra fields');
  expectValid(tx({ type: 'ack', seq: 3, note: 'x' }), 'extra station field');
  expectValid(command('go_to_pose', { x_m: 1, y_m: 2, speed_mps: 1 }), 'extra command arg');
});

test('invalid samples fail with an error naming the field', () => {
  for (const [schema, samples] of Object.entries(invalidSamples)) {
    assert.ok(samples.length >= 2, `${schema} needs at least two invalid samples`);
    for (const [record, field, what] of samples) expectInvalid(record, field, `${schema}: ${what}`);
  }
});

test('envelope rules: version, robot id, seq, stamp, data, type', () => {
  for (const [record, field, what] of envelopeInvalid) expectInvalid(record, field, `envelope: ${what}`);
  // 1.0 is an integer in JSON Schema (and to JSON.parse).
  expectValid(raw('rx', `{"v":1.0,"type":"heading","robot":"ugv1","seq":3.0,"stamp":${STAMP},"data":{"yaw_rad":0}}`), 'v 1.0');
});

test('errors carry instancePath and a readable message', () => {
  const r = validateFrame(rx('gas', { ...gas, value: 'high' }));
  assert.equal(r.ok, false);
  assert.equal(r.type, 'gas');
  const e = r.errors.find((x) => x.instancePath === '/data/value');
  assert.ok(e, JSON.stringify(r.errors));
  assert.match(e.message, /number/);
  const u = validateFrame(rx('gas', { ...gas, unit: 'mg' })).errors.find((x) => x.instancePath === '/data/unit');
  assert.match(u.message, /ppm/);
});

test('validateFrame reports the seq the station can read', () => {
  assert.equal(validateFrame(rx('odometry', { x_m: 'a' }, { seq: 77 })).seq, 77);
  assert.equal(validateFrame(rx('odometry', odo, { seq: -3 })).seq, null);
  assert.equal(validateFrame(raw('rx', 'not json')).seq, null);
  assert.equal(validateFrame(rx('hello', { ...hello, token: 'x' })).seq, 0);
  assert.equal(validateFrame(tx({ type: 'error', code: 'bad_json', message: 'm', seq: null })).seq, null);
});

test('malformed capture records are invalid', () => {
  expectInvalid({ t: 1, dir: 'up', session: 1, text: '{}' }, 'dir', 'bad dir');
  expectInvalid({ t: 1, dir: 'rx', session: 1 }, /exactly one of text, binary_header/, 'no frame');
  expectInvalid({ dir: 'rx', session: 1, text: '{}' }, 't', 'no t');
  expectInvalid({ ...rxBinary('point_cloud', cloud, 1200), dir: 'tx' }, /no binary frames/, 'binary tx');
  expectInvalid({ ...rxBinary('point_cloud', cloud, 1200), binary_header: '1' }, 'binary_header', 'one-byte header');
});

test('checkCapture: invalid rx answered or not, invalid tx, session rules', () => {
  const s = (record, session) => ({ ...record, session });
  const welcome = (session) => s(tx({ type: 'welcome', station: 'canary', version: '0.2.0', protocol: 1,
    robot: 'ugv1', last_seq: 0, server_time: 1797052180.2 }), session);
  const error = (session, code, seq) => s(tx({ type: 'error', code, message: code, seq }), session);
  const records = [
    s(rx('odometry', odo, { seq: 1 }), 1), //                       0 before hello
    error(1, 'hello_required', 1), //                               1 answers 0
    s(rx('hello', hello), 1), //                                    2
    welcome(1), //                                                  3
    s(rx('gas', { ...gas, value: 'x' }, { seq: 5 }), 1), //          4 invalid, answered by 5
    error(1, 'bad_field', 5), //                                    5
    s(raw('rx', '{"v":1,'), 1), //                                  6 unreadable, answered by 7
    error(1, 'bad_json', null), //                                  7
    s(rx('laser_scan', { ...laser, ranges_m: [1] }, { seq: 6 }), 1), // 8 invalid, unanswered
    error(1, 'bad_field', 99), //                                   9 answers nothing
    s(rx('heading', { yaw_rad: 0 }, { seq: 7, robot: 'ugv2' }), 1), // 10 robot mismatch, answered by 11
    error(1, 'robot_mismatch', 7), //                               11
    s(rx('hello', hello), 2), //                                    12 other session
    error(1, 'bad_field', 20), //                                   13 session 1, does not answer 14
    s(rx('gas', { ...gas, value: -5 }, { seq: 20 }), 2), //         14 unanswered (no error in session 2)
    s(tx({ type: 'ack', seq: -1 }), 2), //                          15 invalid tx
    s(rx('heading', { yaw_rad: 0 }, { seq: 21 }), 2), //            16 valid
    s(rx('gas', { ...gas, value: -5 }, { seq: 22 }), 2), //         17 invalid, answered by the later 18
    error(2, 'bad_field', 22), //                                   18
    s(rx('gas', { ...gas, value: -5 }, { seq: 22 }), 2), //         19 same seq again: 18 is used up
  ];
  const c = checkCapture(records);
  assert.deepEqual(c.invalidRx.map((e) => e.index), [0, 4, 6, 8, 10, 14, 17, 19]);
  assert.deepEqual(c.unansweredInvalid.map((e) => e.index), [8, 14, 19]);
  assert.deepEqual(c.invalidTx.map((e) => e.index), [15]);
  assert.equal(c.invalidRx.find((e) => e.index === 6).seq, null);
  assert.match(c.invalidRx.find((e) => e.index === 0).summary, /hello_required/);
  assert.match(c.invalidRx.find((e) => e.index === 10).summary, /robot_mismatch/);
  assert.deepEqual(c.counts.rx.gas, { total: 4, invalid: 4 });
  assert.deepEqual(c.counts.rx.heading, { total: 2, invalid: 1 });
  assert.deepEqual(c.counts.rx['(unreadable)'], { total: 1, invalid: 1 });
  assert.deepEqual(c.counts.tx.error, { total: 7, invalid: 0 });
  assert.deepEqual(c.counts.tx.ack, { total: 1, invalid: 1 });
  assert.deepEqual(c.badRecords, []);
});

test('validateCapture reads a JSON Lines capture', () => {
  const dir = mkdtempSync(join(tmpdir(), 'canary-schema-'));
  try {
    const path = join(dir, 'capture.jsonl');
    const lines = [
      rx('hello', hello),
      tx({ type: 'welcome', station: 'canary', version: '0.2.0', protocol: 1, robot: 'ugv1', last_seq: 0, server_time: 1797052180.2 }),
      tx({ type: 'time_sync', t1: 1797052180.2 }),
      rx('time_reply', { t1: 1797052180.2, t2: 1797052180.25, t3: 1797052180.26 }),
      rx('odometry', odo),
      rxBinary('point_cloud', cloud, 1200),
      tx({ type: 'ack', seq: nextSeq - 1 }),
    ].map((r) => JSON.stringify(r));
    writeFileSync(path, `${lines.join('\n')}\nnot a record\n\n`);
    const result = validateCapture(path);
    assert.equal(result.records, 7);
    assert.deepEqual(result.badLines.map((b) => b.line), [8]);
    assert.deepEqual(result.invalidRx, []);
    assert.deepEqual(result.invalidTx, []);
    assert.deepEqual(result.failures, []);
    assert.equal(result.counts.rx.point_cloud.total, 1);
    assert.match(formatSummary(result), /rx point_cloud\s+1/);
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});
