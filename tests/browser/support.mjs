// What the browser tests share: a scratch directory with a station database, the station's and
// simulator's processes (logs in the directory), the station's CLI, Chromium, and the login.
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, openSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';

export const binDir = process.env.CANARY_BIN_DIR;
assert.ok(binDir, 'CANARY_BIN_DIR must point at build/bin (run through ctest)');
export const sourceDir = process.env.CANARY_SOURCE_DIR || join(import.meta.dirname, '..', '..');

export async function waitFor(predicate, timeoutMs, what) {
  const deadline = Date.now() + timeoutMs;
  while (Date.now() < deadline) {
    const value = await predicate();
    if (value) return value;
    await new Promise((r) => setTimeout(r, 100));
  }
  throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
}

// A test run's directory and processes; stop() ends them and removes the directory (kept with
// CANARY_KEEP_TEST_DIRS=1).
export class TestRun {
  constructor(prefix) {
    this.dir = mkdtempSync(join(tmpdir(), prefix));
    this.db = join(this.dir, 'canary.db');
    this.children = [];
    this.origin = '';
  }

  start(program, args, logName) {
    const log = openSync(join(this.dir, logName), 'a');
    const child = spawn(join(binDir, program), args, { stdio: ['ignore', log, log] });
    this.children.push(child);
    return child;
  }

  // canary-station's CLI on this run's database; its stdout.
  cli(args, input) {
    const r = spawnSync(join(binDir, 'canary-station'), [...args, '--db', this.db],
      { encoding: 'utf8', input, timeout: 30000 });
    assert.equal(r.status, 0, `canary-station ${args.join(' ')} failed: ${r.stderr}`);
    return r.stdout.trim();
  }

  // The station on a free loopback port; resolves to its origin.
  async startStation(extraArgs = []) {
    const portFile = join(this.dir, 'port');
    this.start('canary-station', ['--listen', '127.0.0.1:0', '--port-file', portFile, '--db', this.db,
      ...extraArgs], 'station.log');
    const port = await waitFor(() => existsSync(portFile) && Number(readFileSync(portFile, 'utf8')),
      15000, 'the station to listen');
    this.origin = `http://127.0.0.1:${port}`;
    this.port = port;
    return this.origin;
  }

  async stop() {
    for (const c of this.children) c.kill('SIGTERM');
    await new Promise((r) => setTimeout(r, 300));
    if (!process.env.CANARY_KEEP_TEST_DIRS) rmSync(this.dir, { recursive: true, force: true });
  }
}

export function launchChromium() {
  return chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
}

// Logs 'user' in through the login page; page errors and console errors go to 'problems'.
export async function login(page, origin, user, problems) {
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
  await page.goto(`${origin}/`);
  await page.waitForURL((u) => u.pathname === '/login.html', { timeout: 10000 });
  await page.fill('#login-name', user.name);
  await page.fill('#login-password', user.password);
  await page.click('#login-submit');
  await page.waitForURL((u) => u.pathname === '/', { timeout: 15000 });
}
