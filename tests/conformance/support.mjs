// What the conformance suite needs besides the robot: a station process on its own scratch
// database (the CLI to provision it, its HTTP API with a logged-in operator and admin), a CSV
// reader for the exports, and a few numeric helpers. Everything here follows docs/api.md and
// docs/robot-link.md; nothing reads the station's code.
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, openSync, readFileSync, rmSync, unlinkSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export const binDir = process.env.CANARY_BIN_DIR;
assert.ok(binDir, 'CANARY_BIN_DIR must point at build/bin');
export const sourceDir = process.env.CANARY_SOURCE_DIR || join(import.meta.dirname, '..', '..');

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export async function waitFor(predicate, timeoutMs, what) {
  const deadline = Date.now() + timeoutMs;
  while (Date.now() < deadline) {
    const value = await predicate();
    if (value) return value;
    await sleep(50);
  }
  throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
}

// The binaries are rebuilt by another engineer while this suite runs: a binary that is missing or
// being relinked (ETXTBSY) is waited for rather than failed on.
async function binaryReady(program, timeoutMs = 60000) {
  const path = join(binDir, program);
  await waitFor(() => {
    if (!existsSync(path)) return false;
    const r = spawnSync(path, ['--version'], { encoding: 'utf8', timeout: 10000 });
    return r.status === 0;
  }, timeoutMs, `${path} to be runnable`);
  return path;
}

// canary-station's CLI: {status, stdout, stderr}. Retries while the binary is being relinked.
export async function cli(args, { input, db } = {}) {
  const path = await binaryReady('canary-station');
  const full = db ? [...args, '--db', db] : args;
  for (let attempt = 0; ; attempt++) {
    const r = spawnSync(path, full, { encoding: 'utf8', input, timeout: 30000 });
    if (r.error && (r.error.code === 'ETXTBSY' || r.error.code === 'ENOENT') && attempt < 20) {
      await sleep(1000);
      continue;
    }
    return { status: r.status, stdout: r.stdout ?? '', stderr: r.stderr ?? '', error: r.error };
  }
}

export const OPERATOR = { name: 'conf-op', password: 'conformance operator pw', role: 'operator' };
export const ADMIN = { name: 'conf-admin', password: 'conformance admin pw 1', role: 'admin' };

// One station process on its own database. start() may be called again after stop() (the restart
// test): the same database, a new port.
export class Station {
  constructor(name) {
    this.name = name;
    this.dir = mkdtempSync(join(tmpdir(), `canary-conformance-${name}-`));
    this.db = join(this.dir, 'canary.db');
    this.child = null;
    this.exit = null;
    this.port = 0;
    this.starts = 0;
    this.sessions = {};
    this.failed = false;
  }

  async createUsers() {
    for (const u of [OPERATOR, ADMIN]) {
      const r = await cli(['users', 'add', u.name, '--role', u.role], { input: `${u.password}\n`, db: this.db });
      assert.equal(r.status, 0, `users add ${u.name}: ${r.stderr}`);
    }
  }

  async start() {
    const path = await binaryReady('canary-station');
    this.starts++;
    const portFile = join(this.dir, `port-${this.starts}`);
    if (existsSync(portFile)) unlinkSync(portFile);
    const log = openSync(join(this.dir, 'station.log'), 'a');
    this.child = spawn(path, ['--listen', '127.0.0.1:0', '--port-file', portFile, '--db', this.db],
      { stdio: ['ignore', log, log] });
    this.exit = new Promise((resolve) => this.child.on('exit', (code, signal) => resolve({ code, signal })));
    this.port = await waitFor(() => existsSync(portFile) && Number(readFileSync(portFile, 'utf8')), 20000,
      `station ${this.name} to listen`);
    this.sessions = {};
    await this.login(OPERATOR);
    await this.login(ADMIN);
    return this;
  }

  get httpUrl() { return `http://127.0.0.1:${this.port}`; }
  get robotUrl() { return `ws://127.0.0.1:${this.port}`; }

  // SIGTERM (a graceful stop, § 1) and the exit status.
  async stop(signal = 'SIGTERM') {
    if (!this.child || this.child.exitCode !== null || this.child.signalCode !== null) return this.exit;
    this.child.kill(signal);
    let timer;
    const result = await Promise.race([this.exit, new Promise((r) => { timer = setTimeout(() => r(null), 20000); })]);
    clearTimeout(timer);
    if (!result) {
      this.child.kill('SIGKILL');
      return { code: null, signal: 'SIGKILL', timedOut: true };
    }
    return result;
  }

  logText() {
    const path = join(this.dir, 'station.log');
    return existsSync(path) ? readFileSync(path, 'utf8') : '';
  }

  logTail(lines = 60) {
    const path = join(this.dir, 'station.log');
    if (!existsSync(path)) return '(no station log)';
    return `--- ${this.name} station.log ---\n${readFileSync(path, 'utf8').split('\n').slice(-lines).join('\n')}`;
  }

  cleanup() {
    if (this.failed || process.env.CANARY_KEEP_TEST_DIRS) {
      console.log(`# station ${this.name}: files kept in ${this.dir}`);
    } else {
      rmSync(this.dir, { recursive: true, force: true });
    }
  }

  // POST /api/login (api.md § Sessions): the session cookie and the CSRF token.
  async login(user) {
    const res = await fetch(`${this.httpUrl}/api/login`, {
      method: 'POST', headers: { 'content-type': 'application/json' },
      body: JSON.stringify({ name: user.name, password: user.password }),
    });
    const body = await res.json();
    assert.equal(res.status, 200, `login ${user.name}: ${JSON.stringify(body)}`);
    this.sessions[user.role] = { cookie: res.headers.get('set-cookie').split(';')[0], csrf: body.csrf_token };
  }

  async request(method, path, { body, as = 'operator', raw = false } = {}) {
    const s = this.sessions[as];
    const headers = { cookie: s.cookie };
    if (method !== 'GET') {
      headers['x-csrf-token'] = s.csrf;
      headers['content-type'] = 'application/json';
    }
    const res = await fetch(`${this.httpUrl}${path}`, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    const text = await res.text();
    let json = null;
    if (!raw) { try { json = JSON.parse(text); } catch { /* not JSON */ } }
    return { status: res.status, text, json, headers: res.headers };
  }

  async getJson(path) {
    const r = await this.request('GET', path);
    assert.equal(r.status, 200, `GET ${path}: ${r.status} ${r.text.slice(0, 500)}`);
    return r.json;
  }

  async getText(path) {
    const r = await this.request('GET', path, { raw: true });
    assert.equal(r.status, 200, `GET ${path}: ${r.status} ${r.text.slice(0, 500)}`);
    return r.text;
  }

  // POST /api/robots as admin (api.md): provisions a robot, returns its token.
  async provision(id, kind = 'ugv') {
    const r = await this.request('POST', '/api/robots', { body: { id, kind }, as: 'admin' });
    assert.ok(r.status >= 200 && r.status < 300, `POST /api/robots ${id}: ${r.status} ${r.text}`);
    assert.match(r.json?.token ?? '', /^\S{16,128}$/, `POST /api/robots ${id} returned a token: ${r.text}`);
    return r.json.token;
  }

  async robot(id) {
    const body = await this.getJson('/api/robots');
    return body.robots.find((r) => r.id === id) ?? null;
  }

  async health() {
    return this.getJson('/api/health');
  }

  async robotAlarms(robotId) {
    const body = await this.getJson(`/api/alarms?robot=${encodeURIComponent(robotId)}&source=robot&limit=1000`);
    return body.alarms;
  }

  // GET /api/readings/export?format=csv&robot=ID, parsed: {header, rows: [{column: value}]}.
  async readings(robotId) {
    return csvObjects(await this.getText(`/api/readings/export?format=csv&robot=${encodeURIComponent(robotId)}&limit=1000000`));
  }

  async alarmsCsv(robotId) {
    return csvObjects(await this.getText(`/api/alarms/export?format=csv&robot=${encodeURIComponent(robotId)}`));
  }
}

// RFC 4180 (api.md: CRLF rows, a header row, quoted fields with doubled quotes).
export function parseCsv(text) {
  const rows = [];
  let row = [];
  let field = '';
  let quoted = false;
  for (let i = 0; i < text.length; i++) {
    const c = text[i];
    if (quoted) {
      if (c === '"') {
        if (text[i + 1] === '"') { field += '"'; i++; } else quoted = false;
      } else field += c;
    } else if (c === '"') quoted = true;
    else if (c === ',') { row.push(field); field = ''; }
    else if (c === '\n' || c === '\r') {
      if (c === '\r' && text[i + 1] === '\n') i++;
      row.push(field); rows.push(row); row = []; field = '';
    } else field += c;
  }
  if (field !== '' || row.length) { row.push(field); rows.push(row); }
  return rows;
}

export function csvObjects(text) {
  const rows = parseCsv(text);
  const header = rows[0] ?? [];
  return {
    header,
    rows: rows.slice(1).filter((r) => r.length > 1 || r[0] !== '')
      .map((r) => Object.fromEntries(header.map((h, i) => [h, r[i] ?? '']))),
  };
}

export const splitFlags = (s) => (s ?? '').split(/[|;, ]+/).filter(Boolean);

export function median(xs) {
  if (!xs.length) return NaN;
  const s = [...xs].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
}

// The most events (times in ms) in any window of `windowMs`.
export function maxInWindow(times, windowMs) {
  const t = [...times].sort((a, b) => a - b);
  let best = 0;
  for (let i = 0, j = 0; i < t.length; i++) {
    while (t[i] - t[j] >= windowMs) j++;
    best = Math.max(best, i - j + 1);
  }
  return best;
}

// A polyline driven at constant speed: the pose after `distance` metres (yaw along the segment).
export function poseAlong(path, distance) {
  let left = Math.max(0, distance);
  for (let i = 0; i + 1 < path.length; i++) {
    const [x0, y0] = path[i];
    const [x1, y1] = path[i + 1];
    const len = Math.hypot(x1 - x0, y1 - y0);
    const yaw = Math.atan2(y1 - y0, x1 - x0);
    if (left <= len || i + 2 === path.length) {
      const f = Math.min(1, left / len);
      return { x: x0 + f * (x1 - x0), y: y0 + f * (y1 - y0), yaw };
    }
    left -= len;
  }
  const [x, y] = path[path.length - 1];
  return { x, y, yaw: 0 };
}
