// Real traffic between the station and the simulator, captured by the
// station (--capture) and validated frame by frame against the robot link
// schemas (docs/schema/robot-link/), so docs/robot-link.md and the code
// cannot drift apart. Run through ctest (CANARY_BIN_DIR=build/bin).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, openSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { DEFAULT_SCHEMA_DIR, loadSchemas, validateCapture, formatSummary } from './robot_link_schema.mjs';

const binDir = process.env.CANARY_BIN_DIR;
assert.ok(binDir, 'CANARY_BIN_DIR must point at build/bin (run through ctest)');
const schemaDir = process.env.CANARY_SOURCE_DIR
  ? join(process.env.CANARY_SOURCE_DIR, 'docs/schema/robot-link') : DEFAULT_SCHEMA_DIR;

const dir = mkdtempSync(join(tmpdir(), 'canary-schema-'));
const db = join(dir, 'canary.db');
const capturePath = join(dir, 'capture.jsonl');
const children = [];
let failed = false;
let station;
let stationExit;
let port = 0;

function start(program, args, logName) {
  const log = openSync(join(dir, logName), 'a');
  const child = spawn(join(binDir, program), args, { stdio: ['ignore', log, log] });
  const exit = new Promise((resolve) => child.on('exit', (code, signal) => resolve({ code, signal })));
  children.push(child);
  return { child, exit };
}

async function waitFor(predicate, timeoutMs, what) {
  const deadline = Date.now() + timeoutMs;
  while (Date.now() < deadline) {
    const value = await predicate();
    if (value) return value;
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
}

function within(promise, timeoutMs, what) {
  let timer;
  return Promise.race([
    promise,
    new Promise((_, reject) => { timer = setTimeout(() => reject(new Error(`timed out after ${timeoutMs} ms waiting for ${what}`)), timeoutMs); }),
  ]).finally(() => clearTimeout(timer));
}

function logTail(name, lines = 40) {
  const path = join(dir, name);
  if (!existsSync(path)) return `(${name}: none)`;
  return `--- ${name} ---\n${readFileSync(path, 'utf8').split('\n').slice(-lines).join('\n')}`;
}

// Logs the test operator in; the session cookie and CSRF token for postCommand.
let session = null;
async function login() {
  const res = await fetch(`http://127.0.0.1:${port}/api/login`, {
    method: 'POST', headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ name: 'schema-op', password: 'schema operator password' }),
  });
  const body = await res.json();
  assert.equal(res.status, 200, `login: ${JSON.stringify(body)}`);
  session = { cookie: res.headers.get('set-cookie').split(';')[0], csrf: body.csrf_token };
}

// POSTs an operator command, retrying while the robot is not connected yet
// (404 before its first hello, 409 while its link is down); returns the 202
// response's body.
async function postCommand(command, args) {
  const url = `http://127.0.0.1:${port}/api/robots/ugv1/commands`;
  const deadline = Date.now() + 20000;
  let last = '';
  while (Date.now() < deadline) {
    let res;
    try {
      res = await fetch(url, {
        method: 'POST',
        headers: { 'content-type': 'application/json', cookie: session.cookie, 'x-csrf-token': session.csrf },
        body: JSON.stringify({ command, args }),
      });
    } catch (e) {
      last = e.message;
      await new Promise((r) => setTimeout(r, 100));
      continue;
    }
    const body = await res.text();
    if (res.status === 202) return JSON.parse(body);
    last = `${res.status} ${body}`;
    if (res.status !== 409 && res.status !== 404) throw new Error(`POST ${command}: ${last}`);
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`timed out waiting for the station to take ${command} (last answer: ${last})`);
}

before(() => {
  try {
    loadSchemas(schemaDir);
    mkdirSync(join(dir, 'tokens'));
    const add = spawnSync(join(binDir, 'canary-station'), ['robots', 'add', 'ugv1', '--kind', 'ugv', '--db', db],
      { encoding: 'utf8', timeout: 15000 });
    assert.equal(add.status, 0, `robots add failed: ${add.stderr}`);
    // The token alone on stdout; the file holds it without a newline.
    const token = add.stdout.trim();
    assert.match(token, /^\S{16,128}$/, `robots add printed the token alone: ${JSON.stringify(add.stdout)}`);
    writeFileSync(join(dir, 'tokens', 'ugv1.token'), token);
    const uav = spawnSync(join(binDir, 'canary-station'), ['robots', 'add', 'mav1', '--kind', 'uav', '--db', db],
      { encoding: 'utf8', timeout: 15000 });
    assert.equal(uav.status, 0, `robots add mav1 failed: ${uav.stderr}`);
    writeFileSync(join(dir, 'tokens', 'mav1.token'), uav.stdout.trim());
    const op = spawnSync(join(binDir, 'canary-station'), ['users', 'add', 'schema-op', '--role', 'operator', '--db', db],
      { encoding: 'utf8', timeout: 15000, input: 'schema operator password\n' });
    assert.equal(op.status, 0, `users add failed: ${op.stderr}`);
  } catch (e) {
    failed = true;
    throw e;
  }
});

after(async () => {
  for (const c of children) if (c.exitCode === null && c.signalCode === null) c.kill('SIGTERM');
  await new Promise((r) => setTimeout(r, 300));
  if (failed || process.env.CANARY_KEEP_TEST_DIRS) {
    console.log(`test files kept in ${dir}`);
  } else {
    rmSync(dir, { recursive: true, force: true });
  }
});

test('every frame between the station and the simulator matches the schemas', async () => {
  try {
    const portFile = join(dir, 'port');
    ({ child: station, exit: stationExit } = start('canary-station', ['--listen', '127.0.0.1:0',
      '--port-file', portFile, '--db', db, '--capture', capturePath], 'station.log'));
    port = await waitFor(() => existsSync(portFile) && Number(readFileSync(portFile, 'utf8')), 15000,
      'the station to listen');
    await login();

    // 60 s of the mine at ten times real time.
    const sim = start('canary-sim', ['--station', `ws://127.0.0.1:${port}`, '--scenario', 'mine',
      '--robots', 'ugv1', '--token-dir', join(dir, 'tokens'), '--duration', '60', '--speed', '10',
      '--seed', '3'], 'sim.log');

    const stop = await postCommand('stop', {});
    await new Promise((r) => setTimeout(r, 1500));
    const explore = await postCommand('explore', {});

    const simExit = await within(sim.exit, 120000, 'the simulator to finish');
    assert.deepEqual(simExit, { code: 0, signal: null }, `simulator exit\n${logTail('sim.log')}`);

    // Real stereo pairs (EuRoC, ../shared/datasets) as binary stereo_frame messages.
    const mav0 = join(process.env.CANARY_SOURCE_DIR || '', '..', 'shared', 'datasets', 'vision',
      'euroc_v1_01', 'micro_static', 'mav0');
    if (existsSync(mav0)) {
      const replay = start('canary-replay', ['--stereo', mav0, '--station', `ws://127.0.0.1:${port}`,
        '--robot', 'mav1', '--kind', 'uav', '--speed', '0', '--token-file',
        join(dir, 'tokens', 'mav1.token')], 'replay.log');
      const replayExit = await within(replay.exit, 60000, 'the stereo replay to finish');
      assert.deepEqual(replayExit, { code: 0, signal: null }, `replay exit\n${logTail('replay.log')}`);
    }

    station.kill('SIGTERM');
    const exit = await within(stationExit, 15000, 'the station to stop after SIGTERM');
    assert.deepEqual(exit, { code: 0, signal: null }, `station exit\n${logTail('station.log')}`);

    assert.ok(existsSync(capturePath), 'the station wrote the capture');
    const result = validateCapture(capturePath);
    const summary = formatSummary(result);
    console.log(summary);

    assert.deepEqual(result.badLines, [], 'every capture line is a JSON record');
    assert.deepEqual(result.badRecords, [], 'every capture record has dir, t, session and a frame');
    const expected = {
      rx: ['hello', 'heartbeat', 'time_reply', 'status', 'odometry', 'laser_scan', 'heading', 'gas', 'command_state', 'imu', 'gps', 'point_cloud',
        // Stereo pairs come only from the EuRoC dataset, absent from a checkout without ../shared.
        ...(existsSync(mav0) ? ['stereo_frame'] : [])],
      tx: ['welcome', 'ack', 'time_sync', 'command'],
    };
    const missing = [];
    for (const [direction, types] of Object.entries(expected)) {
      for (const type of types) {
        if (!(result.counts[direction][type]?.total > 0)) missing.push(`${direction} ${type}`);
      }
    }
    assert.deepEqual(missing, [], `frame types captured\n${summary}`);
    assert.deepEqual(result.invalidTx.map((f) => `record ${f.index} ${f.type}: ${f.summary}`), [],
      'every station frame is valid');
    // The simulator sends no bad input.
    assert.deepEqual(result.invalidRx.map((f) => `record ${f.index} ${f.type} seq ${f.seq}: ${f.summary}`), [],
      'every robot frame is valid');
    assert.deepEqual(result.unansweredInvalid, []);

    // Both operator commands went to the robot, which answered them.
    const frames = readFileSync(capturePath, 'utf8').split('\n').filter(Boolean).map((l) => JSON.parse(l))
      .filter((r) => typeof r.text === 'string').map((r) => ({ dir: r.dir, frame: JSON.parse(r.text) }));
    for (const [name, posted] of [['stop', stop], ['explore', explore]]) {
      const sent = frames.filter((f) => f.dir === 'tx' && f.frame.type === 'command' && f.frame.command === name);
      assert.ok(sent.length > 0, `a ${name} command frame was sent`);
      const id = posted?.command_id ?? sent[0].frame.command_id;
      assert.ok(sent.some((f) => f.frame.command_id === id), `the ${name} frame carries the posted command_id ${id}`);
      assert.ok(frames.some((f) => f.dir === 'rx' && f.frame.type === 'command_state' && f.frame.data.command_id === id),
        `the robot answered ${name} (${id}) with command_state`);
    }
  } catch (e) {
    failed = true;
    console.log(logTail('station.log'));
    console.log(logTail('sim.log'));
    throw e;
  }
});
