// The dashboard in real Chromium (Debian's /usr/bin/chromium, driven by
// playwright-core) against the real station and simulator on loopback.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, existsSync, rmSync, openSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';

const binDir = process.env.CANARY_BIN_DIR;
assert.ok(binDir, 'CANARY_BIN_DIR must point at build/bin (run through ctest)');

const dir = mkdtempSync(join(tmpdir(), 'canary-browser-'));
const children = [];
let port = 0;
let browser;

function start(program, args, logName) {
  const log = openSync(join(dir, logName), 'a');
  const child = spawn(join(binDir, program), args, { stdio: ['ignore', log, log] });
  children.push(child);
  return child;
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

before(async () => {
  const portFile = join(dir, 'port');
  start('canary-station', ['--listen', '127.0.0.1:0', '--port-file', portFile,
    '--db', join(dir, 'canary.db')], 'station.log');
  port = await waitFor(() => existsSync(portFile) && Number(readFileSync(portFile, 'utf8')), 15000,
    'the station to listen');
  // Ten times real time: the robot reaches the first gas source in ~15 s.
  start('canary-sim', ['--station', `ws://127.0.0.1:${port}`, '--scenario', 'mine',
    '--robots', 'ugv1', '--duration', '380', '--speed', '10', '--seed', '3'], 'sim.log');
  browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
});

after(async () => {
  if (browser) await browser.close();
  for (const c of children) c.kill('SIGTERM');
  await new Promise((r) => setTimeout(r, 300));
  if (!process.env.CANARY_KEEP_TEST_DIRS) rmSync(dir, { recursive: true, force: true });
});

test('dashboard shows the robot moving, the map growing and an alarm row', async () => {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
  const pageErrors = [];
  page.on('pageerror', (e) => pageErrors.push(e.message));
  const requests = [];
  page.on('request', (r) => requests.push(r.url()));
  await page.goto(`http://127.0.0.1:${port}/`);

  await waitFor(async () => (await page.getAttribute('#conn-status', 'data-state')) === 'live',
    10000, 'the live connection');

  const row = page.locator('tr[data-robot="ugv1"]');
  await waitFor(async () => (await row.count()) === 1 && (await row.getAttribute('data-x')) !== null,
    15000, 'the robot row with a pose');
  const pose = async () => [Number(await row.getAttribute('data-x')),
    Number(await row.getAttribute('data-y'))];
  const [x0, y0] = await pose();
  const moved = await waitFor(async () => {
    const [x, y] = await pose();
    return Math.hypot(x - x0, y - y0) > 2 ? [x, y] : null;
  }, 20000, 'the robot to move 2 m');
  assert.ok(Math.hypot(moved[0] - x0, moved[1] - y0) > 2);

  // The map canvas receives tiles, draws the robot, and is not blank.
  const tiles0 = Number(await page.getAttribute('#map', 'data-tiles'));
  assert.ok(tiles0 > 0, 'tiles received');
  await waitFor(async () => Number(await page.getAttribute('#map', 'data-tiles')) > tiles0, 20000,
    'the map to grow');
  assert.equal(await page.getAttribute('#map', 'data-robots-drawn'), '1');
  const litPixels = await page.evaluate(() => {
    const c = document.querySelector('#map');
    const ctx = c.getContext('2d');
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let lit = 0;
    for (let i = 0; i < d.length; i += 4 * 7) if (d[i] + d[i + 1] + d[i + 2] > 200) lit++;
    return lit;
  });
  assert.ok(litPixels > 100, `map canvas shows walls (${litPixels} bright samples)`);

  // An alarm row appears when the robot reaches the methane feeder.
  const alarmRow = page.locator('#alarm-list tr[data-alarm-id]').first();
  await waitFor(async () => (await alarmRow.count()) > 0, 60000, 'an alarm row');
  const level = await alarmRow.getAttribute('data-level');
  assert.ok(['A1', 'A2', 'IDLH'].includes(level), `alarm level ${level}`);
  assert.ok(['CH4', 'H2S'].includes(await alarmRow.getAttribute('data-gas')));
  const text = await alarmRow.innerText();
  assert.match(text, /ugv1/);

  // Everything came from the station itself: no CDN, no outside address.
  const foreign = requests.filter((u) => !u.startsWith(`http://127.0.0.1:${port}/`) &&
    !u.startsWith(`ws://127.0.0.1:${port}/`));
  assert.deepEqual(foreign, []);
  assert.deepEqual(pageErrors, []);
  await page.screenshot({ path: join(process.env.CANARY_SCREENSHOT_DIR || dir, 'dashboard.png') });
  await page.close();
});

test('dashboard reconnects after the link drops', async () => {
  const page = await browser.newPage();
  await page.goto(`http://127.0.0.1:${port}/`);
  await waitFor(async () => (await page.getAttribute('#conn-status', 'data-state')) === 'live',
    10000, 'the live connection');
  // Take the page offline: the status must say so, then recover by itself.
  await page.context().setOffline(true);
  await waitFor(async () => (await page.getAttribute('#conn-status', 'data-state')) !== 'live',
    30000, 'the status to leave live');
  await page.context().setOffline(false);
  await waitFor(async () => (await page.getAttribute('#conn-status', 'data-state')) === 'live',
    30000, 'the status to come back live');
  await page.close();
});
