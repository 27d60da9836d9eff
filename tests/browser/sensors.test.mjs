// Gas sensors in real Chromium against the real station and simulator on raw signals, the team
// calibrated and bump tested as scripts/run has it (ugv2's H2S cell failed its bump): the robot
// panel shows each sensor's calibration and the failed bump, the map draws that sensor's
// readings amber, and the Sensors tab lists every sensor, records a bump test (an operator)
// and compares a sensor with a reference log, as numbers and a plot.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { TestRun, binDir, launchChromium, login, sourceDir, waitFor } from './support.mjs';

const run = new TestRun('canary-sensors-');
const OPERATOR = { name: 'oscar', password: 'operator-password-s' };
let browser;

before(async () => {
  mkdirSync(join(run.dir, 'tokens'));
  for (const id of ['ugv1', 'ugv2']) {
    writeFileSync(join(run.dir, 'tokens', `${id}.token`), run.cli(['robots', 'add', id, '--kind', 'ugv']));
  }
  run.cli(['users', 'add', OPERATOR.name, '--role', 'operator'], `${OPERATOR.password}\n`);
  const records = spawnSync(join(sourceDir, 'scripts', 'sim-sensor-records'), [run.db, 'ugv1,ugv2', '7'],
    { encoding: 'utf8', env: { ...process.env, CANARY_BIN: binDir }, timeout: 60000 });
  assert.equal(records.status, 0, records.stderr + records.stdout);
  await run.startStation();
  run.start('canary-sim', ['--station', `ws://127.0.0.1:${run.port}`, '--scenario', 'mine',
    '--robots', 'ugv1,ugv2', '--token-dir', join(run.dir, 'tokens'), '--duration', '3000',
    '--speed', '6', '--seed', '7', '--gas-signals', 'raw'], 'sim.log');
  browser = await launchChromium();
});

after(async () => {
  if (browser) await browser.close();
  await run.stop();
});

test('a failed bump test shows on the robot panel and turns its readings amber on the map', async () => {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
  const problems = [];
  await login(page, run.origin, OPERATOR, problems);
  const h2s = page.locator('tr', { hasText: 'ugv2' }).locator('.gas-line[data-gas="H2S"]');
  await waitFor(async () => (await h2s.getAttribute('data-sensor-state')) === 'flagged', 30000,
    "ugv2's H2S flagged on the panel");
  // Warming up for its first minute too; then the failed bump alone.
  await waitFor(async () => (await h2s.getAttribute('data-flags')) === 'bump_failed', 60000,
    "ugv2's H2S warmed up, still flagged for its bump");
  assert.equal(await h2s.locator('.sensor-tag').innerText(), 'BUMP FAILED');
  assert.match(await h2s.getAttribute('title'), /last bump test FAILED .* \(read 13\.75 of 25\)/);
  // ugv1's sensors: calibrated (the rig's version 1), trusted once warmed up.
  const o2 = page.locator('tr', { hasText: 'ugv1' }).locator('.gas-line[data-gas="O2"]');
  await waitFor(async () => (await o2.getAttribute('data-sensor-state')) === 'ok', 60000,
    "ugv1's O2 warmed up and trusted");
  assert.equal(await o2.locator('.sensor-tag').innerText(), 'cal v1');
  assert.match(await o2.getAttribute('title'), /calibration v1 \(linear\) by rig on /);
  // On the map: the flagged sensor's readings drawn, amber, among the trusted ones.
  const map = page.locator('#map');
  await waitFor(async () => Number(await map.getAttribute('data-flagged-readings-drawn')) > 20, 30000,
    'amber readings on the map');
  // Every sensor is flagged while it warms up; after that only one of eight is.
  await waitFor(async () => {
    const drawn = Number(await map.getAttribute('data-readings-drawn'));
    const flagged = Number(await map.getAttribute('data-flagged-readings-drawn'));
    return flagged > 20 && drawn > flagged * 2;
  }, 90000, 'trusted readings to outnumber the flagged ones');
  // The pixels: amber dots where ugv2 drove.
  const amber = await page.evaluate(() => {
    const c = document.querySelector('#map');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] > 240 && d[i + 1] > 160 && d[i + 1] < 200 && d[i + 2] < 30) n++;
    }
    return n;
  });
  assert.ok(amber > 50, `${amber} amber pixels`);

  // The H2S gas map is drawn from every reading, the flagged ones too, and its legend says how
  // many came from flagged sensors (ugv2's H2S cell: about half of them).
  await waitFor(async () => (await page.locator('#gas-layer option[value="H2S"]').count()) > 0,
    20000, 'the H2S map in the gas layer list');
  await page.selectOption('#gas-layer', 'H2S');
  const note = page.locator('#gas-legend .gl-flagged');
  // Redrawn as readings come: more than a handful from the flagged cell.
  await waitFor(async () => (await note.count()) > 0
    && Number(await note.getAttribute('data-flagged-readings')) > 20, 15000,
  'the flagged-readings note');
  assert.match(await note.innerText(), /^⚠ \d+ of \d+ readings \(\d+(\.\d)? %\) from flagged sensors/);
  await page.selectOption('#gas-layer', '');
  assert.deepEqual(problems, []);
  await page.close();
});

test('the Sensors tab lists the sensors, records a bump test and compares with a reference', async () => {
  const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
  const problems = [];
  await login(page, run.origin, OPERATOR, problems);
  await page.click('#tab-sensors');
  await page.waitForURL((u) => u.hash === '#sensors');
  const rows = page.locator('#sensors-body tr[data-sensor]');
  await waitFor(async () => (await rows.count()) === 8, 30000, 'eight sensors listed');
  const failed = page.locator('#sensors-body tr[data-robot="ugv2"][data-sensor="gas-H2S"]');
  assert.equal(await failed.getAttribute('data-state'), 'flagged');
  assert.match(await failed.innerText(), /FAILED .*13\.75 of 25/);

  // A new bump test of ugv2's H2S cell that passes clears the flag.
  await page.selectOption('#bump-sensor', 'ugv2/gas-H2S');
  await page.fill('#bump-applied', '25');
  await page.fill('#bump-response', '24.1');
  await page.click('#bump-form button[type=submit]');
  await waitFor(async () => /^Passed/.test(await page.locator('#bump-status').innerText()), 10000,
    'the bump test recorded');
  await waitFor(async () => (await failed.getAttribute('data-state')) === 'ok', 15000,
    'the sensor trusted again');
  // A failing one is said to fail.
  await page.fill('#bump-response', '9');
  await page.click('#bump-form button[type=submit]');
  await waitFor(async () => /^FAILED/.test(await page.locator('#bump-status').innerText()), 10000,
    'the failed bump said');

  // A reference log: ugv1's own O2 readings, 5 s earlier and 0.3 %vol lower.
  const res = await page.request.get(`${run.origin}/api/readings/export?format=csv&robot=ugv1&sensor=gas-O2`);
  const lines = (await res.text()).trim().split('\r\n');
  const header = lines[0].split(',');
  const t = header.indexOf('time');
  const v = header.indexOf('value');
  const ref = ['time,value'];
  for (const line of lines.slice(1)) {
    const cells = line.split(',');
    ref.push(`${(Date.parse(cells[t]) / 1000 - 5).toFixed(3)},${(Number(cells[v]) - 0.3).toFixed(4)}`);
  }
  assert.ok(ref.length > 100, `${ref.length} reference rows`);
  const file = join(run.dir, 'ref.csv');
  writeFileSync(file, ref.slice(0, 1500).join('\n') + '\n');
  await page.selectOption('#compare-sensor', 'ugv1/gas-O2');
  await page.setInputFiles('#compare-file', file);
  await page.click('#compare-form button[type=submit]');
  await waitFor(async () => !(await page.locator('#compare-result').isHidden()), 15000,
    'the comparison');
  const metric = (k) => page.locator(`#compare-result dd[data-metric="${k}"]`).innerText();
  assert.match(await metric('lag'), /^5 s$/);
  const bias = await metric('bias');
  assert.match(bias, / %vol$/);
  assert.ok(Math.abs(parseFloat(bias) - 0.3) < 0.01, bias);
  assert.ok(Number(await page.locator('#compare-chart').getAttribute('data-points')) > 100);
  assert.deepEqual(problems, []);
  // A log that is not CSV: a clear error, no result (the browser logs the 400).
  writeFileSync(file, 'time,value\n2026-12-22T10:00:00Z,x\n');
  await page.setInputFiles('#compare-file', file);
  await page.click('#compare-form button[type=submit]');
  await waitFor(async () => /line 2: 'x' in value/.test(await page.locator('#compare-status').innerText()),
    10000, 'the error');
  assert.ok(problems.every((p) => /status of 400/.test(p)), problems.join('\n'));
  await page.close();
});

// A vendor's robot written from docs/robot-link.md: a multi-gas unit that calibrates itself
// (onboard_calibration in its hello) and sends no odometry and no odometry_pose, so the station
// cannot place its readings (§ 3.10). The panel says "cal on robot" (trusted, not flagged), its
// CO alarm row says "position unknown", and the header counts the unplaced readings.
test('a robot calibrated on board, whose readings cannot be placed: cal on robot, position unknown', async () => {
  const { default: WebSocket } = await import('ws');
  const token = run.cli(['robots', 'add', 'vendor7', '--kind', 'ugv']);
  const ws = new WebSocket(`ws://127.0.0.1:${run.port}/robot`);
  const now = () => Date.now() / 1000;
  await new Promise((resolve, reject) => { ws.on('open', resolve); ws.on('error', reject); });
  const welcomed = new Promise((resolve) => ws.on('message', (d) => {
    if (JSON.parse(d).type === 'welcome') resolve();
  }));
  ws.send(JSON.stringify({ v: 1, type: 'hello', robot: 'vendor7', seq: 0, stamp: now(), data: {
    kind: 'ugv', token, boot_id: 'v7-1', sensors: [{ id: 'co', type: 'gas', gas: 'CO', unit: 'ppm',
      onboard_calibration: { calibrated_at: now() - 10 * 86400, bump_tested_at: now() - 3600, bump_passed: true } }] } }));
  await welcomed;
  let seq = 1;
  const timer = setInterval(() => {
    ws.send(JSON.stringify({ v: 1, type: 'gas', robot: 'vendor7', seq: seq++, stamp: now(),
      data: { sensor_id: 'co', gas: 'CO', value: 80, unit: 'ppm' } }));
  }, 500);
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const problems = [];
  try {
    await login(page, run.origin, OPERATOR, problems);
    const co = page.locator('tr', { hasText: 'vendor7' }).locator('.gas-line[data-gas="CO"]');
    await waitFor(async () => (await co.count()) > 0 &&
      (await co.locator('.sensor-tag').innerText()) === 'cal on robot', 20000, "vendor7's CO: cal on robot");
    assert.notEqual(await co.getAttribute('data-sensor-state'), 'flagged');
    assert.match(await co.getAttribute('title'), /calibrated on the robot/);
    const row = page.locator('#alarm-list tr', { hasText: 'vendor7' }).first();
    await waitFor(async () => (await row.count()) > 0, 20000, "vendor7's CO alarm");
    assert.equal(await row.locator('.pos-unknown').innerText(), 'position unknown');
    await waitFor(async () => !(await page.locator('#stat-unplaced-box').isHidden()), 10000,
      'the unplaced readings in the header');
    assert.ok(Number((await page.locator('#stat-unplaced').innerText()).replace(/\D/g, '')) >= 1);
    assert.deepEqual(problems, []);
  } finally {
    clearInterval(timer);
    ws.close();
    await page.close();
  }
});
