// The station state as seen through /live (docs/live-protocol.md). Frames are validated and
// applied here; the views only read. Everything that grows with mission time is bounded.

import { isNum, parseTime } from './format.js';
import { ROBOT_COLOURS } from './theme.js';

export const TRAIL_CAP = 20000;      // trajectory points kept per robot
export const ALARM_CAP = 1000;       // alarms kept for the map markers (the DOM list shows fewer)
export const GAS_WINDOW_S = 300;     // chart history per gas
const GAS_SERIES_CAP = 6000;         // 5 min at 20 Hz; a guard against a chatty sensor

function str(v, fallback = '') {
  return typeof v === 'string' ? v : fallback;
}

function num(v) {
  return isNum(v) ? v : null;
}

function cleanPose(p) {
  if (!p || typeof p !== 'object' || !isNum(p.x_m) || !isNum(p.y_m)) return null;
  return { x: p.x_m, y: p.y_m, z: num(p.z_m), yaw: num(p.yaw_rad) };
}

function cleanGasMap(g) {
  const out = {};
  if (!g || typeof g !== 'object') return out;
  for (const [name, r] of Object.entries(g)) {
    if (r && typeof r === 'object' && isNum(r.value)) {
      out[name] = { value: r.value, unit: str(r.unit), stamp: str(r.stamp) };
    }
  }
  return out;
}

function cleanGps(g) {
  if (!g || typeof g !== 'object' || !isNum(g.lat_deg) || !isNum(g.lon_deg)) return null;
  return { lat: g.lat_deg, lon: g.lon_deg, alt: num(g.alt_m), status: str(g.status) };
}

let localAlarmSeq = 0;

function cleanAlarm(a) {
  if (!a || typeof a !== 'object') return null;
  // Alarm ids come from the station; a missing one still gets a unique key so the row shows.
  const id = a.id !== undefined && a.id !== null ? String(a.id) : `local-${++localAlarmSeq}`;
  return {
    id,
    time: str(a.time),
    timeMs: parseTime(a.time),
    robot: str(a.robot),
    gas: str(a.gas),
    value: num(a.value),
    unit: str(a.unit),
    level: str(a.level).toUpperCase(),
    threshold: num(a.threshold),
    x: num(a.x_m),
    y: num(a.y_m),
    z: num(a.z_m),
    lat: num(a.lat_deg),
    lon: num(a.lon_deg),
    alt: num(a.alt_m),
  };
}

// Flat [x0, y0, x1, y1, …] arrays: half the memory of [[x, y]] and fast to stroke.
function appendPoints(robot, pts) {
  if (!Array.isArray(pts)) return 0;
  let added = 0;
  const t = robot.trail;
  for (const p of pts) {
    if (Array.isArray(p) && isNum(p[0]) && isNum(p[1])) {
      t.push(p[0], p[1]);
      growBox(robot.box, p[0], p[1]);
      added++;
    }
  }
  if (t.length > TRAIL_CAP * 2) thinTrail(t);
  return added;
}

// When the cap is hit, thin the older half to every second point instead of dropping it:
// the crew keeps the whole explored path, only at lower detail where it is oldest.
function thinTrail(t) {
  const half = Math.floor(t.length / 4) * 2; // index of the middle point, kept even
  let w = 0;
  for (let r = 0; r < half; r += 4) {
    t[w++] = t[r];
    t[w++] = t[r + 1];
  }
  for (let r = half; r < t.length; r++) t[w++] = t[r];
  t.length = w;
}

function growBox(b, x, y) {
  if (x < b.minX) b.minX = x;
  if (x > b.maxX) b.maxX = x;
  if (y < b.minY) b.minY = y;
  if (y > b.maxY) b.maxY = y;
}

function emptyBox() {
  return { minX: Infinity, minY: Infinity, maxX: -Infinity, maxY: -Infinity };
}

export class Store {
  constructor() {
    // Robot id → palette slot. Kept across reconnects so a robot's colour never changes.
    this._colourSlots = new Map();
    this.reset();
  }

  reset() {
    this.version = null;
    this.grid = null;   // { resolution, cells }
    this.site = null;
    this.robots = new Map();
    this.alarms = [];   // newest first
    this._alarmIds = new Set();
    this.stats = null;
    this.gas = new Map(); // robot id → Map(gas name → { unit, t: [s], v: [] })
  }

  colourOf(id) {
    let slot = this._colourSlots.get(id);
    if (slot === undefined) {
      slot = this._colourSlots.size;
      this._colourSlots.set(id, slot);
    }
    return ROBOT_COLOURS[slot % ROBOT_COLOURS.length];
  }

  // The protocol says a fresh hello means "discard your state".
  applyHello(m) {
    this.reset();
    this.version = str(m.version, null);
    const g = m.grid || {};
    if (isNum(g.resolution_m) && g.resolution_m > 0 && Number.isInteger(g.tile_cells) && g.tile_cells > 0) {
      this.grid = { resolution: g.resolution_m, cells: g.tile_cells };
    }
    const s = m.site || {};
    this.site = {
      lat: num(s.lat_deg),
      lon: num(s.lon_deg),
      alt: num(s.alt_m),
      xAxisFromEast: num(s.x_axis_from_east_rad),
    };
  }

  applySnapshot(m) {
    this.robots = new Map();
    this.alarms = [];
    this._alarmIds = new Set();
    if (Array.isArray(m.robots)) for (const r of m.robots) this._upsertRobot(r);
    if (Array.isArray(m.alarms)) {
      // Snapshot alarms are newest first; keep that order.
      for (const a of m.alarms) {
        const c = cleanAlarm(a);
        if (c && !this._alarmIds.has(c.id)) {
          this._alarmIds.add(c.id);
          this.alarms.push(c);
        }
      }
      this._trimAlarms();
    }
    if (m.trajectories && typeof m.trajectories === 'object') {
      for (const [id, pts] of Object.entries(m.trajectories)) {
        const r = this.robots.get(id) || this._upsertRobot({ id });
        if (r) {
          r.trail.length = 0;
          appendPoints(r, pts);
        }
      }
    }
  }

  // Returns the robot entry, or null when the frame has no usable robot.
  applyRobot(m) {
    const r = this._upsertRobot(m.robot);
    if (r) appendPoints(r, m.trail);
    return r;
  }

  // Gas frames keep the robot's latest values fresh between pose frames (a parked robot sends
  // no `robot` frames) and feed the chart. Chart time is browser receive time: robot clocks may
  // be simulated or unsynchronised underground, and wall-clock time makes a stalled sensor visible
  // as a line that stops short of "now".
  applyGas(m, nowS) {
    const id = str(m.robot);
    const name = str(m.gas);
    if (!id || !name || !isNum(m.value)) return false;
    const unit = str(m.unit);
    const r = this.robots.get(id);
    if (r) r.gas[name] = { value: m.value, unit, stamp: str(m.stamp) };

    let perRobot = this.gas.get(id);
    if (!perRobot) this.gas.set(id, (perRobot = new Map()));
    let s = perRobot.get(name);
    if (!s) perRobot.set(name, (s = { unit, t: [], v: [] }));
    s.unit = unit || s.unit;
    // uPlot needs ascending x; a wall-clock step backwards must not break the series.
    const last = s.t.length ? s.t[s.t.length - 1] : -Infinity;
    s.t.push(nowS < last ? last : nowS);
    s.v.push(m.value);
    const cutoff = nowS - GAS_WINDOW_S - 5;
    let drop = 0;
    while (drop < s.t.length && s.t[drop] < cutoff) drop++;
    if (s.t.length - drop > GAS_SERIES_CAP) drop = s.t.length - GAS_SERIES_CAP;
    if (drop > 0) {
      s.t.splice(0, drop);
      s.v.splice(0, drop);
    }
    return true;
  }

  // Returns the new alarm, or null for a duplicate / malformed one.
  applyAlarm(m) {
    // The doc shows the ALARM object for this frame; accept it flat or wrapped in `alarm`.
    const src = m.alarm && typeof m.alarm === 'object' ? m.alarm : m;
    const a = cleanAlarm(src);
    if (!a || this._alarmIds.has(a.id)) return null;
    this._alarmIds.add(a.id);
    this.alarms.unshift(a);
    this._trimAlarms();
    return a;
  }

  applyStats(m) {
    this.stats = {
      uptime: num(m.uptime_s),
      robotsConnected: num(m.robots_connected),
      accepted: num(m.messages_accepted),
      rejected: num(m.messages_rejected),
      alarmsTotal: num(m.alarms_total),
      liveClients: num(m.live_clients),
      droppedFrames: num(m.dropped_frames),
    };
  }

  sortedRobots() {
    return [...this.robots.values()].sort((a, b) => (a.id < b.id ? -1 : a.id > b.id ? 1 : 0));
  }

  _trimAlarms() {
    while (this.alarms.length > ALARM_CAP) this._alarmIds.delete(this.alarms.pop().id);
  }

  _upsertRobot(src) {
    if (!src || typeof src !== 'object') return null;
    const id = str(src.id);
    if (!id) return null;
    let r = this.robots.get(id);
    if (!r) {
      r = {
        id,
        kind: '',
        connected: false,
        pose: null,
        lastSeen: '',
        lastSeenMs: NaN,
        gas: {},
        gps: null,
        trail: [],
        box: emptyBox(),
        colour: this.colourOf(id),
      };
      this.robots.set(id, r);
    }
    if ('kind' in src) r.kind = str(src.kind);
    if ('connected' in src) r.connected = src.connected === true;
    if ('pose' in src) {
      r.pose = cleanPose(src.pose);
      if (r.pose) growBox(r.box, r.pose.x, r.pose.y);
    }
    if ('last_seen' in src) {
      r.lastSeen = str(src.last_seen);
      r.lastSeenMs = parseTime(r.lastSeen);
    }
    // A robot frame carries the station's latest value per gas, which is at least as new as
    // any earlier gas frame on this ordered socket, so it replaces the map.
    if ('gas' in src) r.gas = cleanGasMap(src.gas);
    if ('gps' in src) r.gps = cleanGps(src.gps);
    return r;
  }
}
