// The dashboard in real Chromium (Debian's /usr/bin/chromium, driven by
// playwright-core) against the real station and simulator on loopback. Every page
// logs in through the real login page first; accounts are made with the station's CLI.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { mkdtempSync, mkdirSync, readFileSync, existsSync, rmSync, openSync, writeFileSync } from 'node:fs';
import { request as httpRequest } from 'node:http';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { waitFor } from './support.mjs';

const binDir = process.env.CANARY_BIN_DIR;
assert.ok(binDir, 'CANARY_BIN_DIR must point at build/bin (run through ctest)');

const dir = mkdtempSync(join(tmpdir(), 'canary-browser-'));
const db = join(dir, 'canary.db');
const children = [];
let station = null; // the station's process
let port = 0;
let browser;
let origin = '';

// Accounts for the tests (passwords need at least 10 characters).
const USERS = {
  admin: { name: 'chief', role: 'admin', password: 'chief-password-1' },
  operator: { name: 'op1', role: 'operator', password: 'operator-password-1' },
  viewer: { name: 'vic', role: 'viewer', password: 'viewer-password-1' },
  // Disabled by the admin while its dashboard is open.
  doomed: { name: 'temp1', role: 'operator', password: 'temp1-password-1' },
  // Changes its own password.
  changer: { name: 'pat', role: 'viewer', password: 'pat-password-1' },
};
let ackedAlarmId = null; // acknowledged by the operator, looked for in the audit log

function start(program, args, logName) {
  const log = openSync(join(dir, logName), 'a');
  const child = spawn(join(binDir, program), args, { stdio: ['ignore', log, log] });
  children.push(child);
  return child;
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

// `users add NAME --role R` reads the password from stdin (one line when it is not a terminal).
function addUser({ name, role, password }) {
  const add = spawnSync(join(binDir, 'canary-station'), ['users', 'add', name, '--role', role, '--db', db],
    { encoding: 'utf8', input: `${password}\n`, timeout: 30000 });
  assert.equal(add.status, 0, `users add ${name} failed: ${add.stderr}`);
}

before(async () => {
  mkdirSync(join(dir, 'tokens'));
  provision('ugv1', 'ugv', db);
  for (const u of Object.values(USERS)) addUser(u);
  const portFile = join(dir, 'port');
  station = start('canary-station', ['--listen', '127.0.0.1:0', '--port-file', portFile,
    '--db', db], 'station.log');
  port = await waitFor(() => existsSync(portFile) && Number(readFileSync(portFile, 'utf8')), 15000,
    'the station to listen');
  origin = `http://127.0.0.1:${port}`;
  // Ten times real time: the robot reaches the first gas source in ~15 s. The duration (5 min of
  // wall time) outlasts the tests, which need the robot connected for commands, also on a loaded
  // CI machine where they took more than the 90 s once given; `after` stops the simulator.
  start('canary-sim', ['--station', `ws://127.0.0.1:${port}`, '--scenario', 'mine',
    '--robots', 'ugv1', '--token-dir', join(dir, 'tokens'), '--duration', '3000', '--speed', '10',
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

// Chromium logs every 4xx answer to fetch() as a console error; a test that provokes one on
// purpose drops exactly those.
const refused = (codes) => (p) => !new RegExp(`Failed to load resource.*status of (${codes})`).test(p);

async function newPage(opts = {}) {
  return browser.newPage({ viewport: { width: 1400, height: 900 }, ...opts });
}

// Through the real login page: / sends an unauthenticated browser there, a login comes back.
async function login(page, user, { live = true } = {}) {
  await page.goto(`${origin}/`);
  await page.waitForURL((u) => u.pathname === '/login.html', { timeout: 10000 });
  await page.fill('#login-name', user.name);
  await page.fill('#login-password', user.password);
  await page.click('#login-submit');
  await page.waitForURL((u) => u.pathname === '/', { timeout: 15000 });
  await waitFor(async () => (await page.locator('#user-name').innerText()) === user.name, 10000,
    `the header to show ${user.name}`);
  if (live) {
    await waitFor(async () => (await page.getAttribute('#conn-status', 'data-state')) === 'live',
      10000, 'the live connection');
  }
}

// A POST from inside the page, as the dashboard makes it (the CSRF token from /api/session).
function postFromPage(page, path, body) {
  return page.evaluate(async ({ path, body }) => {
    const s = await (await fetch('/api/session')).json();
    const res = await fetch(path, {
      method: 'POST',
      headers: { 'content-type': 'application/json', 'X-CSRF-Token': s.csrf_token },
      body: JSON.stringify(body),
    });
    return { status: res.status, body: await res.json().catch(() => null) };
  }, { path, body });
}

// A raw HTTP request from the test itself (no browser): { status, body }.
function rawRequest(path, { cookie, upgrade = false } = {}) {
  return new Promise((resolve, reject) => {
    const headers = {};
    if (cookie) headers.cookie = cookie;
    if (upgrade) {
      Object.assign(headers, {
        connection: 'Upgrade', upgrade: 'websocket', 'sec-websocket-version': '13',
        'sec-websocket-key': 'dGhlIHNhbXBsZSBub25jZQ==',
      });
    }
    const req = httpRequest({ host: '127.0.0.1', port, path, headers, timeout: 10000 }, (res) => {
      let data = '';
      res.setEncoding('utf8');
      res.on('data', (d) => (data += d));
      res.on('end', () => resolve({ status: res.statusCode, body: data }));
    });
    req.on('upgrade', (res, socket) => {
      socket.destroy();
      resolve({ status: res.statusCode, body: '' });
    });
    req.on('timeout', () => req.destroy(new Error('timeout')));
    req.on('error', reject);
    req.end();
  });
}

// A session for the test itself (to read the station's counters): the cookie header value.
async function apiLogin(user) {
  const res = await fetch(`${origin}/api/login`, {
    method: 'POST', headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ name: user.name, password: user.password }),
  });
  assert.equal(res.status, 200, `login ${user.name}`);
  return res.headers.get('set-cookie').split(';')[0];
}

const liveClients = async (cookie) => JSON.parse((await rawRequest('/api/health', { cookie })).body).live_clients;

const sessionCookie = async (page) => {
  const c = (await page.context().cookies(origin)).find((x) => x.name === 'canary_session');
  return c ? `canary_session=${c.value}` : null;
};

// ---- login -------------------------------------------------------------------------------

test('an unauthenticated visit to / lands on the login page', async () => {
  const page = await newPage();
  const problems = watchPage(page);
  const responses = [];
  page.on('response', (r) => responses.push({ path: new URL(r.url()).pathname, status: r.status() }));
  await page.goto(`${origin}/`);
  assert.equal(new URL(page.url()).pathname, '/login.html');
  assert.ok(await page.locator('#login-name').isVisible());
  assert.ok(await page.locator('#login-password').isVisible());
  assert.equal(await page.locator('#login-submit').innerText(), 'Log in');
  assert.equal(await page.evaluate(() => document.activeElement.id), 'login-name', 'the name field has focus');
  // The page needs nothing the station refuses before a login.
  const loaded = responses.filter((r) => r.path !== '/');
  assert.deepEqual(loaded.filter((r) => r.status !== 200), [], JSON.stringify(responses));
  assert.deepEqual([...new Set(loaded.map((r) => r.path))].sort(), ['/login.html', '/login.js', '/style.css']);
  // Big targets for gloved hands.
  for (const sel of ['#login-name', '#login-password', '#login-show', '#login-submit']) {
    const box = await page.locator(sel).boundingBox();
    assert.ok(box.height >= 56, `${sel} is ${box.height} px high`);
  }
  await page.screenshot({ path: join(process.env.CANARY_SCREENSHOT_DIR || dir, 'login.png') });

  // Other pages and the API are closed too.
  await page.goto(`${origin}/index.html`);
  assert.equal(new URL(page.url()).pathname, '/login.html');
  assert.equal((await rawRequest('/app.js')).status, 401);
  const api = await rawRequest('/api/robots');
  assert.equal(api.status, 401);
  assert.equal(JSON.parse(api.body).error, 'unauthenticated');
  assert.equal((await rawRequest('/live', { upgrade: true })).status, 401, '/live needs a session');
  assert.deepEqual(problems, []);
  await page.close();
});

test('a wrong password shows an error; the right one goes only to a page of this station', async () => {
  const page = await newPage();
  const problems = watchPage(page);
  // A `next` elsewhere must not be followed after the login.
  await page.goto(`${origin}/login.html?next=${encodeURIComponent('//evil.example/x')}`);
  await page.fill('#login-name', USERS.operator.name);
  await page.fill('#login-password', 'not-the-password');
  await page.click('#login-submit');
  const error = page.locator('#login-error');
  await waitFor(() => error.isVisible(), 10000, 'the error');
  assert.match(await error.innerText(), /Wrong name or password/);
  assert.equal(new URL(page.url()).pathname, '/login.html', 'still on the login page');
  assert.equal(await page.inputValue('#login-password'), '', 'the password is cleared');
  assert.equal(await page.evaluate(() => document.activeElement.id), 'login-password');
  assert.equal(await page.inputValue('#login-name'), USERS.operator.name, 'the name is kept');
  assert.equal(await sessionCookie(page), null, 'no session');

  await page.fill('#login-password', USERS.operator.password);
  await page.press('#login-password', 'Enter');
  await page.waitForURL((u) => u.pathname === '/', { timeout: 15000 });
  assert.equal(new URL(page.url()).origin, origin);
  await waitFor(async () => (await page.locator('#user-name').innerText()) === USERS.operator.name, 10000,
    'the header to show who is logged in');
  assert.equal(await page.locator('#user-role').textContent(), 'operator');
  assert.ok(await page.locator('#logout').isVisible());
  assert.deepEqual(problems.filter(refused('401')), []);
  await page.close();
});

// ---- the live dashboard --------------------------------------------------------------------

test('dashboard shows the robot moving, the map growing, alarm rows and commands', async () => {
  const page = await newPage();
  const pageErrors = watchPage(page);
  const requests = [];
  page.on('request', (r) => requests.push(r.url()));
  await login(page, USERS.operator);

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

  // The pose and trail come from the station's laser SLAM, and the robot row says so; the map
  // and the trajectory download as files (map_server PGM + YAML, TUM text).
  await waitFor(async () => (await row.getAttribute('data-pose-source')) === 'slam', 20000,
    'the pose to come from SLAM');
  assert.equal(await row.locator('.badge.source').textContent(), 'SLAM');
  assert.match(await row.locator('.badge.source').getAttribute('title'), /particles.*N_eff/);
  const tum = row.locator('a.tum');
  assert.ok(await tum.isVisible());
  assert.equal(await tum.getAttribute('href'), '/api/robots/ugv1/trajectory.tum');
  const files = await page.evaluate(async () => {
    const get = async (u) => {
      const r = await fetch(u);
      return { status: r.status, type: r.headers.get('content-type'), text: await r.text() };
    };
    return {
      pgm: await get(document.querySelector('#map-download-pgm').getAttribute('href')),
      yaml: await get(document.querySelector('#map-download-yaml').getAttribute('href')),
      tum: await get(document.querySelector('#robot-list a.tum').getAttribute('href')),
    };
  });
  assert.equal(files.pgm.status, 200);
  assert.equal(files.pgm.type, 'image/x-portable-graymap');
  assert.ok(files.pgm.text.startsWith('P5\n'));
  assert.match(files.yaml.text, /^image: occupancy.pgm\nresolution: 0.05\norigin: \[/);
  assert.equal(files.tum.status, 200);
  assert.ok(files.tum.text.split('\n').filter((l) => /^\d+\.\d+ /.test(l)).length >= 1);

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
  // Its MGRS grid reference at 1 m, grouped as on a map.
  assert.match(text, /MGRS \d{1,2}[C-X] [A-Z]{2} \d{5} \d{5}/);
  // The export buttons download the history the panel shows.
  const exported = await page.evaluate(async () => {
    const get = async (id) => {
      const r = await fetch(document.querySelector(`#${id}`).getAttribute('href'));
      return { status: r.status, type: r.headers.get('content-type'), text: await r.text() };
    };
    return { csv: await get('export-csv'), geojson: await get('export-geojson'),
      kml: await get('export-kml'), cap: await get('export-cap') };
  });
  assert.equal(exported.csv.status, 200);
  assert.ok(exported.csv.text.startsWith('id,time,received,'));
  assert.ok(exported.csv.text.trim().split('\r\n').length >= 2, 'a CSV row per alarm');
  assert.equal(JSON.parse(exported.geojson.text).type, 'FeatureCollection');
  assert.match(exported.kml.text, /<kml xmlns="http:\/\/www.opengis.net\/kml\/2.2">/);
  assert.match(exported.cap.text, /<alert xmlns="urn:oasis:names:tc:emergency:cap:1.2">/);
  // The history with filters: one gas, and the export buttons take the same filter.
  await page.click('#history summary');
  await page.selectOption('#history-filter select[name="gas"]', await alarmRow.getAttribute('data-gas'));
  await waitFor(async () => /match/.test(await page.locator('#history-count').innerText()), 10000,
    'the filtered history');
  const historyGases = await page.locator('#history-list tr[data-alarm-id]').evaluateAll((trs) =>
    trs.map((t) => t.dataset.gas));
  assert.ok(historyGases.length >= 1, 'history rows');
  for (const g of historyGases) assert.equal(g, await alarmRow.getAttribute('data-gas'));
  assert.match(await page.locator('#export-csv').getAttribute('href'),
    new RegExp(`gas=${await alarmRow.getAttribute('data-gas')}`));
  assert.equal(await page.locator('#export-what').innerText(), 'Export these:');
  const filteredCsv = await page.evaluate(async () => (await fetch(
    document.querySelector('#export-csv').getAttribute('href'))).text());
  // At least the matches counted a moment ago (the robot may have raised more since).
  const csvRows = filteredCsv.trim().split('\r\n').slice(1);
  assert.ok(csvRows.length >= Number(await page.locator('#history-count').getAttribute('data-total')));
  const gasColumn = filteredCsv.split('\r\n')[0].split(',').indexOf('gas');
  for (const row of csvRows) assert.equal(row.split(',')[gasColumn], await alarmRow.getAttribute('data-gas'));
  // The browser's MGRS (the cursor readout's) agrees with the station's GeographicLib.
  const grids = await page.evaluate(async () => {
    const { toMgrs } = await import('/mgrs.js');
    const r = await fetch('/api/alarms?limit=20');
    const body = await r.json();
    return body.alarms.map((a) => [a.mgrs, toMgrs(a.lat_deg, a.lon_deg)]);
  });
  assert.ok(grids.length >= 1);
  for (const [station, browser] of grids) assert.equal(browser, station);
  const mapBox = await page.locator('#map').boundingBox();
  await page.mouse.move(mapBox.x + mapBox.width / 3, mapBox.y + mapBox.height / 3);
  await waitFor(async () => /MGRS \d{2}[C-X] [A-Z]{2} \d{5} \d{5}/.test(
    await page.locator('#cursor-pos').innerText()), 5000, 'the MGRS reference under the cursor');
  // And how it is tied to WGS84: the mine's yard is too small for a GPS fit, so the configured origin.
  assert.match(await page.locator('#cursor-pos').innerText(), /\(configured origin\)/);
  assert.match(await page.locator('#cursor-pos').getAttribute('title'), /configured site origin/);

  // The gas map layer: choose the gas of the alarm, see its legend and its suspected source.
  const alarmGas = await alarmRow.getAttribute('data-gas');
  await waitFor(async () => (await page.locator(`#gas-layer option[value="${alarmGas}"]`).count()) > 0,
    20000, `the ${alarmGas} map in the gas layer list`);
  await page.selectOption('#gas-layer', alarmGas);
  await waitFor(async () => !(await page.locator('#gas-legend').isHidden()), 10000, 'the gas legend');
  const legend = await page.locator('#gas-legend').innerText();
  assert.match(legend, new RegExp(`${alarmGas} mean · Kernel DM\\+V`));
  assert.match(legend, /Suspected source: .* MGRS \d{2}[C-X] [A-Z]{2} \d{5} \d{5}/, legend);
  await page.screenshot({ path: join(process.env.CANARY_SCREENSHOT_DIR || dir, 'gasmap.png') });
  await page.selectOption('#gas-field', 'confidence');
  await waitFor(async () => /confidence/.test(await page.locator('#gas-legend').innerText()),
    5000, 'the confidence legend');
  await page.selectOption('#gas-layer', '');
  await waitFor(async () => page.locator('#gas-legend').isHidden(), 5000, 'the legend gone');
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
  assert.equal(await stopRow.getAttribute('data-issued-by'), USERS.operator.name, 'who sent it');
  assert.match(await stopRow.innerText(), /by op1/);
  await waitFor(async () => (await stopRow.getAttribute('data-state')) === 'done', 15000, 'the stop to reach done');
  assert.match(await stopRow.locator('.cmd-state').innerText(), /^DONE$/);
  await waitFor(async () => (await result.getAttribute('data-outcome')) === 'ok', 5000, 'the panel to show done');
  await waitFor(async () => (await row.getAttribute('data-mode')) === 'stopped', 10000, 'the robot to report stopped');

  // Explore asks first; Cancel sends nothing.
  await panel.locator('button[data-command="explore"]').click();
  const confirmBar = panel.locator('.cmd-plan');
  await waitFor(() => confirmBar.isVisible(), 5000, 'the explore confirmation');
  assert.equal(await confirmBar.getAttribute('data-kind'), 'explore');
  assert.match(await confirmBar.innerText(), /Explore: ugv1 drives on its own/);
  await confirmBar.locator('button[data-confirm="no"]').click();
  assert.ok(await confirmBar.isHidden(), 'cancelled');

  // The planner's layers: objects with their ellipses, then the waypoint graph.
  await page.selectOption('#plan-layer', 'graph');
  await waitFor(async () => (await page.evaluate(() => window.canaryState.planningLayer.objects)) > 0, 15000,
    'the planning map with objects');

  // "Go to…": armed, Escape cancels; armed again, a map click asks for a plan to that point,
  // which is previewed on the map and driven once confirmed.
  await page.click('#map-zoom-out'); // leaves auto-fit, so the view holds still; keeps the robot in view
  const goTo = panel.locator('button[data-command="go_to_pose"]');
  await goTo.click();
  assert.equal(await goTo.getAttribute('aria-pressed'), 'true');
  assert.ok(await page.locator('#map-armed').isVisible(), 'the armed banner');
  await page.keyboard.press('Escape');
  assert.equal(await goTo.getAttribute('aria-pressed'), 'false');
  assert.ok(await page.locator('#map-armed').isHidden());
  // A rescue route: kept out of H2S at or above its A1 level. The request says so; the plan
  // (or the station's reason for none) comes back for confirmation.
  const goalBodies = [];
  page.on('request', (req) => {
    if (req.method() === 'POST' && /\/api\/robots\/ugv1\/goal$/.test(req.url())) goalBodies.push(req.postDataJSON());
  });
  await panel.locator('.cmd-avoid').selectOption('H2S');
  await goTo.click();
  {
    const { view: v0, at: a0 } = await page.evaluate(() => ({
      view: window.canaryState.view, at: window.canaryState.robots[0].pose,
    }));
    const b0 = await page.locator('#map').boundingBox();
    await page.mouse.click(b0.x + v0.width / 2 + (a0.x_m + 1.5 * Math.cos(a0.yaw_rad) - v0.cx) * v0.scale,
      b0.y + v0.height / 2 - (a0.y_m + 1.5 * Math.sin(a0.yaw_rad) - v0.cy) * v0.scale);
  }
  await waitFor(async () => goalBodies.length === 1 &&
    ((await confirmBar.isVisible()) || (await result.getAttribute('data-outcome')) === 'error'), 10000,
    'the gas-aware plan or its refusal');
  assert.deepEqual(goalBodies[0].avoid_gas, { gas: 'H2S', above: 10 });
  // No route out of the plume is an answer too (422, its reason shown); Chromium logs it.
  const gasPlanRefused = !(await confirmBar.isVisible());
  if (gasPlanRefused) {
    assert.ok((await result.innerText()).trim().length > 0, 'the refusal says why');
  }
  if (await confirmBar.isVisible()) {
    assert.match(await confirmBar.innerText(), /out of H2S ≥ 10/);
    assert.equal((await page.evaluate(() => window.canaryState.preview)).avoid_gas.gas, 'H2S');
    await confirmBar.locator('button[data-confirm="no"]').click();
  }
  await panel.locator('.cmd-avoid').selectOption('');
  await goTo.click();
  const { view, at } = await page.evaluate(() => ({
    view: window.canaryState.view, at: window.canaryState.robots[0].pose,
  }));
  const target = [at.x_m + 1.5 * Math.cos(at.yaw_rad), at.y_m + 1.5 * Math.sin(at.yaw_rad)];
  const box = await page.locator('#map').boundingBox();
  await page.mouse.click(box.x + view.width / 2 + (target[0] - view.cx) * view.scale,
    box.y + view.height / 2 - (target[1] - view.cy) * view.scale);
  await waitFor(() => confirmBar.isVisible(), 10000, 'the plan to confirm');
  assert.equal(await goTo.getAttribute('aria-pressed'), 'false', 'one click, one plan');
  assert.equal(await confirmBar.getAttribute('data-kind'), 'goal');
  assert.match(await confirmBar.innerText(), /Plan #\d+ for ugv1: \d+\.\d m · ETA \d+ s · clearance \d\.\d\d m/);
  const preview = await page.evaluate(() => window.canaryState.preview);
  assert.ok(preview && preview.path.length >= 2, 'the preview drawn on the map');
  assert.equal(await page.locator('#map').getAttribute('data-preview'), String(preview.id));
  const tol = 2 / view.scale + 0.002; // two pixels, and the millimetre rounding
  assert.ok(Math.abs(preview.goal.x_m - target[0]) < tol && Math.abs(preview.goal.y_m - target[1]) < tol,
    `planned to the clicked site point: ${JSON.stringify(preview.goal)}, clicked ${target}`);
  assert.equal((await page.evaluate(() => window.canaryState.commands)).filter((c) => c.id !== stopId).length, 0,
    'a preview sends nothing');
  await confirmBar.locator('button[data-confirm="yes"]').click();
  const goId = await waitFor(async () => {
    const id = await result.getAttribute('data-command-id');
    return id && id !== stopId ? id : null;
  }, 5000, 'the station to dispatch the plan');
  assert.ok(await confirmBar.isHidden());
  assert.equal(await page.locator('#map').getAttribute('data-preview'), '', 'the preview gave way to the mission');
  const goRow = page.locator(`#command-list tr[data-command-id="${goId}"]`);
  await waitFor(async () => (await goRow.count()) === 1, 5000, 'the route row');
  assert.equal(await goRow.getAttribute('data-command'), 'follow_path');
  assert.match(await result.innerText(), /Go to → ugv1/);
  const mission = panel.locator('.cmd-mission');
  await waitFor(async () => (await mission.getAttribute('data-state')) === 'done', 30000, 'the goal reached');
  assert.match(await mission.innerText(), /^Goal · done — reached the goal/);
  const missions = await page.evaluate(() => window.canaryState.missions);
  assert.equal(missions[0].robot, 'ugv1');
  assert.equal(missions[0].commandId, null);
  // The list is newest first.
  assert.equal(await page.locator('#command-list tr').first().getAttribute('data-command-id'), goId);

  // Everything came from the station itself: no CDN, no outside address.
  const foreign = requests.filter((u) => !u.startsWith(`http://127.0.0.1:${port}/`) &&
    !u.startsWith(`ws://127.0.0.1:${port}/`));
  assert.deepEqual(foreign, []);
  await page.screenshot({ path: join(process.env.CANARY_SCREENSHOT_DIR || dir, 'dashboard.png') });
  assert.deepEqual(gasPlanRefused ? pageErrors.filter(refused('422')) : pageErrors, []);
  await page.close();
});

test('the command panel shows the station refusing a command, without a dialog', async () => {
  const page = await newPage();
  const problems = watchPage(page);
  // The station's real answers for a robot that dropped off (409) and bad arguments (400),
  // injected so the robot need not disconnect. A refused POST is also logged by Chromium as a
  // failed resource load, which is expected here.
  let answer = null;
  await page.route('**/api/robots/*/commands', (route) => route.fulfill({
    status: answer.status, contentType: 'application/json', body: JSON.stringify(answer.body),
  }));
  await login(page, USERS.operator);
  const panel = page.locator('#command-panel');
  const explore = panel.locator('button[data-command="explore"]');
  await waitFor(() => explore.isEnabled(), 10000, 'Explore to be enabled');
  const result = panel.locator('.cmd-result');

  answer = { status: 409, body: { error: 'robot_not_connected', message: "robot 'ugv1' is not connected" } };
  await panel.locator('button[data-command="stop"]').click();
  await waitFor(async () => (await result.getAttribute('data-outcome')) === 'error', 5000, 'the 409 shown');
  assert.match(await result.innerText(), /Stop → ugv1: Robot not connected/);

  answer = { status: 400, body: { error: 'bad_field', message: "field 'args.x_m' must be a number" } };
  await panel.locator('button[data-command="return_home"]').click();
  await waitFor(async () => /args\.x_m/.test(await result.innerText()), 5000, 'the 400 message shown');
  assert.match(await result.innerText(), /Return home → ugv1: Refused: field 'args.x_m' must be a number/);
  answer = { status: 403, body: { error: 'forbidden', message: 'this needs the operator role; you are viewer' } };
  await page.route('**/api/robots/*/explore', (route) => route.fulfill({
    status: answer.status, contentType: 'application/json', body: JSON.stringify(answer.body),
  }));
  await explore.click();
  await panel.locator('.cmd-plan button[data-confirm="yes"]').click();
  await waitFor(async () => /operator role/.test(await result.innerText()), 5000, 'the 403 message shown');
  assert.match(await result.innerText(), /Explore → ugv1: Not allowed: this needs the operator role; you are viewer/);
  assert.equal(await page.locator('#command-list tr[data-command="explore"]').count(), 0, 'nothing was sent');
  assert.deepEqual(problems.filter(refused('400|403|409')), []);
  await page.close();
});

test('dashboard reconnects after the link drops', async () => {
  const page = await browser.newPage();
  await login(page, USERS.operator);
  // Take the page offline: the status must say so, then recover by itself.
  await page.context().setOffline(true);
  await waitFor(async () => (await page.getAttribute('#conn-status', 'data-state')) !== 'live',
    30000, 'the status to leave live');
  await page.context().setOffline(false);
  await waitFor(async () => (await page.getAttribute('#conn-status', 'data-state')) === 'live',
    30000, 'the status to come back live');
  assert.equal(new URL(page.url()).pathname, '/', 'a lost link is not a lost session');
  await page.close();
});

// ---- roles -----------------------------------------------------------------------------------

// The first alarm row that is not acknowledged yet (the robot raises new ones as it drives).
async function waitForOpenAlarm(page) {
  const sel = '#alarm-list tr[data-alarm-id][data-acked="false"][data-stored="true"]';
  await waitFor(async () => (await page.locator(sel).count()) > 0, 90000, 'an unacknowledged alarm');
  return page.locator(sel).first().getAttribute('data-alarm-id');
}

test('a viewer sees everything but no command controls and no Acknowledge button', async () => {
  const page = await newPage();
  const problems = watchPage(page);
  await login(page, USERS.viewer);
  assert.equal(await page.locator('#user-role').textContent(), 'viewer');

  const row = page.locator('#robot-list tr[data-robot="ugv1"]');
  await waitFor(async () => (await row.count()) === 1, 15000, 'the robot row');
  await row.click();
  const panel = page.locator('#command-panel');
  assert.equal(await panel.locator('.cmd-robot').innerText(), 'ugv1');
  for (const b of await panel.locator('button[data-command]').all()) {
    assert.ok(await b.isHidden(), `${await b.getAttribute('data-command')} is hidden`);
  }
  const note = panel.locator('.cmd-perm');
  assert.ok(await note.isVisible());
  assert.match(await note.innerText(), /needs the operator role \(you are viewer\)/);
  // Clicking the map selects, it never sends.
  const box = await page.locator('#map').boundingBox();
  await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
  assert.equal(await page.evaluate(() => window.canaryState.goToArmed), false);

  // Alarms show, with their state, but cannot be acknowledged from here.
  await waitForOpenAlarm(page);
  assert.equal(await page.locator('#alarm-list button[data-ack]').count(), 0, 'no Acknowledge button');
  assert.equal(await page.getByRole('button', { name: /Acknowledge/ }).count(), 0);
  assert.match(await page.locator('#alarm-list tr[data-acked="false"] td.ack').first().innerText(), /not yet/);
  assert.ok(await page.locator('#tab-admin').isHidden(), 'no Admin tab');
  assert.ok(await page.locator('#tab-3d').isVisible(), 'the 3D tab');
  assert.ok(await page.locator('#admin').isHidden());

  // The station agrees: a viewer's command is refused.
  const r = await postFromPage(page, '/api/robots/ugv1/commands', { command: 'stop', args: {} });
  assert.equal(r.status, 403);
  assert.deepEqual(r.body, { error: 'forbidden', message: 'this needs the operator role; you are viewer' });
  assert.deepEqual(problems.filter(refused('403')), []);
  await page.close();
});

test('an operator acknowledges an alarm; every dashboard shows who and when', async () => {
  const viewer = await newPage();
  const page = await newPage();
  const problems = watchPage(page);
  const viewerProblems = watchPage(viewer);
  await login(viewer, USERS.viewer);
  await login(page, USERS.operator);
  const id = await waitForOpenAlarm(page);
  const row = page.locator(`#alarm-list tr[data-alarm-id="${id}"]`);
  const button = row.locator('button[data-ack]');
  assert.match(await button.getAttribute('aria-label'), /^Acknowledge /);
  const bb = await button.boundingBox();
  assert.ok(bb.height >= 40 && bb.width >= 44, `the button is ${bb.width}×${bb.height} px`);
  // The viewer's page is the same one throughout: the acknowledgement arrives as a frame.
  const viewerRow = viewer.locator(`#alarm-list tr[data-alarm-id="${id}"]`);
  await waitFor(async () => (await viewerRow.count()) === 1, 10000, 'the alarm on the viewer page');
  await viewer.evaluate(() => { window.sameDocument = true; });
  const framesBefore = await viewer.evaluate(() => window.canaryState.frames.frames);

  const highlighted = await page.locator('#alarm-list tr.highlight').count();
  await button.click();
  await waitFor(async () => (await row.getAttribute('data-acked')) === 'true', 10000, 'the row acknowledged');
  const cell = row.locator('td.ack');
  assert.equal(await cell.getAttribute('data-acked-by'), USERS.operator.name);
  assert.match(await cell.innerText(), /Acknowledged\s*by op1\s*at \d\d:\d\d:\d\d/);
  assert.match(await cell.getAttribute('title'), /^Acknowledged by op1 at \d\d:\d\d:\d\d/);
  assert.equal(await row.locator('button').count(), 0, 'no button once acknowledged');
  assert.equal(await page.locator('#alarm-list tr.highlight').count(), highlighted,
    'acknowledging does not also select the alarm');

  await waitFor(async () => (await viewerRow.getAttribute('data-acked')) === 'true', 10000,
    'the alarm_ack frame on the viewer page');
  assert.match(await viewerRow.locator('td.ack').innerText(), /Acknowledged\s*by op1/);
  assert.equal(await viewer.evaluate(() => window.sameDocument), true, 'updated in place, not reloaded');
  assert.ok(await viewer.evaluate(() => window.canaryState.frames.frames) > framesBefore);
  const alarm = (await viewer.evaluate(() => window.canaryState.alarms)).find((a) => a.id === id);
  assert.equal(alarm.ackedBy, USERS.operator.name);

  // The station stored it, and says so to a second attempt.
  const stored = await page.evaluate(async () => (await (await fetch('/api/alarms?limit=200')).json()).alarms);
  const a = stored.find((x) => String(x.id) === id);
  assert.equal(a.acked_by, USERS.operator.name);
  assert.ok(Number.isFinite(Date.parse(a.acked_at)));
  const again = await postFromPage(page, `/api/alarms/${id}/ack`, {});
  assert.equal(again.status, 409);
  assert.equal(again.body.error, 'already_acknowledged');
  ackedAlarmId = id;
  assert.deepEqual(problems.filter(refused('409')), []);
  assert.deepEqual(viewerProblems, []);
  await viewer.close();
  await page.close();
});

// ---- administration --------------------------------------------------------------------------

async function openAdmin(page) {
  await login(page, USERS.admin);
  assert.ok(await page.locator('#view-tabs').isVisible(), 'the Admin tab');
  await page.click('#tab-admin');
  await waitFor(async () => (await page.getAttribute('#tab-admin', 'aria-selected')) === 'true',
    5000, 'the Admin tab to be selected');
  await page.locator('#admin').waitFor({ state: 'visible', timeout: 5000 });
  await waitFor(async () => (await page.locator('#user-list tr').count()) > 0, 10000, 'the accounts');
  await waitFor(async () => (await page.locator('#audit-list tr').count()) > 0, 10000, 'the audit log');
}

const auditRows = (page) => page.locator('#audit-list tr').evaluateAll((trs) => trs.map((t) => ({
  id: Number(t.dataset.auditId), action: t.dataset.action, actor: t.dataset.actor, outcome: t.dataset.outcome,
  target: t.children[3].textContent,
})));

test('an admin sees the audit log with the logins and the acknowledgement, by action and page', async () => {
  assert.ok(ackedAlarmId, 'runs after the operator acknowledged an alarm');
  const page = await newPage();
  const problems = watchPage(page);
  await openAdmin(page);

  let rows = await auditRows(page);
  const ids = rows.map((r) => r.id);
  assert.deepEqual(ids, [...ids].sort((x, y) => y - x), 'newest first');
  assert.equal(rows[0].action, 'login', 'our own login is the newest entry');
  assert.equal(rows[0].actor, USERS.admin.name);
  assert.ok(rows.some((r) => r.action === 'login' && r.actor === USERS.operator.name && r.outcome === 'ok'),
    'the operator logged in');
  assert.ok(rows.some((r) => r.action === 'alarm_ack' && r.actor === USERS.operator.name
    && r.target === ackedAlarmId && r.outcome === 'ok'), 'the acknowledgement');

  // By action.
  await page.selectOption('#audit-action', 'alarm_ack');
  await waitFor(async () => (await auditRows(page)).every((r) => r.action === 'alarm_ack'), 10000, 'the filter');
  rows = await auditRows(page);
  assert.ok(rows.some((r) => r.target === ackedAlarmId && r.outcome === 'ok'));
  assert.ok(rows.some((r) => r.target === ackedAlarmId && r.outcome === 'failed'), 'the second attempt');
  await page.selectOption('#audit-action', 'login');
  await waitFor(async () => (await auditRows(page)).every((r) => r.action === 'login'), 10000, 'the login filter');
  rows = await auditRows(page);
  assert.ok(rows.some((r) => r.actor === USERS.operator.name && r.outcome === 'failed'), 'the wrong password');

  // Pages of 20: make sure there is a second one (each role change is an entry).
  await page.selectOption('#audit-action', '');
  await waitFor(async () => /^1–/.test(await page.innerText('#audit-range')), 10000, 'all actions again');
  const total = async () => (await page.evaluate(async () => (await (await fetch('/api/audit?limit=1')).json()).total));
  while ((await total()) <= 25) {
    for (const role of ['operator', 'viewer']) {
      assert.equal((await postFromPage(page, `/api/users/${USERS.viewer.name}`, { role })).status, 200);
    }
  }
  await page.click('#admin button[data-act="refresh-audit"]');
  const n = await total();
  await waitFor(async () => (await page.innerText('#audit-range')) === `1–20 of ${n}`, 10000, 'the first page');
  const first = await auditRows(page);
  assert.equal(first.length, 20);
  assert.ok(await page.locator('#audit-newer').isDisabled());
  await page.click('#audit-older');
  await waitFor(async () => (await page.innerText('#audit-range')).startsWith('21–'), 10000, 'the second page');
  const second = await auditRows(page);
  assert.ok(second.length > 0 && second[0].id < first[first.length - 1].id, 'older entries');
  assert.ok(await page.locator('#audit-newer').isEnabled());
  await page.click('#audit-newer');
  await waitFor(async () => (await page.innerText('#audit-range')).startsWith('1–20 '), 10000, 'back to the first');
  await page.screenshot({ path: join(process.env.CANARY_SCREENSHOT_DIR || dir, 'admin.png') });
  assert.deepEqual(problems, []);
  await page.close();
});

test('an admin manages accounts: create, role, disable, enable, password, unlock', async () => {
  const page = await newPage();
  const problems = watchPage(page);
  await openAdmin(page);
  const msg = page.locator('#users-msg');
  const userRow = (name) => page.locator(`#user-list tr[data-user="${name}"]`);

  // Our own account cannot be demoted or disabled from here.
  const self = userRow(USERS.admin.name);
  assert.ok(await self.locator('select[data-act="role"]').isDisabled());
  assert.ok(await self.locator('button[data-act="disable"]').isDisabled());

  // Too short a password is refused before it is sent.
  await page.fill('#new-user-name', 'nina');
  await page.selectOption('#new-user-role', 'viewer');
  await page.fill('#new-user-password', 'short');
  await page.click('#user-create button[type="submit"]');
  assert.match(await page.innerText('#user-create-msg'), /at least 10 characters/);
  await page.fill('#new-user-password', 'nina-password-1');
  await page.click('#user-create button[type="submit"]');
  await waitFor(async () => (await userRow('nina').count()) === 1, 15000, 'the new account');
  assert.match(await page.innerText('#user-create-msg'), /Account nina \(viewer\) created/);
  assert.equal(await userRow('nina').getAttribute('data-role'), 'viewer');

  await userRow('nina').locator('select[data-act="role"]').selectOption('operator');
  await waitFor(async () => (await userRow('nina').getAttribute('data-role')) === 'operator', 10000, 'the role');
  await userRow('nina').locator('button[data-act="disable"]').click();
  await waitFor(async () => (await userRow('nina').getAttribute('data-disabled')) === 'true', 10000, 'disabled');
  assert.match(await userRow('nina').innerText(), /DISABLED/);
  await userRow('nina').locator('button[data-act="enable"]').click();
  await waitFor(async () => (await userRow('nina').getAttribute('data-disabled')) === 'false', 10000, 'enabled');

  await userRow('nina').locator('button[data-act="password"]').click();
  const pw = userRow('nina').locator('form input[type="password"]');
  await pw.fill('nina-password-2');
  await pw.press('Enter');
  await waitFor(async () => /Password of nina set/.test(await msg.innerText()), 15000, 'the new password');

  // Five wrong passwords from one address delay that account's logins from there (30 s, then
  // doubling); the admin sees it and lifts the delay.
  for (let i = 0; i < 5; i++) {
    const r = await page.evaluate(async () => (await fetch('/api/login', {
      method: 'POST', headers: { 'content-type': 'application/json' },
      body: JSON.stringify({ name: 'nina', password: 'wrong-password' }),
    })).status);
    assert.ok(r === 401 || r === 429, `attempt ${i}: ${r}`);
  }
  await page.click('#admin button[data-act="refresh-users"]');
  await waitFor(async () => (await userRow('nina').getAttribute('data-locked')) === 'true', 10000, 'locked');
  assert.match(await userRow('nina').innerText(), /LOGINS DELAYED/);
  await userRow('nina').locator('button[data-act="unlock"]').click();
  await waitFor(async () => (await userRow('nina').getAttribute('data-locked')) === 'false', 10000, 'unlocked');

  // The new password works (in a context of its own).
  const other = await newPage();
  await login(other, { name: 'nina', password: 'nina-password-2' }, { live: false });
  assert.equal(await other.locator('#user-role').textContent(), 'operator');
  await other.close();

  const audit = await page.evaluate(async () => (await (await fetch('/api/audit?limit=100&action=user_change')).json()).entries);
  const details = audit.filter((a) => a.target === 'nina' && a.actor === 'chief').map((a) => a.detail);
  for (const d of ['role viewer -> operator', 'disabled', 'enabled', 'password set', 'unlocked']) {
    assert.ok(details.includes(d), `audit has "${d}": ${JSON.stringify(details)}`);
  }
  assert.deepEqual(problems.filter(refused('401|429')), []);
  await page.close();
});

test('an admin provisions a robot and sees its token once, with a copy button', async () => {
  const page = await newPage();
  const problems = watchPage(page);
  await page.context().grantPermissions(['clipboard-read', 'clipboard-write'], { origin });
  await openAdmin(page);
  await page.fill('#robot-id', 'ugv9');
  await page.selectOption('#robot-kind', 'ugv');
  await page.click('#robot-add button[type="submit"]');
  const box = page.locator('#robot-token');
  await waitFor(() => box.isVisible(), 10000, 'the token');
  assert.match(await box.innerText(), /shown only this once/);
  assert.equal(await box.locator('.token-robot').innerText(), 'ugv9');
  const token = await box.locator('.token-value').innerText();
  assert.match(token, /^\S{16,128}$/);
  await box.locator('button[data-act="token-copy"]').click();
  await waitFor(async () => /Copied/.test(await box.locator('.token-copied').innerText()), 5000, 'copied');
  assert.equal(await page.evaluate(() => navigator.clipboard.readText()), token);
  await box.locator('button[data-act="token-done"]').click();
  assert.ok(await box.isHidden());
  assert.equal(await page.locator('#admin').evaluate((e, t) => e.textContent.includes(t), token), false,
    'the token is gone from the page');

  // Adding it twice is refused, with the station's reason.
  await page.fill('#robot-id', 'ugv9');
  await page.click('#robot-add button[type="submit"]');
  await waitFor(async () => /Adding ugv9 refused \(409\)/.test(await page.innerText('#robots-msg')), 10000,
    'the conflict');
  assert.ok(await box.isHidden());

  // The token is real: a robot logs in with it and shows up.
  writeFileSync(join(dir, 'tokens', 'ugv9.token'), token);
  const sim = start('canary-sim', ['--station', `ws://127.0.0.1:${port}`, '--scenario', 'mine',
    '--robots', 'ugv9', '--token-dir', join(dir, 'tokens'), '--duration', '6', '--speed', '1',
    '--seed', '9'], 'sim-ugv9.log');
  await waitFor(() => page.evaluate(async () => (await (await fetch('/api/robots')).json()).robots
    .some((r) => r.id === 'ugv9' && r.connected)), 15000, 'ugv9 connected with the new token');
  await page.click('#admin button[data-act="refresh-robots"]');
  await waitFor(async () => (await page.locator('#admin-robot-list tr[data-robot="ugv9"] .badge.ok').count()) === 1,
    5000, 'ugv9 listed as connected');
  sim.kill('SIGTERM');
  // A new token for it: shown once, and different.
  await page.locator('#admin-robot-list tr[data-robot="ugv9"] button[data-act="rotate"]').click();
  await waitFor(() => box.isVisible(), 10000, 'the new token');
  const rotated = await box.locator('.token-value').innerText();
  assert.match(rotated, /^\S{16,128}$/);
  assert.notEqual(rotated, token);
  assert.match(await page.innerText('#robots-msg'), /ugv9 has a new token/);
  assert.deepEqual(problems.filter(refused('409')), []);
  await page.close();
});

test('anybody changes their own password; their other sessions end, this one stays', async () => {
  const page = await newPage();
  const other = await newPage();
  const problems = watchPage(page);
  await login(other, USERS.changer);
  await login(page, USERS.changer);
  await page.click('#password-open');
  const form = page.locator('#password-form');
  assert.ok(await form.isVisible());
  const msg = form.locator('#pw-msg');
  await page.fill('#pw-current', 'not-my-password');
  await page.fill('#pw-new', 'pat-password-2');
  await page.fill('#pw-confirm', 'pat-password-3');
  await form.locator('button[type="submit"]').click();
  assert.match(await msg.innerText(), /differ/);
  await page.fill('#pw-confirm', 'pat-password-2');
  await form.locator('button[type="submit"]').click();
  await waitFor(async () => /current password is wrong/.test(await msg.innerText()), 15000, 'wrong current');
  await page.fill('#pw-current', USERS.changer.password);
  await page.fill('#pw-new', 'pat-password-2');
  await page.fill('#pw-confirm', 'pat-password-2');
  await form.locator('button[type="submit"]').click();
  await waitFor(async () => /Password changed/.test(await msg.innerText()), 15000, 'changed');
  await page.keyboard.press('Escape');
  assert.ok(await form.isHidden());
  // The other browser's session ended (and its feed with it); this one goes on.
  await other.waitForURL((u) => u.pathname === '/login.html', { timeout: 10000 });
  assert.equal(new URL(page.url()).pathname, '/');
  assert.equal(await page.getAttribute('#conn-status', 'data-state'), 'live');
  await login(other, { ...USERS.changer, password: 'pat-password-2' }, { live: false });
  assert.deepEqual(problems.filter(refused('403')), []);
  await other.close();
  await page.close();
});

// ---- the end of a session --------------------------------------------------------------------

test('a 401 from the API sends the dashboard to the login page', async () => {
  const page = await newPage();
  const problems = watchPage(page);
  // The station also closes the feed of an ended session (1008); swallowing that close leaves
  // the API's answer as the only way the page can learn of it.
  await page.routeWebSocket(/\/live$/, (ws) => {
    const server = ws.connectToServer();
    server.onClose(() => {}); // not passed on to the page
  });
  await login(page, USERS.operator);
  const stop = page.locator('#command-panel button[data-command="stop"]');
  await waitFor(() => stop.isEnabled(), 10000, 'Stop to be enabled');
  // The session ends behind the page's back (as if logged out in another tab).
  const cookie = await sessionCookie(page);
  const { csrf_token: csrf } = JSON.parse((await rawRequest('/api/session', { cookie })).body);
  const out = await fetch(`${origin}/api/logout`, {
    method: 'POST', headers: { cookie, 'X-CSRF-Token': csrf, 'content-type': 'application/json' }, body: '{}',
  });
  assert.equal(out.status, 200);
  await stop.click();
  await page.waitForURL((u) => u.pathname === '/login.html', { timeout: 10000 });
  assert.equal(new URL(page.url()).searchParams.get('reason'), 'expired');
  assert.match(await page.innerText('#login-notice'), /session has expired/);
  const cmds = await (await fetch(`${origin}/api/commands?limit=5`, { headers: { cookie: await apiLogin(USERS.admin) } })).json();
  assert.ok(!cmds.commands.some((c) => c.command === 'stop' && Date.now() - Date.parse(c.created) < 5000),
    'nothing was sent');
  assert.deepEqual(problems.filter(refused('401')), []);
  await page.close();
});

test('logout returns to the login page and closes /live', async () => {
  const monitor = await apiLogin(USERS.admin);
  const page = await newPage();
  const problems = watchPage(page);
  const sockets = [];
  page.on('websocket', (ws) => sockets.push(ws));
  await login(page, USERS.operator);
  assert.equal(sockets.filter((ws) => ws.url() === `ws://127.0.0.1:${port}/live`).length, 1, 'one feed');
  const feeds = await liveClients(monitor);
  assert.ok(feeds >= 1);
  const cookie = await sessionCookie(page);
  assert.ok(cookie);
  assert.equal((await rawRequest('/api/session', { cookie })).status, 200);

  await page.click('#logout');
  await page.waitForURL((u) => u.pathname === '/login.html', { timeout: 10000 });
  assert.equal(new URL(page.url()).searchParams.get('reason'), 'logout');
  assert.match(await page.innerText('#login-notice'), /You have logged out/);
  // The station counts one feed fewer: this page's.
  await waitFor(async () => (await liveClients(monitor)) <= feeds - 1, 10000, '/live to close');
  // The session is over on the station, not only in this browser.
  assert.equal((await rawRequest('/api/session', { cookie })).status, 401);
  assert.equal((await rawRequest('/live', { cookie, upgrade: true })).status, 401);
  assert.equal(await sessionCookie(page), null, 'the cookie is cleared');
  await page.waitForTimeout(1500);
  assert.equal(sockets.length, 1, 'no reconnect');
  await page.goto(`${origin}/`);
  assert.equal(new URL(page.url()).pathname, '/login.html');
  assert.deepEqual(problems, []);
  await page.close();
});

test('an account disabled by an admin: its open dashboard goes to the login page, no reconnecting', async () => {
  const page = await newPage();
  const problems = watchPage(page);
  const sockets = [];
  page.on('websocket', (ws) => sockets.push(ws));
  await login(page, USERS.doomed);
  const admin = await newPage();
  await openAdmin(admin);
  const row = admin.locator(`#user-list tr[data-user="${USERS.doomed.name}"]`);
  await row.locator('button[data-act="disable"]').click();
  await waitFor(async () => (await row.getAttribute('data-disabled')) === 'true', 10000, 'disabled');

  // The station closes its feed (1008 "session ended") within a stats tick.
  await page.waitForURL((u) => u.pathname === '/login.html', { timeout: 10000 });
  assert.equal(new URL(page.url()).searchParams.get('reason'), 'ended');
  assert.match(await page.innerText('#login-notice'), /session has ended/);
  await page.waitForTimeout(2500);
  assert.equal(sockets.length, 1, 'no reconnect attempt');
  // Disabled means no new login either, with the same answer as a wrong password.
  await page.fill('#login-name', USERS.doomed.name);
  await page.fill('#login-password', USERS.doomed.password);
  await page.click('#login-submit');
  await waitFor(async () => /Wrong name or password/.test(await page.innerText('#login-error')), 10000, 'refused');
  assert.deepEqual(problems.filter(refused('401')), []);
  await admin.close();
  await page.close();
});

// ---- storage -------------------------------------------------------------------------------

// Last: the station stays "degraded" afterwards. The disk fills under the running station
// (RLIMIT_FSIZE 0 on its process: every file write fails, as on a full disk).
test('a failing database shows a red banner with the reason on every dashboard; it says so after', async () => {
  const page = await newPage();
  const problems = watchPage(page);
  await login(page, USERS.viewer);
  assert.equal(await page.isHidden('#station-health'), true, 'no banner while the disk is fine');
  // A robot of its own (the first one may have finished its run by now): its messages are
  // acknowledged every 100 ms, and each acknowledgement is a database write.
  provision('ugv5', 'ugv', db);
  start('canary-sim', ['--station', origin.replace('http:', 'ws:'), '--scenario', 'mine',
    '--robots', 'ugv5', '--token-dir', join(dir, 'tokens'), '--duration', '600', '--speed', '4',
    '--seed', '5'], 'sim-ugv5.log');
  const cookie = await apiLogin(USERS.viewer);
  await waitFor(async () => {
    const h = JSON.parse((await rawRequest('/api/health', { cookie })).body);
    return (h.connected_robots || []).includes('ugv5');
  }, 15000, 'ugv5 to connect');
  const limit = (bytes) => {
    const r = spawnSync('prlimit', ['--pid', String(station.pid), `--fsize=${bytes}:unlimited`],
      { encoding: 'utf8' });
    assert.equal(r.status, 0, `prlimit: ${r.stderr}`);
  };
  limit(0);
  try {
    // The failure shows within a stats tick (2 s).
    await waitFor(async () => (await page.getAttribute('#station-health', 'class')).includes('failing'),
      15000, 'the failing banner');
    const text = await page.innerText('#station-health');
    assert.match(text, /DATABASE FAILING: .*disk I\/O error/, text);
    assert.equal(await page.isVisible('#station-health'), true);
    assert.equal(await page.getAttribute('#station-health', 'role'), 'alert');
  } finally {
    limit('unlimited');
  }
  await waitFor(async () => !(await page.getAttribute('#station-health', 'class')).includes('failing'),
    15000, 'the banner to stop saying failing');
  const after = await page.innerText('#station-health');
  assert.match(after, /^Station degraded — [\d,]+ storage errors? \(last: .*disk I\/O error/, after);
  assert.deepEqual(problems, []);
  await page.close();
});
