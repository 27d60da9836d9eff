// The dashboard in real Chromium (Debian's /usr/bin/chromium, driven by
// playwright-core) against the real station and simulator on loopback.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { mkdtempSync, mkdirSync, readFileSync, existsSync, rmSync, openSync, writeFileSync } from 'node:fs';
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

// Robots must be provisioned: `robots add` prints the token alone on stdout.
function provision(id, kind, db) {
  const add = spawnSync(join(binDir, 'canary-station'), ['robots', 'add', id, '--kind', kind, '--db', db],
    { encoding: 'utf8', timeout: 15000 });
  assert.equal(add.status, 0, `robots add ${id} failed: ${add.stderr}`);
  const token = add.stdout.trim();
  assert.match(token, /^\S{16,128}$/, `robots add printed the token alone: ${JSON.stringify(add.stdout)}`);
  writeFileSync(join(dir, 'tokens', `${id}.token`), token);
}

before(async () => {
  const db = join(dir, 'canary.db');
  mkdirSync(join(dir, 'tokens'));
  provision('ugv1', 'ugv', db);
  const portFile = join(dir, 'port');
  start('canary-station', ['--listen', '127.0.0.1:0', '--port-file', portFile,
    '--db', db], 'station.log');
  port = await waitFor(() => existsSync(portFile) && Number(readFileSync(portFile, 'utf8')), 15000,
    'the station to listen');
  // Ten times real time: the robot reaches the first gas source in ~15 s. The duration outlasts
  // the tests (which need the robot connected for commands); `after` stops the simulator.
  start('canary-sim', ['--station', `ws://127.0.0.1:${port}`, '--scenario', 'mine',
    '--robots', 'ugv1', '--token-dir', join(dir, 'tokens'), '--duration', '900', '--speed', '10',
    '--seed', '3'], 'sim.log');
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

// Page errors, console errors and dialogs (the dashboard must never alert()) fail the test.
function watchPage(page) {
  const problems = [];
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
  });
  page.on('dialog', (d) => {
    problems.push(`dialog (${d.type()}): ${d.message()}`);
    d.dismiss().catch(() => {});
  });
  return problems;
}

test('dashboard shows the robot moving, the map growing, alarm rows and commands', async () => {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
  const pageErrors = watchPage(page);
  const requests = [];
  page.on('request', (r) => requests.push(r.url()));
  await page.goto(`http://127.0.0.1:${port}/`);

  await waitFor(async () => (await page.getAttribute('#conn-status', 'data-state')) === 'live',
    10000, 'the live connection');

  const row = page.locator('#robot-list tr[data-robot="ugv1"]');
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
  // Robot-side warnings (source "robot": the simulator raises its own at the feeder) carry a
  // "robot" tag; the station's own alarms do not.
  const alarmRows = () => page.locator('#alarm-list tr[data-alarm-id]').evaluateAll((trs) =>
    trs.map((t) => ({ source: t.dataset.source, tagged: t.querySelector('.src-robot') !== null })));
  const rows = await waitFor(async () => {
    const r = await alarmRows();
    return r.some((a) => a.source === 'station') && r.some((a) => a.source === 'robot') ? r : null;
  }, 30000, 'alarm rows of both sources');
  for (const a of rows) assert.equal(a.tagged, a.source === 'robot', JSON.stringify(a));

  // The robot row shows its status: a battery percentage and a mode.
  await waitFor(async () => (await row.getAttribute('data-battery')) !== null
    && (await row.getAttribute('data-mode')) !== null, 10000, 'the robot status');
  assert.match(await row.locator('.batt-pct').innerText(), /^\d{1,3} %$/);
  const battery = Number(await row.getAttribute('data-battery'));
  assert.ok(battery > 0 && battery <= 100, `battery ${battery}`);
  const modes = { idle: 'IDLE', manual: 'MANUAL', autonomous: 'AUTO', returning: 'RETURNING',
    stopped: 'STOPPED', emergency_stop: 'E-STOP', fault: 'FAULT' };
  const mode = await row.getAttribute('data-mode');
  assert.ok(mode in modes, `mode ${mode}`);
  assert.equal(await row.locator('.badge.mode').innerText(), modes[mode]);

  // Select the robot in the list; the command panel follows the selection.
  await row.click();
  assert.equal(await row.getAttribute('aria-selected'), 'true');
  const panel = page.locator('#command-panel');
  assert.equal(await panel.locator('.cmd-robot').innerText(), 'ugv1');
  const buttons = await panel.locator('button[data-command]').evaluateAll((bs) => bs.map((b) => b.dataset.command));
  assert.deepEqual(buttons, ['stop', 'return_home', 'explore', 'go_to_pose'], 'Stop comes first');
  const result = panel.locator('.cmd-result');

  // Stop: the POST's answer shows at once, its row appears and reaches "done" through `command`
  // frames (the 202 says "sent"; the simulator answers accepted, running, then done at rest).
  const stop = panel.locator('button[data-command="stop"]');
  await waitFor(() => stop.isEnabled(), 5000, 'Stop to be enabled');
  await stop.click();
  const stopId = await waitFor(() => result.getAttribute('data-command-id'), 5000, 'the station to take the stop');
  assert.equal(await result.getAttribute('data-command'), 'stop');
  const stopRow = page.locator(`#command-list tr[data-command-id="${stopId}"]`);
  await waitFor(async () => (await stopRow.count()) === 1, 5000, 'the stop row');
  assert.equal(await stopRow.getAttribute('data-command'), 'stop');
  assert.equal(await stopRow.getAttribute('data-robot'), 'ugv1');
  await waitFor(async () => (await stopRow.getAttribute('data-state')) === 'done', 15000, 'the stop to reach done');
  assert.match(await stopRow.locator('.cmd-state').innerText(), /^DONE$/);
  await waitFor(async () => (await result.getAttribute('data-outcome')) === 'ok', 5000, 'the panel to show done');
  await waitFor(async () => (await row.getAttribute('data-mode')) === 'stopped', 10000, 'the robot to report stopped');

  // "Go to…": armed, Escape cancels; armed again, a map click sends go_to_pose to that point.
  await page.click('#map-zoom-out'); // leaves auto-fit, so the view holds still; keeps the robot in view
  const goTo = panel.locator('button[data-command="go_to_pose"]');
  await goTo.click();
  assert.equal(await goTo.getAttribute('aria-pressed'), 'true');
  assert.ok(await page.locator('#map-armed').isVisible(), 'the armed banner');
  await page.keyboard.press('Escape');
  assert.equal(await goTo.getAttribute('aria-pressed'), 'false');
  assert.ok(await page.locator('#map-armed').isHidden());
  await goTo.click();
  const { view, at } = await page.evaluate(() => ({
    view: window.canaryState.view, at: window.canaryState.robots[0].pose,
  }));
  const target = [at.x_m + 1.5 * Math.cos(at.yaw_rad), at.y_m + 1.5 * Math.sin(at.yaw_rad)];
  const box = await page.locator('#map').boundingBox();
  await page.mouse.click(box.x + view.width / 2 + (target[0] - view.cx) * view.scale,
    box.y + view.height / 2 - (target[1] - view.cy) * view.scale);
  const goId = await waitFor(async () => {
    const id = await result.getAttribute('data-command-id');
    return id && id !== stopId ? id : null;
  }, 5000, 'the station to take the go-to');
  assert.equal(await goTo.getAttribute('aria-pressed'), 'false', 'one click, one command');
  const goRow = page.locator(`#command-list tr[data-command-id="${goId}"]`);
  await waitFor(async () => (await goRow.count()) === 1, 5000, 'the go-to row');
  assert.equal(await goRow.getAttribute('data-command'), 'go_to_pose');
  const sent = (await page.evaluate(() => window.canaryState.commands)).find((c) => c.id === goId);
  const tol = 2 / view.scale + 0.002; // two pixels, and the millimetre rounding
  assert.ok(Math.abs(sent.args.x_m - target[0]) < tol && Math.abs(sent.args.y_m - target[1]) < tol,
    `go_to_pose at the clicked site point: sent ${JSON.stringify(sent.args)}, clicked ${target}`);
  assert.match(await goRow.innerText(), /Go to/);
  // The list is newest first.
  assert.equal(await page.locator('#command-list tr').first().getAttribute('data-command-id'), goId);

  // Everything came from the station itself: no CDN, no outside address.
  const foreign = requests.filter((u) => !u.startsWith(`http://127.0.0.1:${port}/`) &&
    !u.startsWith(`ws://127.0.0.1:${port}/`));
  assert.deepEqual(foreign, []);
  await page.screenshot({ path: join(process.env.CANARY_SCREENSHOT_DIR || dir, 'dashboard.png') });
  assert.deepEqual(pageErrors, []);
  await page.close();
});

test('the command panel shows the station refusing a command, without a dialog', async () => {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
  const problems = watchPage(page);
  // The station's real answers for a robot that dropped off (409) and bad arguments (400),
  // injected so the robot need not disconnect. A refused POST is also logged by Chromium as a
  // failed resource load, which is expected here.
  let answer = null;
  await page.route('**/api/robots/*/commands', (route) => route.fulfill({
    status: answer.status, contentType: 'application/json', body: JSON.stringify(answer.body),
  }));
  await page.goto(`http://127.0.0.1:${port}/`);
  const panel = page.locator('#command-panel');
  const explore = panel.locator('button[data-command="explore"]');
  await waitFor(() => explore.isEnabled(), 10000, 'Explore to be enabled');
  const result = panel.locator('.cmd-result');

  answer = { status: 409, body: { error: 'robot_not_connected', message: "robot 'ugv1' is not connected" } };
  await explore.click();
  await waitFor(async () => (await result.getAttribute('data-outcome')) === 'error', 5000, 'the 409 shown');
  assert.match(await result.innerText(), /Explore → ugv1: Robot not connected/);

  answer = { status: 400, body: { error: 'bad_field', message: "field 'args.x_m' must be a number" } };
  await panel.locator('button[data-command="return_home"]').click();
  await waitFor(async () => /args\.x_m/.test(await result.innerText()), 5000, 'the 400 message shown');
  assert.match(await result.innerText(), /Return home → ugv1: Refused: field 'args.x_m' must be a number/);
  assert.equal(await page.locator('#command-list tr[data-command="explore"]').count(), 0, 'nothing was sent');
  assert.deepEqual(problems.filter((p) => !/Failed to load resource.*40[09]/.test(p)), []);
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
