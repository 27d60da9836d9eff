// The 3D view: the station's OctoMap (occupied voxels, coloured by height), every robot's 3D
// track and where it is now, the gas readings where they were taken (one gas at a time,
// coloured by value), and the visual landmarks of the feature map. Orbit (left drag), pan
// (right drag or shift), zoom (wheel); site frame, z up.
//
// Drawn on demand (a control moves, data arrives), not every frame, so an idle view costs
// nothing; requests within one frame make one drawing, so a GPU that is slow (or a CPU doing
// its work) is never handed more frames than it can draw. Without a GPU the picture is drawn
// without antialiasing, at one pixel per CSS pixel. The scene is polled every 3 s while the view is on show; the voxels only when the
// OctoMap's version has changed, at most every 6 s (a mine's walls are some 50 000 voxels).

import * as THREE from './vendor/three.module.js';
import { OrbitControls } from './vendor/OrbitControls.js';
import { api } from './api.js';
import { fmtClock } from './format.js';

const SCENE_PERIOD_MS = 3000;
const VOXEL_PERIOD_MS = 6000;
const MAX_VOXELS = 400000;
const BACKGROUND = 0x0a0d12;
const LANDMARK_COLOUR = 0xf8f9fa;

// Dark blue at the floor to pale sand at 4 m: height reads at a glance.
function heightColour(z, out) {
  const t = Math.min(1, Math.max(0, z / 4));
  out.setRGB(0.16 + 0.62 * t, 0.3 + 0.5 * t, 0.55 + 0.2 * t);
  return out;
}

// Gas value ramp: blue (low) → yellow → red (high) over [lo, hi].
function valueColour(v, lo, hi, out) {
  const t = hi > lo ? Math.min(1, Math.max(0, (v - lo) / (hi - lo))) : 0.5;
  if (t < 0.5) out.setRGB(0.2 + 1.4 * t, 0.45 + 0.9 * t, 0.9 - 1.2 * t);
  else out.setRGB(0.9 + 0.2 * (t - 0.5), 0.9 - 1.6 * (t - 0.5), 0.3 - 0.5 * (t - 0.5));
  return out;
}

// What changes when the scene's tracks, landmarks or gas readings do.
function sceneSignature(scene) {
  const tail = (a) => (Array.isArray(a) ? `${a.length}:${a.slice(-4).join(',')}` : '0');
  const parts = [];
  for (const [id, t] of Object.entries(scene.tracks || {})) parts.push(`${id}=${tail(t && t.points)}`);
  for (const g of scene.gas_readings || []) parts.push(`${g.gas}=${tail(g.readings)}`);
  const lm = scene.landmarks;
  parts.push(`lm=${lm ? `${lm.count}:${tail(lm.points)}` : ''}`);
  return parts.join('|');
}

// Whether WebGL runs on the CPU (SwiftShader, llvmpipe): a probe context's renderer name.
function softwareWebGl() {
  try {
    const gl = document.createElement('canvas').getContext('webgl2') ||
      document.createElement('canvas').getContext('webgl');
    if (!gl) return false;
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    const lose = gl.getExtension('WEBGL_lose_context');
    if (lose) lose.loseContext();
    return /swiftshader|llvmpipe|softpipe|software/i.test(name);
  } catch {
    return false;
  }
}

function fmtCount(n) {
  return Number(n).toLocaleString('en-GB');
}

export class View3d {
  // root: the view's section (canvas#view3d-canvas, the controls and the status line inside).
  // store: the live store, for robot colours and positions.
  constructor(root, store) {
    this.root = root;
    this.store = store;
    this.canvas = root.querySelector('#view3d-canvas');
    this.status = root.querySelector('#view3d-status');
    this.gasSelect = root.querySelector('#view3d-gas');
    this.legend = root.querySelector('#view3d-legend');
    this.visible = false;
    this.timers = [];
    this.voxelVersion = -1;
    this.lastVoxelFetch = 0;
    this.sceneData = null;
    this.fitted = false;
    this.counts = { voxels: 0, tracks: 0, gas: 0, landmarks: 0 };

    this.software = softwareWebGl();
    this.canvas.dataset.software = String(this.software);
    this.renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: !this.software });
    this.frameRequested = false;
    this.renderer.setClearColor(BACKGROUND);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(55, 1, 0.05, 2000);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(-20, -25, 25);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.enableDamping = false;
    this.controls.screenSpacePanning = true;
    this.controls.addEventListener('change', () => this.render());
    // While the camera moves, the voxels are drawn as points (a vertex each
    // instead of a box's twelve triangles): a machine without a GPU still
    // follows the mouse. The boxes come back when it stops.
    this.moving = false;
    this.controls.addEventListener('start', () => { this.moving = true; this.showVoxelKind(); });
    this.controls.addEventListener('end', () => {
      this.moving = false;
      this.showVoxelKind();
      this.render();
    });
    this.scene.add(new THREE.HemisphereLight(0xdde6f0, 0x202830, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.2);
    sun.position.set(30, -20, 60);
    this.scene.add(sun);
    this.grid = new THREE.GridHelper(200, 40, 0x2a3542, 0x1a222c);
    this.grid.rotation.x = Math.PI / 2; // the grid in the floor plane (z = 0)
    this.scene.add(this.grid);
    this.voxels = null;
    this.tracks = new THREE.Group();
    this.robots = new THREE.Group();
    this.gas = null;
    this.landmarks = null;
    this.scene.add(this.tracks, this.robots);

    for (const id of ['view3d-voxels', 'view3d-tracks', 'view3d-landmarks']) {
      root.querySelector(`#${id}`).addEventListener('change', () => this.applyLayers());
    }
    this.gasSelect.addEventListener('change', () => this.drawGas());
    root.querySelector('#view3d-reset').addEventListener('click', () => this.fit());
    new ResizeObserver(() => this.resize()).observe(this.canvas);
  }

  show() {
    if (this.visible) return;
    this.visible = true;
    this.resize();
    this.poll();
    this.timers.push(setInterval(() => this.poll(), SCENE_PERIOD_MS));
  }

  hide() {
    this.visible = false;
    for (const t of this.timers) clearInterval(t);
    this.timers = [];
  }

  resize() {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (!w || !h) return;
    this.renderer.setPixelRatio(this.software ? 1 : Math.min(2, window.devicePixelRatio || 1));
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  async poll() {
    const r = await api('/api/scene3d');
    if (!this.visible) return;
    if (!r.ok || !r.body) {
      this.say(`3D scene unavailable (${r.status || 'no answer'})`);
      return;
    }
    this.sceneData = r.body;
    // Tracks, landmarks and readings are rebuilt only when they changed (each
    // poll would otherwise re-upload some 100 000 points for nothing): their
    // counts and newest points say so.
    this.updateGasChoices();
    const sig = `${sceneSignature(r.body)}|gas=${this.gasSelect.value}`;
    // The signature sees counts and newest points; a landmark refined in
    // place is caught by a full rebuild every half minute.
    const stale = Date.now() - (this.rebuiltAt || 0) > 30000;
    if (sig !== this.sceneSignature || stale) {
      this.sceneSignature = sig;
      this.rebuiltAt = Date.now();
      this.drawTracks();
      this.drawLandmarks();
      this.drawGas();
    }
    this.drawRobots();
    const version = Number(r.body.octomap_version) || 0;
    const now = Date.now();
    if (version !== this.voxelVersion && now - this.lastVoxelFetch >= VOXEL_PERIOD_MS - 100) {
      this.lastVoxelFetch = now;
      const v = await api(`/api/map3d/voxels?max=${MAX_VOXELS}`, { timeoutMs: 20000 });
      if (v.ok && v.body && this.visible) {
        this.voxelVersion = version;
        this.drawVoxels(v.body);
      }
    }
    if (!this.fitted && this.hasContent()) this.fit();
    this.say();
    this.render();
  }

  hasContent() {
    return this.counts.voxels > 0 || this.counts.tracks > 0;
  }

  drawVoxels(body) {
    const flat = Array.isArray(body.voxels) ? body.voxels : [];
    const n = Math.floor(flat.length / 5);
    for (const old of [this.voxels, this.voxelPoints]) {
      if (!old) continue;
      this.scene.remove(old);
      old.geometry.dispose();
      old.material.dispose();
    }
    this.voxels = null;
    this.voxelPoints = null;
    this.counts.voxels = n;
    this.voxelInfo = { resolution: body.resolution_m, truncated: !!body.truncated };
    this.canvas.dataset.voxels = String(n);
    if (n === 0) return;
    const mesh = new THREE.InstancedMesh(
      new THREE.BoxGeometry(1, 1, 1),
      new THREE.MeshLambertMaterial({ color: 0xffffff }), n);
    const m = new THREE.Matrix4();
    const c = new THREE.Color();
    const centres = new Float32Array(3 * n), colours = new Float32Array(3 * n);
    for (let i = 0; i < n; i++) {
      const x = flat[5 * i], y = flat[5 * i + 1], z = flat[5 * i + 2];
      const s = flat[5 * i + 3] * 0.96; // a hairline between voxels shows their size
      m.makeScale(s, s, s);
      m.setPosition(x, y, z);
      mesh.setMatrixAt(i, m);
      mesh.setColorAt(i, heightColour(z, c));
      centres.set([x, y, z], 3 * i);
      colours.set([c.r, c.g, c.b], 3 * i);
    }
    const pointsGeometry = new THREE.BufferGeometry();
    pointsGeometry.setAttribute('position', new THREE.BufferAttribute(centres, 3));
    pointsGeometry.setAttribute('color', new THREE.BufferAttribute(colours, 3));
    this.voxelPoints = new THREE.Points(pointsGeometry, new THREE.PointsMaterial({
      size: Number(body.resolution_m) || 0.2, vertexColors: true, sizeAttenuation: true }));
    this.scene.add(this.voxelPoints);
    mesh.instanceMatrix.needsUpdate = true;
    if (mesh.instanceColor) mesh.instanceColor.needsUpdate = true;
    mesh.computeBoundingSphere();
    this.voxels = mesh;
    this.scene.add(mesh);
    this.showVoxelKind();
  }

  showVoxelKind() {
    const on = this.root.querySelector('#view3d-voxels').checked;
    if (this.voxels) this.voxels.visible = on && !this.moving;
    if (this.voxelPoints) this.voxelPoints.visible = on && this.moving;
  }

  drawTracks() {
    for (const child of [...this.tracks.children]) {
      child.geometry.dispose();
      child.material.dispose();
      this.tracks.remove(child);
    }
    const tracks = (this.sceneData && this.sceneData.tracks) || {};
    let drawn = 0;
    for (const [id, t] of Object.entries(tracks)) {
      const pts = Array.isArray(t.points) ? t.points : [];
      if (pts.length < 6) continue;
      const geometry = new THREE.BufferGeometry();
      // Lifted 5 cm so a ground robot's line is not hidden in the floor voxels.
      const lifted = Float32Array.from(pts, (v, i) => (i % 3 === 2 ? v + 0.05 : v));
      geometry.setAttribute('position', new THREE.BufferAttribute(lifted, 3));
      const line = new THREE.Line(geometry,
        new THREE.LineBasicMaterial({ color: new THREE.Color(this.store.colourOf(id)) }));
      line.name = id;
      this.tracks.add(line);
      drawn++;
    }
    this.counts.tracks = drawn;
    this.canvas.dataset.tracks = String(drawn);
    this.tracks.visible = this.root.querySelector('#view3d-tracks').checked;
  }

  drawRobots() {
    for (const child of [...this.robots.children]) {
      child.geometry.dispose();
      child.material.dispose();
      this.robots.remove(child);
    }
    for (const r of this.store.sortedRobots()) {
      if (!r.pose) continue;
      const uav = r.kind === 'uav';
      const mesh = new THREE.Mesh(
        uav ? new THREE.OctahedronGeometry(0.35) : new THREE.BoxGeometry(0.6, 0.5, 0.4),
        new THREE.MeshLambertMaterial({ color: new THREE.Color(this.store.colourOf(r.id)) }));
      mesh.position.set(r.pose.x, r.pose.y, (r.pose.z || 0) + (uav ? 0 : 0.2));
      mesh.rotation.z = r.pose.yaw || 0;
      mesh.name = r.id;
      this.robots.add(mesh);
    }
    this.canvas.dataset.robots = String(this.robots.children.length);
  }

  updateGasChoices() {
    const readings = (this.sceneData && this.sceneData.gas_readings) || [];
    const want = readings.map((g) => g.gas).sort();
    const have = [...this.gasSelect.options].map((o) => o.value).filter((v) => v);
    if (want.join(',') === have.join(',')) return;
    const current = this.gasSelect.value;
    this.gasSelect.replaceChildren(new Option('Gas readings: off', ''),
      ...want.map((g) => new Option(`Gas readings: ${g}`, g)));
    this.gasSelect.value = want.includes(current) ? current : (want[0] || '');
  }

  drawGas() {
    if (this.gas) {
      this.scene.remove(this.gas);
      this.gas.geometry.dispose();
      this.gas.material.dispose();
      this.gas = null;
    }
    const name = this.gasSelect.value;
    const entry = ((this.sceneData && this.sceneData.gas_readings) || []).find((g) => g.gas === name);
    const flat = entry && Array.isArray(entry.readings) ? entry.readings : [];
    const n = Math.floor(flat.length / 4);
    this.counts.gas = n;
    this.canvas.dataset.gasPoints = String(n);
    if (!n) {
      this.legend.hidden = true;
      this.render();
      return;
    }
    let lo = Infinity, hi = -Infinity;
    for (let i = 0; i < n; i++) {
      lo = Math.min(lo, flat[4 * i + 3]);
      hi = Math.max(hi, flat[4 * i + 3]);
    }
    const positions = new Float32Array(3 * n), colours = new Float32Array(3 * n);
    const c = new THREE.Color();
    for (let i = 0; i < n; i++) {
      positions.set([flat[4 * i], flat[4 * i + 1], flat[4 * i + 2] + 0.1], 3 * i);
      valueColour(flat[4 * i + 3], lo, hi, c);
      colours.set([c.r, c.g, c.b], 3 * i);
    }
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    geometry.setAttribute('color', new THREE.BufferAttribute(colours, 3));
    this.gas = new THREE.Points(geometry,
      new THREE.PointsMaterial({ size: 0.45, vertexColors: true, sizeAttenuation: true }));
    this.scene.add(this.gas);
    this.legend.hidden = false;
    this.legend.textContent = `${name}: ${fmtCount(n)} readings, ${lo.toPrecision(3)} (blue) to ` +
      `${hi.toPrecision(3)} ${entry.unit || ''} (red)`;
    this.render();
  }

  drawLandmarks() {
    if (this.landmarks) {
      this.scene.remove(this.landmarks);
      this.landmarks.geometry.dispose();
      this.landmarks.material.dispose();
      this.landmarks = null;
    }
    const lm = this.sceneData && this.sceneData.landmarks;
    const flat = lm && Array.isArray(lm.points) ? lm.points : [];
    const n = Math.floor(flat.length / 3);
    this.counts.landmarks = n;
    this.canvas.dataset.landmarks = String(n);
    if (!n) return;
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(Float32Array.from(flat), 3));
    this.landmarks = new THREE.Points(geometry,
      new THREE.PointsMaterial({ size: 0.12, color: LANDMARK_COLOUR, sizeAttenuation: true }));
    this.landmarks.visible = this.root.querySelector('#view3d-landmarks').checked;
    this.scene.add(this.landmarks);
  }

  applyLayers() {
    this.showVoxelKind();
    this.tracks.visible = this.root.querySelector('#view3d-tracks').checked;
    if (this.landmarks) this.landmarks.visible = this.root.querySelector('#view3d-landmarks').checked;
    this.render();
  }

  // Looks at everything from the south-west, above.
  fit() {
    const box = new THREE.Box3();
    if (this.voxels) {
      this.voxels.computeBoundingBox();
      box.union(this.voxels.boundingBox);
    }
    box.expandByObject(this.tracks);
    box.expandByObject(this.robots);
    if (box.isEmpty()) return;
    this.fitted = true;
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    this.controls.target.copy(centre);
    this.camera.position.set(centre.x - 0.45 * size, centre.y - 0.6 * size, centre.z + 0.55 * size);
    this.camera.near = Math.max(0.05, size / 2000);
    this.camera.far = size * 20;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.render();
  }

  say(problem = '') {
    if (problem) {
      this.status.textContent = problem;
      return;
    }
    const parts = [];
    if (this.counts.voxels) {
      parts.push(`${fmtCount(this.counts.voxels)} voxels (${this.voxelInfo.resolution} m)` +
        (this.voxelInfo.truncated ? ', more not shown' : ''));
    } else {
      parts.push('no depth data yet');
    }
    parts.push(`${this.counts.tracks} track${this.counts.tracks === 1 ? '' : 's'}`);
    if (this.counts.landmarks) parts.push(`${fmtCount(this.counts.landmarks)} landmarks`);
    parts.push(`updated ${fmtClock(Date.now())}`);
    if (this.software) parts.push('drawn without a GPU');
    this.status.textContent = parts.join(' · ');
  }

  // Asks for a drawing at the next frame; several asks before it make one.
  render() {
    if (!this.visible) return;
    // Where the camera is, at once, for tests and for a bug report's screenshot.
    const p = this.camera.position;
    this.canvas.dataset.camera = `${p.x.toFixed(1)},${p.y.toFixed(1)},${p.z.toFixed(1)}`;
    if (this.frameRequested) return;
    this.frameRequested = true;
    requestAnimationFrame(() => {
      this.frameRequested = false;
      if (!this.visible) return;
      this.renderer.render(this.scene, this.camera);
      const d = this.canvas.dataset;
      d.frames = String((Number(d.frames) || 0) + 1);
    });
  }
}
