// Canvas map: occupancy tiles, trajectories, alarm markers, go-to targets, robot markers and a
// scale bar, in the site frame (metres, y up). Renders on requestAnimationFrame only when something
// marked it dirty.

import { LEVELS, MAP_BG, ROBOT_LOST, levelColour } from './theme.js';
import { DASH, fmtDistance, fmtMgrs, isNum, untrustedFlags } from './format.js';
import { toMgrs } from './mgrs.js';
import { siteToWgs84 } from './geo.js';
import { isActive } from './commands.js';
import { missionActive } from './store.js';
import { drawShape } from './planning_layer.js';

const MIN_SCALE = 0.05;   // px per metre: a 20 km view, far beyond any mine
const MAX_SCALE = 4000;   // px per metre: one 5 cm cell is 200 px
const FIT_PAD_PX = 48;
const FIT_MIN_SPAN_M = 10; // a lone robot is fitted into a 10 m view, not zoomed to the maximum
const DRAG_START_PX = 4;   // below this a press is a click (robot selection), not a pan
const ROBOT_HIT_PX = 20;
const MARKER_PX = 14;      // robot triangle length, constant on screen
const ALARM_R_PX = 7;
const TARGET_R_PX = 9;
const PREVIEW_COLOUR = '#ffd54f';
// Gas readings where they were taken: a trusted sensor's small and quiet, a flagged sensor's
// (failed bump test, overdue, warming up, out of range) amber and larger: kept, not hidden.
const READING_PX = 2;
const FLAGGED_READING_PX = 3.5;
const READING_COLOUR = 'rgba(190, 205, 220, 0.45)';
const FLAGGED_READING_COLOUR = '#ffb300';

export class MapView {
  // tiles: TileLayer; store: Store; onSelectRobot(id); onViewModeChange(autoFit);
  // onClick(x, y): a click (not a pan) at site x, y; returning true consumes it (no selection).
  constructor(canvas, { tiles, store, onSelectRobot, onViewModeChange, onClick, cursorEl, gasLayer, planningLayer }) {
    this.canvas = canvas;
    this.gasLayer = gasLayer || null;
    this.planningLayer = planningLayer || null;
    this.preview = null; // a plan waiting for confirmation (POST /api/robots/ID/goal)
    this.ctx = canvas.getContext('2d', { alpha: false });
    this.tiles = tiles;
    this.store = store;
    this.onSelectRobot = onSelectRobot || (() => {});
    this.onViewModeChange = onViewModeChange || (() => {});
    this.onClick = onClick || (() => false);
    this.cursorEl = cursorEl;

    this.view = { cx: 0, cy: 0, scale: 20, width: 0, height: 0 };
    this.dpr = 1;
    this.autoFit = true;      // follow the data until the operator pans or zooms
    this.selectedRobot = null;
    this.highlightAlarm = null;

    this._dirty = true;
    this._raf = 0;
    this._drag = null;
    this._robotsDrawn = 0;

    this._bindInput();
    new ResizeObserver(() => this.markDirty()).observe(canvas);
    this.markDirty();
  }

  // plan: the station's plan JSON, or null.
  setPreview(plan) {
    this.preview = plan && Array.isArray(plan.path) ? plan : null;
    this.canvas.dataset.preview = this.preview ? String(this.preview.id) : '';
    this.markDirty();
  }

  markDirty() {
    this._dirty = true;
    if (!this._raf) this._raf = requestAnimationFrame(() => this._frame());
  }

  // Fit button: fit now and keep fitting as the map grows, until the next pan/zoom.
  fit() {
    this._setAutoFit(true);
    this.markDirty();
  }

  zoomBy(factor, sx = this.view.width / 2, sy = this.view.height / 2) {
    const v = this.view;
    const [wx, wy] = this.screenToWorld(sx, sy);
    v.scale = clamp(v.scale * factor, MIN_SCALE, MAX_SCALE);
    // Keep the world point under (sx, sy) fixed.
    v.cx = wx - (sx - v.width / 2) / v.scale;
    v.cy = wy + (sy - v.height / 2) / v.scale;
    this._setAutoFit(false);
    this.markDirty();
  }

  centreOn(x, y) {
    if (!isNum(x) || !isNum(y)) return;
    this.view.cx = x;
    this.view.cy = y;
    this._setAutoFit(false);
    this.markDirty();
  }

  setSelectedRobot(id) {
    if (id === this.selectedRobot) return;
    this.selectedRobot = id;
    this.markDirty();
  }

  setHighlightAlarm(id) {
    this.highlightAlarm = id;
    this.markDirty();
  }

  worldToScreen(x, y) {
    const v = this.view;
    return [v.width / 2 + (x - v.cx) * v.scale, v.height / 2 - (y - v.cy) * v.scale];
  }

  screenToWorld(sx, sy) {
    const v = this.view;
    return [v.cx + (sx - v.width / 2) / v.scale, v.cy - (sy - v.height / 2) / v.scale];
  }

  _setAutoFit(on) {
    if (this.autoFit === on) return;
    this.autoFit = on;
    this.onViewModeChange(on);
  }

  // ---- input -------------------------------------------------------------------------------

  _bindInput() {
    const c = this.canvas;
    const local = (e) => {
      const r = c.getBoundingClientRect();
      return [e.clientX - r.left, e.clientY - r.top];
    };

    c.addEventListener('pointerdown', (e) => {
      if (e.button !== 0) return;
      const [x, y] = local(e);
      c.setPointerCapture(e.pointerId);
      this._drag = { id: e.pointerId, x, y, cx: this.view.cx, cy: this.view.cy, moved: false };
    });

    c.addEventListener('pointermove', (e) => {
      const [x, y] = local(e);
      this._showCursor(x, y);
      const d = this._drag;
      if (!d || d.id !== e.pointerId) return;
      const dx = x - d.x;
      const dy = y - d.y;
      if (!d.moved && Math.hypot(dx, dy) < DRAG_START_PX) return;
      if (!d.moved) {
        d.moved = true;
        c.classList.add('panning');
        this._setAutoFit(false);
      }
      this.view.cx = d.cx - dx / this.view.scale;
      this.view.cy = d.cy + dy / this.view.scale;
      this.markDirty();
    });

    const endDrag = (e, click) => {
      const d = this._drag;
      if (!d || d.id !== e.pointerId) return;
      this._drag = null;
      c.classList.remove('panning');
      if (click && !d.moved) {
        const [wx, wy] = this.screenToWorld(d.x, d.y);
        if (this.onClick(wx, wy)) return;
        const id = this._robotAt(d.x, d.y);
        if (id) this.onSelectRobot(id);
      }
    };
    c.addEventListener('pointerup', (e) => endDrag(e, true));
    c.addEventListener('pointercancel', (e) => endDrag(e, false));
    c.addEventListener('pointerleave', () => this._showCursor(null));

    c.addEventListener('wheel', (e) => {
      e.preventDefault();
      const [x, y] = local(e);
      // Normalise line/page deltas to pixels so a mouse notch and a trackpad feel alike.
      const unit = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? this.view.height : 1;
      const dy = clamp(e.deltaY * unit, -300, 300);
      this.zoomBy(Math.exp(-dy * 0.0015), x, y);
    }, { passive: false });
  }

  // Site x/y and WGS84 latitude/longitude under the pointer (at the origin's altitude).
  _showCursor(sx, sy) {
    if (!this.cursorEl) return;
    if (sx === null) {
      this.cursorEl.textContent = `x ${DASH} m   y ${DASH} m   lat ${DASH}   lon ${DASH}   MGRS ${DASH}`;
      return;
    }
    const [x, y] = this.screenToWorld(sx, sy);
    const toGeo = this._geo();
    const g = toGeo ? toGeo(x, y) : null;
    const ll = g ? `lat ${g.lat.toFixed(6)}   lon ${g.lon.toFixed(6)}` : `lat ${DASH}   lon ${DASH}`;
    const grid = g ? toMgrs(g.lat, g.lon) : '';
    this.cursorEl.textContent = `x ${x.toFixed(2)} m   y ${y.toFixed(2)} m   ${ll}`
      + `   MGRS ${grid ? fmtMgrs(grid) : DASH}   ${tieLabel(this.store.site)}`;
    this.cursorEl.title = tieTitle(this.store.site);
  }

  // The converter for the current hello's site, rebuilt when a new hello replaces it.
  _geo() {
    const site = this.store.site;
    if (site !== this._geoSite) {
      this._geoSite = site;
      this._geoFn = siteToWgs84(site);
    }
    return this._geoFn;
  }

  _robotAt(sx, sy) {
    let best = null;
    let bestD = ROBOT_HIT_PX;
    for (const r of this.store.robots.values()) {
      if (!r.pose) continue;
      const [px, py] = this.worldToScreen(r.pose.x, r.pose.y);
      const d = Math.hypot(px - sx, py - sy);
      if (d < bestD) {
        bestD = d;
        best = r.id;
      }
    }
    return best;
  }

  // ---- fitting -----------------------------------------------------------------------------

  _dataBounds() {
    const b = { minX: Infinity, minY: Infinity, maxX: -Infinity, maxY: -Infinity };
    const add = (x0, y0, x1, y1) => {
      if (x0 < b.minX) b.minX = x0;
      if (y0 < b.minY) b.minY = y0;
      if (x1 > b.maxX) b.maxX = x1;
      if (y1 > b.maxY) b.maxY = y1;
    };
    const tb = this.tiles.bounds();
    if (tb) add(tb.minX, tb.minY, tb.maxX, tb.maxY);
    for (const r of this.store.robots.values()) {
      if (r.box.minX <= r.box.maxX) add(r.box.minX, r.box.minY, r.box.maxX, r.box.maxY);
      if (r.pose) add(r.pose.x, r.pose.y, r.pose.x, r.pose.y);
    }
    return b.minX <= b.maxX ? b : null;
  }

  _fitToData() {
    const b = this._dataBounds();
    if (!b) return;
    const v = this.view;
    const w = Math.max(1, v.width - 2 * FIT_PAD_PX);
    const h = Math.max(1, v.height - 2 * FIT_PAD_PX);
    const spanX = Math.max(b.maxX - b.minX, FIT_MIN_SPAN_M);
    const spanY = Math.max(b.maxY - b.minY, FIT_MIN_SPAN_M);
    v.scale = clamp(Math.min(w / spanX, h / spanY), MIN_SCALE, MAX_SCALE);
    v.cx = (b.minX + b.maxX) / 2;
    v.cy = (b.minY + b.maxY) / 2;
  }

  // ---- rendering ---------------------------------------------------------------------------

  _resize() {
    const rect = this.canvas.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(rect.width * dpr));
    const h = Math.max(1, Math.round(rect.height * dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    this.dpr = dpr;
    this.view.width = rect.width;
    this.view.height = rect.height;
  }

  _frame() {
    this._raf = 0;
    if (!this._dirty) return;
    this._dirty = false;
    try {
      this._render();
    } catch (err) {
      // A drawing bug must not stop future frames; the next change will try again.
      console.error('map render failed', err);
    }
  }

  _render() {
    this._resize();
    if (this.view.width < 2 || this.view.height < 2) return;
    if (this.autoFit) this._fitToData();

    const ctx = this.ctx;
    const dpr = this.dpr;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.imageSmoothingEnabled = false;
    ctx.fillStyle = MAP_BG;
    ctx.fillRect(0, 0, this.canvas.width, this.canvas.height);
    this.tiles.draw(ctx, this.view, dpr);

    // Vector layers in CSS pixels; the gas map under them.
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const toScreen = (x, y) => this.worldToScreen(x, y);
    if (this.gasLayer) this.gasLayer.draw(ctx, toScreen);
    if (this.planningLayer) this.planningLayer.draw(ctx, toScreen, this.view.scale);
    this._drawOrigin(ctx);
    const robots = this.store.sortedRobots();
    for (const r of robots) this._drawTrail(ctx, r);
    this._drawReadings(ctx);
    this._drawMissions(ctx);
    this._drawPreview(ctx);
    this._drawAlarms(ctx);
    this._drawTargets(ctx);
    let drawn = 0;
    for (const r of robots) {
      if (r.id !== this.selectedRobot && this._drawRobot(ctx, r)) drawn++;
    }
    // Selected robot last, so its marker and label are never hidden under another robot.
    const sel = this.store.robots.get(this.selectedRobot);
    if (sel && this._drawRobot(ctx, sel)) drawn++;
    this._drawScaleBar(ctx);
    this._drawNorth(ctx);

    if (drawn !== this._robotsDrawn) {
      this._robotsDrawn = drawn;
      this.canvas.dataset.robotsDrawn = String(drawn);
    }
  }

  _drawOrigin(ctx) {
    const [x, y] = this.worldToScreen(0, 0);
    if (x < -10 || y < -10 || x > this.view.width + 10 || y > this.view.height + 10) return;
    ctx.strokeStyle = 'rgba(154, 167, 180, 0.7)';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(x - 8, y);
    ctx.lineTo(x + 8, y);
    ctx.moveTo(x, y - 8);
    ctx.lineTo(x, y + 8);
    ctx.stroke();
  }

  _drawTrail(ctx, r) {
    const t = r.trail;
    const n = t.length;
    if (n < 2 && !r.pose) return;
    const v = this.view;
    const s = v.scale;
    const ox = v.width / 2 - v.cx * s;
    const oy = v.height / 2 + v.cy * s;

    ctx.beginPath();
    let lx = 0;
    let ly = 0;
    let started = false;
    for (let i = 0; i < n; i += 2) {
      const x = ox + t[i] * s;
      const y = oy - t[i + 1] * s;
      if (!started) {
        ctx.moveTo(x, y);
        started = true;
      } else if (Math.abs(x - lx) + Math.abs(y - ly) < 1.5 && i < n - 2) {
        continue; // screen-space decimation: sub-pixel steps add nothing but stroke time
      } else {
        ctx.lineTo(x, y);
      }
      lx = x;
      ly = y;
    }
    // Join the decimated trail to the live pose so the line ends at the marker.
    if (r.pose && started) ctx.lineTo(ox + r.pose.x * s, oy - r.pose.y * s);
    if (!started) return;

    ctx.lineJoin = 'round';
    ctx.lineCap = 'round';
    ctx.strokeStyle = 'rgba(0, 0, 0, 0.55)'; // dark casing keeps the line readable over walls
    ctx.lineWidth = 5;
    ctx.stroke();
    ctx.strokeStyle = r.connected ? r.colour : ROBOT_LOST;
    ctx.lineWidth = 2.5;
    ctx.stroke();
  }

  _drawReadings(ctx) {
    const points = this.store.readingPoints;
    const W = this.view.width;
    const H = this.view.height;
    let drawn = 0;
    let flagged = 0;
    // Trusted first, flagged on top.
    for (const pass of [false, true]) {
      ctx.beginPath();
      for (const p of points) {
        if ((untrustedFlags(p.flags).length > 0) !== pass) continue;
        const [x, y] = this.worldToScreen(p.x, p.y);
        if (x < -5 || y < -5 || x > W + 5 || y > H + 5) continue;
        const r = pass ? FLAGGED_READING_PX : READING_PX;
        ctx.moveTo(x + r, y);
        ctx.arc(x, y, r, 0, Math.PI * 2);
        drawn++;
        if (pass) flagged++;
      }
      ctx.fillStyle = pass ? FLAGGED_READING_COLOUR : READING_COLOUR;
      ctx.fill();
      if (pass) {
        ctx.lineWidth = 0.75;
        ctx.strokeStyle = 'rgba(0, 0, 0, 0.6)';
        ctx.stroke();
      }
    }
    // For tests and tooling: how many readings, and flagged ones, are on screen.
    if (this.canvas.dataset.readingsDrawn !== String(drawn)) this.canvas.dataset.readingsDrawn = String(drawn);
    if (this.canvas.dataset.flaggedReadingsDrawn !== String(flagged)) {
      this.canvas.dataset.flaggedReadingsDrawn = String(flagged);
    }
  }

  _drawAlarms(ctx) {
    const alarms = this.store.alarms;
    if (alarms.length === 0) return;
    const W = this.view.width;
    const H = this.view.height;
    let highlighted = null;
    // Least severe first (unknown levels below A1) so an IDLH marker is never covered by an A1
    // at the same spot; within a level, oldest first so the newest is on top.
    for (const level of [null, ...LEVELS]) {
      for (let i = alarms.length - 1; i >= 0; i--) {
        const a = alarms[i];
        const known = LEVELS.includes(a.level);
        if (level === null ? known : a.level !== level) continue;
        if (!isNum(a.x) || !isNum(a.y)) continue;
        const [x, y] = this.worldToScreen(a.x, a.y);
        if (x < -20 || y < -20 || x > W + 20 || y > H + 20) continue;
        if (a.id === this.highlightAlarm) highlighted = [x, y];
        const c = levelColour(a.level);
        const idlh = a.level === 'IDLH';
        ctx.beginPath();
        ctx.arc(x, y, idlh ? ALARM_R_PX + 2 : ALARM_R_PX, 0, Math.PI * 2);
        ctx.fillStyle = hexAlpha(c, 0.35);
        ctx.fill();
        ctx.lineWidth = idlh ? 4.5 : 2.5;
        ctx.strokeStyle = c;
        ctx.stroke();
        if (idlh) {
          ctx.beginPath();
          ctx.arc(x, y, ALARM_R_PX + 6, 0, Math.PI * 2);
          ctx.lineWidth = 1.5;
          ctx.stroke();
        }
      }
    }
    if (highlighted) {
      ctx.beginPath();
      ctx.arc(highlighted[0], highlighted[1], ALARM_R_PX + 11, 0, Math.PI * 2);
      ctx.lineWidth = 2;
      ctx.strokeStyle = '#ffffff';
      ctx.setLineDash([4, 3]);
      ctx.stroke();
      ctx.setLineDash([]);
    }
  }

  // The target of each robot's newest go_to_pose still in progress: a ring and cross in the
  // robot's colour, joined to the robot by a dashed line.
  _drawTargets(ctx) {
    const done = new Set(); // robots whose newest motion command was seen
    for (const c of this.store.commands) {
      if (done.has(c.robot) || !['go_to_pose', 'follow_path', 'return_home', 'explore', 'stop'].includes(c.command)) {
        continue;
      }
      done.add(c.robot); // an older go-to was superseded by this motion command
      if (c.command !== 'go_to_pose' || !isActive(c.state)) continue;
      const tx = c.args.x_m;
      const ty = c.args.y_m;
      if (!isNum(tx) || !isNum(ty)) continue;
      const r = this.store.robots.get(c.robot);
      const colour = r && r.connected ? r.colour : ROBOT_LOST;
      const [x, y] = this.worldToScreen(tx, ty);
      ctx.lineWidth = 2;
      ctx.strokeStyle = colour;
      if (r && r.pose) {
        const [rx, ry] = this.worldToScreen(r.pose.x, r.pose.y);
        ctx.setLineDash([5, 5]);
        ctx.beginPath();
        ctx.moveTo(rx, ry);
        ctx.lineTo(x, y);
        ctx.stroke();
        ctx.setLineDash([]);
      }
      ctx.beginPath();
      ctx.arc(x, y, TARGET_R_PX, 0, Math.PI * 2);
      ctx.moveTo(x - TARGET_R_PX - 4, y);
      ctx.lineTo(x + TARGET_R_PX + 4, y);
      ctx.moveTo(x, y - TARGET_R_PX - 4);
      ctx.lineTo(x, y + TARGET_R_PX + 4);
      ctx.strokeStyle = 'rgba(0, 0, 0, 0.6)';
      ctx.lineWidth = 4.5;
      ctx.stroke();
      ctx.strokeStyle = colour;
      ctx.lineWidth = 2;
      ctx.stroke();
    }
  }

  // Each robot's mission under way: its route, dashed in the robot's colour, and the goal.
  _drawMissions(ctx) {
    let drawn = 0;
    for (const m of this.store.missions.values()) {
      if (!missionActive(m) || m.path.length < 4) continue;
      const r = this.store.robots.get(m.robot);
      const colour = r && r.connected ? r.colour : ROBOT_LOST;
      this._polyline(ctx, m.path, colour, 2.5, [8, 5]);
      const n = m.path.length;
      this._goalMarker(ctx, m.path[n - 2], m.path[n - 1], colour);
      drawn++;
    }
    if (this.canvas.dataset.missionPaths !== String(drawn)) this.canvas.dataset.missionPaths = String(drawn);
  }

  // The plan waiting for the operator's yes: solid and bright, with the shapes it passes.
  _drawPreview(ctx) {
    const p = this.preview;
    if (!p) return;
    ctx.strokeStyle = PREVIEW_COLOUR;
    ctx.lineWidth = 1.5;
    for (const sh of p.shapes_used || []) drawShape(ctx, sh, (x, y) => this.worldToScreen(x, y), this.view.scale);
    const flat = [];
    for (const q of p.path) if (Array.isArray(q) && isNum(q[0]) && isNum(q[1])) flat.push(q[0], q[1]);
    if (flat.length < 4) return;
    this._polyline(ctx, flat, PREVIEW_COLOUR, 3, []);
    this._goalMarker(ctx, flat[flat.length - 2], flat[flat.length - 1], PREVIEW_COLOUR);
  }

  _polyline(ctx, flat, colour, width, dash) {
    ctx.beginPath();
    for (let i = 0; i < flat.length; i += 2) {
      const [x, y] = this.worldToScreen(flat[i], flat[i + 1]);
      if (i === 0) ctx.moveTo(x, y);
      else ctx.lineTo(x, y);
    }
    ctx.setLineDash(dash);
    ctx.strokeStyle = 'rgba(0, 0, 0, 0.55)';
    ctx.lineWidth = width + 2.5;
    ctx.stroke();
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.stroke();
    ctx.setLineDash([]);
  }

  _goalMarker(ctx, gx, gy, colour) {
    const [x, y] = this.worldToScreen(gx, gy);
    ctx.beginPath();
    ctx.arc(x, y, TARGET_R_PX, 0, Math.PI * 2);
    ctx.moveTo(x - TARGET_R_PX - 4, y);
    ctx.lineTo(x + TARGET_R_PX + 4, y);
    ctx.moveTo(x, y - TARGET_R_PX - 4);
    ctx.lineTo(x, y + TARGET_R_PX + 4);
    ctx.strokeStyle = 'rgba(0, 0, 0, 0.6)';
    ctx.lineWidth = 4.5;
    ctx.stroke();
    ctx.strokeStyle = colour;
    ctx.lineWidth = 2;
    ctx.stroke();
  }

  // Returns true if the robot has a pose and was drawn.
  _drawRobot(ctx, r) {
    if (!r.pose) return false;
    const [x, y] = this.worldToScreen(r.pose.x, r.pose.y);
    const yaw = isNum(r.pose.yaw) ? r.pose.yaw : 0;
    const fill = r.connected ? r.colour : ROBOT_LOST;
    const selected = r.id === this.selectedRobot;

    if (selected) {
      ctx.beginPath();
      ctx.arc(x, y, MARKER_PX + 5, 0, Math.PI * 2);
      ctx.lineWidth = 2;
      ctx.strokeStyle = '#ffffff';
      ctx.stroke();
    }

    // Screen y points down, so a counter-clockwise yaw is a negative canvas rotation.
    ctx.save();
    ctx.translate(x, y);
    ctx.rotate(-yaw);
    ctx.beginPath();
    ctx.moveTo(MARKER_PX, 0);
    ctx.lineTo(-MARKER_PX * 0.6, MARKER_PX * 0.6);
    ctx.lineTo(-MARKER_PX * 0.3, 0);
    ctx.lineTo(-MARKER_PX * 0.6, -MARKER_PX * 0.6);
    ctx.closePath();
    ctx.fillStyle = fill;
    ctx.fill();
    ctx.lineJoin = 'round';
    ctx.lineWidth = 2;
    ctx.strokeStyle = '#05070a';
    ctx.stroke();
    ctx.restore();

    const label = r.connected ? r.id : `${r.id} (lost)`;
    ctx.font = '600 15px system-ui, "Segoe UI", Roboto, "DejaVu Sans", sans-serif';
    ctx.textBaseline = 'middle';
    ctx.lineJoin = 'round';
    ctx.lineWidth = 4;
    ctx.strokeStyle = '#05070a';
    let lx = x + MARKER_PX + (selected ? 12 : 6);
    // Near the right edge put the label on the left, so the id is never clipped.
    const tw = ctx.measureText(label).width;
    if (lx + tw > this.view.width - 4) lx = x - MARKER_PX - (selected ? 12 : 6) - tw;
    ctx.strokeText(label, lx, y - MARKER_PX);
    ctx.fillStyle = r.connected ? '#ffffff' : '#c4ccd4';
    ctx.fillText(label, lx, y - MARKER_PX);
    return true;
  }

  // North arrow: the site x axis need not point east (hello.site.x_axis_from_east_rad), and a
  // crew reading the map against a mine plan needs to know where north is.
  _drawNorth(ctx) {
    const site = this.store.site;
    if (!site || !isNum(site.lat)) return;
    const th = isNum(site.xAxisFromEast) ? site.xAxisFromEast : 0;
    // North in site coordinates is (sin θ, cos θ); on screen y points down.
    const ux = Math.sin(th);
    const uy = -Math.cos(th);
    const cx = 38;
    const cy = 38;
    ctx.fillStyle = 'rgba(10, 13, 18, 0.8)';
    ctx.strokeStyle = '#263140';
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.arc(cx, cy, 28, 0, Math.PI * 2);
    ctx.fill();
    ctx.stroke();
    // Arrow from 10 px behind the centre to 12 px ahead, then "N" beyond the tip, kept upright.
    const px = -uy;
    const py = ux;
    ctx.beginPath();
    ctx.moveTo(cx + ux * 12, cy + uy * 12);
    ctx.lineTo(cx - ux * 10 + px * 7, cy - uy * 10 + py * 7);
    ctx.lineTo(cx - ux * 5, cy - uy * 5);
    ctx.lineTo(cx - ux * 10 - px * 7, cy - uy * 10 - py * 7);
    ctx.closePath();
    ctx.fillStyle = '#e6edf3';
    ctx.fill();
    ctx.font = '700 13px system-ui, "Segoe UI", Roboto, "DejaVu Sans", sans-serif';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.fillText('N', cx + ux * 20, cy + uy * 20);
    ctx.textAlign = 'start';
  }

  _drawScaleBar(ctx) {
    const s = this.view.scale;
    const target = 150 / s; // the bar is the largest 1-2-5 length that fits in 150 px
    const p = Math.pow(10, Math.floor(Math.log10(target)));
    const m = [1, 2, 5, 10].map((k) => k * p).filter((d) => d <= target).pop() || p;
    const len = m * s;
    const x = 16;
    const y = this.view.height - 22;
    const label = fmtDistance(m);

    ctx.fillStyle = 'rgba(10, 13, 18, 0.8)';
    ctx.fillRect(x - 8, y - 26, len + 16, 38);
    ctx.strokeStyle = '#e6edf3';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x, y - 6);
    ctx.lineTo(x, y);
    ctx.lineTo(x + len, y);
    ctx.lineTo(x + len, y - 6);
    ctx.stroke();
    ctx.font = '600 14px system-ui, "Segoe UI", Roboto, "DejaVu Sans", sans-serif';
    ctx.textBaseline = 'alphabetic';
    ctx.fillStyle = '#e6edf3';
    ctx.fillText(label, x, y - 10);
  }
}

function clamp(v, lo, hi) {
  return v < lo ? lo : v > hi ? hi : v;
}

function hexAlpha(hex, a) {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${(n >> 16) & 255}, ${(n >> 8) & 255}, ${n & 255}, ${a})`;
}

// How far to trust the latitude/longitude: the site frame's tie to WGS84.
export function tieLabel(site) {
  if (!site) return '';
  const f = site.fit;
  if (site.source === 'gps_fit' && f && Number.isFinite(f.originSigmaM)) {
    return `(GPS fit ±${f.originSigmaM.toFixed(1)} m)`;
  }
  return site.source === 'gps_fit' ? '(GPS fit)' : '(configured origin)';
}

function tieTitle(site) {
  const base = 'Pointer position: site x, y in metres and WGS84 latitude, longitude. ';
  if (!site) return base;
  const f = site.fit;
  if (site.source === 'gps_fit' && f) {
    const n = (v, unit) => (Number.isFinite(v) ? `${v}${unit}` : '?');
    return base + `WGS84 from the robots' GPS fixes fitted to their SLAM tracks: ${n(f.fixes, '')} fixes, `
      + `origin ±${n(f.originSigmaM, ' m')}, heading ±${n(f.headingSigmaDeg, '°')} (1σ).`;
  }
  return base + 'WGS84 from the configured site origin and heading.';
}
