// The 3D view in real Chromium (Debian's /usr/bin/chromium via playwright-core; WebGL through
// its software renderer) against the real station, with a ground robot and a UAV from the
// simulator: the OctoMap's voxels, both robots' tracks and the gas readings are drawn, the
// mouse orbits and zooms, layers switch off, and the OctoMap downloads as a .bt file.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { TestRun, launchChromium, waitFor } from './support.mjs';

const run = new TestRun('canary-view3d-');
const dir = run.dir;
let origin = '';
let browser;
const VIEWER = { name: 'vic3d', password: 'viewer-password-3d' };

before(async () => {
  mkdirSync(join(dir, 'tokens'));
  for (const [id, kind] of [['ugv1', 'ugv'], ['uav1', 'uav']]) {
    writeFileSync(join(dir, 'tokens', `${id}.token`), run.cli(['robots', 'add', id, '--kind', kind]));
  }
  run.cli(['users', 'add', VIEWER.name, '--role', 'viewer'], `${VIEWER.password}\n`);
  origin = await run.startStation();
  run.start('canary-sim', ['--station', `ws://127.0.0.1:${run.port}`, '--scenario', 'mine',
    '--robots', 'ugv1,uav1', '--token-dir', join(dir, 'tokens'), '--duration', '3000',
    '--speed', '10', '--seed', '5'], 'sim.log');
  browser = await launchChromium();
});

after(async () => {
  if (browser) await browser.close();
  await run.stop();
});

test('the 3D view draws the OctoMap, both tracks and gas readings; the mouse orbits and zooms', async () => {
  // A smaller window than the dashboard test's: WebGL runs on the CPU here.
  const page = await browser.newPage({ viewport: { width: 1000, height: 700 } });
  const problems = [];
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
  await page.goto(`${origin}/`);
  await page.waitForURL((u) => u.pathname === '/login.html', { timeout: 10000 });
  await page.fill('#login-name', VIEWER.name);
  await page.fill('#login-password', VIEWER.password);
  await page.click('#login-submit');
  await page.waitForURL((u) => u.pathname === '/', { timeout: 15000 });
  // A viewer has the 3D tab, not the Admin one.
  assert.equal(await page.isVisible('#tab-3d'), true);
  assert.equal(await page.isVisible('#tab-admin'), false);
  await page.click('#tab-3d');
  await page.waitForURL((u) => u.hash === '#3d');
  assert.equal(await page.isVisible('#live-view'), false);
  const canvas = page.locator('#view3d-canvas');
  const data = (k) => canvas.getAttribute(`data-${k}`);
  // The UAV's depth camera and the ground robot's: thousands of voxels within a minute.
  await waitFor(async () => Number(await data('voxels')) > 3000, 90000, 'voxels in the 3D view');
  await waitFor(async () => Number(await data('tracks')) === 2, 30000, 'both robots\' tracks');
  assert.equal(Number(await data('robots')), 2);
  assert.match(await page.locator('#view3d-status').innerText(), /voxels \(0\.2 m\) · 2 tracks/);
  // Chromium runs here without a GPU (--disable-gpu): the view knows and says so.
  assert.equal(await data('software'), 'true');
  assert.match(await page.locator('#view3d-status').innerText(), /drawn without a GPU$/);
  // Gas readings: the first gas is chosen; CH4 can be.
  await waitFor(async () => (await page.locator('#view3d-gas option[value="CH4"]').count()) === 1,
    30000, 'CH4 among the gases');
  await page.selectOption('#view3d-gas', 'CH4');
  await waitFor(async () => Number(await data('gas-points')) > 50, 10000, 'CH4 readings drawn');
  assert.match(await page.locator('#view3d-legend').innerText(), /^CH4: [\d,]+ readings, .* %vol \(red\)$/);

  // Orbit: a left drag turns the camera about the target; the wheel zooms in.
  const box = await canvas.boundingBox();
  const before = await data('camera');
  const framesBefore = Number(await data('frames'));
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 200, box.y + box.height / 2 + 40, { steps: 8 });
  await page.mouse.up();
  const orbited = await data('camera');
  assert.notEqual(orbited, before, 'the drag moved the camera');
  // Drawn at the next animation frame, which a software renderer may be slow to give.
  await waitFor(async () => Number(await data('frames')) > framesBefore, 10000,
    'the drag to redraw the scene');
  const distance = (s, t) => {
    const a = s.split(',').map(Number);
    return Math.hypot(a[0] - t[0], a[1] - t[1], a[2] - t[2]);
  };
  const far = await data('camera');
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.wheel(0, -600);
  await waitFor(async () => (await data('camera')) !== far, 5000, 'the wheel to zoom');
  const near = await data('camera');
  assert.ok(distance(near, [0, 0, 0]) !== distance(far, [0, 0, 0]), 'zoom changed the distance');

  // Switching the voxels off changes what is drawn. (A page screenshot of the canvas's box:
  // an element screenshot waits for animation frames, which software WebGL starves.)
  const shot = () => page.screenshot({ clip: box, timeout: 60000 });
  const withVoxels = await shot();
  await page.uncheck('#view3d-voxels');
  await waitFor(async () => !(await shot()).equals(withVoxels), 30000,
    'the picture to change without voxels');
  await page.check('#view3d-voxels');
  await page.click('#view3d-reset');

  // The OctoMap downloads as an OctoMap binary file.
  const bt = await page.evaluate(async () => {
    const r = await fetch('/api/map3d/octomap.bt');
    const bytes = new Uint8Array(await r.arrayBuffer());
    return { status: r.status, head: new TextDecoder().decode(bytes.slice(0, 28)), size: bytes.length,
      disposition: r.headers.get('content-disposition') };
  });
  assert.equal(bt.status, 200);
  assert.equal(bt.head, '# Octomap OcTree binary file');
  assert.ok(bt.size > 10000, `a .bt of ${bt.size} bytes`);
  assert.match(bt.disposition, /canary-site\.bt/);

  // Back to Live: the map is there again, the 3D view stops polling.
  await page.click('#tab-live');
  const live = await page.evaluate(() => {
    const e = document.querySelector('#live-view');
    const r = e.getBoundingClientRect();
    return { hidden: e.hidden, w: r.width, h: r.height, hash: location.hash, view: document.body.dataset.view };
  });
  assert.equal(await page.isVisible('#live-view'), true, JSON.stringify(live));
  assert.equal(await page.isVisible('#view3d'), false);
  assert.deepEqual(problems.filter((p) => !/featuremap\.ply/.test(p)), []);
  await page.close();
});
