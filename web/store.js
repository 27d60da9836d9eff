// The station state as seen through /live (docs/live-protocol.md). Frames are validated and
// applied here; the views only read. Everything that grows with mission time is bounded.

import { isNum, parseTime } from './format.js';
import { ROBOT_COLOURS } from './theme.js';
import { cleanThresholds } from './gas_levels.js';

export const TRAIL_CAP = 20000;      // trajectory points kept per robot
export const ALARM_CAP = 1000;       // alarms kept for the map markers (the DOM list shows fewer)
export const GAS_WINDOW_S = 300;     // chart history per gas, in robot-clock seconds
export const COMMAND_CAP = 200;      // commands kept (the snapshot brings at most 100)
const GAS_SERIES_CAP = 6000;         // 5 min at 20 Hz; a guard against a chatty sensor
const READING_POINTS_CAP = 4000;    // recent gas readings drawn on the map, all robots
const CLOCK_SAMPLES = 8;             // server_time samples kept for the clock offset (~16 s)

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
      out[name] = { value: r.value, unit: str(r.unit), stamp: str(r.stamp), flags: str(r.sensor_flags) };
    }
  }
  return out;
}

// A robot's gas sensors as the station judges them (robot frames' "sensors").
function cleanSensors(list) {
  if (!Array.isArray(list)) return [];
  const out = [];
  for (const s of list) {
    if (!s || typeof s !== 'object' || !str(s.sensor_id)) continue;
    const cal = s.calibration && typeof s.calibration === 'object' ? s.calibration : null;
    const bump = s.last_bump && typeof s.last_bump === 'object' ? s.last_bump : null;
    const onboard = s.calibrated_on_robot && typeof s.calibrated_on_robot === 'object'
      ? s.calibrated_on_robot : null;
    out.push({
      sensorId: str(s.sensor_id),
      gas: str(s.gas),
      state: str(s.state),
      flags: Array.isArray(s.flags) ? s.flags.map((f) => str(f)).filter(Boolean) : [],
      calibration: cal ? {
        id: num(cal.id), version: num(cal.version), model: str(cal.model), by: str(cal.by),
        at: str(cal.at), fitRms: num(cal.fit_rms), t90S: num(cal.t90_s), unit: str(cal.unit),
        signalUnit: str(cal.signal_unit), referenceGas: str(cal.reference_gas),
      } : null,
      lastBump: bump ? {
        at: str(bump.at), passed: bump.passed === true, applied: num(bump.applied),
        response: num(bump.response), by: str(bump.by),
      } : null,
      calibrationDue: str(s.calibration_due),
      bumpDue: str(s.bump_due),
      bumpBeforeNextMission: s.bump_due_before_next_mission === true,
      // Declared in the robot's hello: the robot calibrates it itself (robot link § 5.1).
      calibratedOnRobot: onboard ? {
        calibratedAt: str(onboard.calibrated_at), bumpTestedAt: str(onboard.bump_tested_at),
        bumpPassed: onboard.bump_passed === true ? true : onboard.bump_passed === false ? false : null,
      } : null,
    });
  }
  return out;
}

function cleanGps(g) {
  if (!g || typeof g !== 'object' || !isNum(g.lat_deg) || !isNum(g.lon_deg)) return null;
  return { lat: g.lat_deg, lon: g.lon_deg, alt: num(g.alt_m), status: str(g.status) };
}

// status: null until the robot's first status message.
function cleanStatus(s) {
  if (!s || typeof s !== 'object') return null;
  return {
    batteryPct: num(s.battery_pct),
    batteryV: num(s.battery_v),
    linkPct: num(s.link_quality_pct),
    mode: str(s.mode),
    faults: Array.isArray(s.faults) ? s.faults.filter((f) => typeof f === 'string' && f !== '') : [],
  };
}

function cleanCommand(c) {
  if (!c || typeof c !== 'object' || !isNum(c.id)) return null; // the station numbers every command
  return {
    id: String(c.id),
    n: c.id, // numeric, for ordering: ids grow with time
    robot: str(c.robot),
    command: str(c.command),
    args: c.args && typeof c.args === 'object' && !Array.isArray(c.args) ? c.args : {},
    state: str(c.state),
    message: str(c.message),
    progress: num(c.progress_pct),
    created: str(c.created),
    updated: str(c.updated),
    updatedMs: parseTime(c.updated),
    issuedBy: str(c.issued_by), // the operator account that sent it ('' from older stations)
  };
}

// A path as the station sends it, [[x_m, y_m], ...], as a flat [x0, y0, x1, y1, ...].
function flatPath(p) {
  const out = [];
  if (!Array.isArray(p)) return out;
  for (const q of p) if (Array.isArray(q) && isNum(q[0]) && isNum(q[1])) out.push(q[0], q[1]);
  return out;
}

// {"type":"mission","mission":MISSION} (docs/live-protocol.md): what the station has a robot doing.
export function cleanMission(m) {
  if (!m || typeof m !== 'object' || typeof m.robot !== 'string' || !m.robot) return null;
  const goal = m.goal && isNum(m.goal.x_m) && isNum(m.goal.y_m) ? { x: m.goal.x_m, y: m.goal.y_m } : null;
  return {
    robot: m.robot,
    mode: str(m.mode),
    state: str(m.state),
    message: str(m.message),
    planner: str(m.planner),
    goal,
    path: flatPath(m.path),
    lengthM: num(m.length_m),
    remainingM: num(m.remaining_m),
    progressPct: num(m.progress_pct),
    etaS: num(m.eta_s),
    commandId: isNum(m.command_id) ? String(m.command_id) : null,
    goalsReached: num(m.goals_reached),
    frontiers: num(m.frontiers),
    replans: num(m.replans),
    startedBy: str(m.started_by),
    updated: str(m.updated),
  };
}

// A mission still under way (the map draws its path).
export function missionActive(m) {
  return !!m && ['planning', 'driving', 'waiting'].includes(m.state);
}

let localAlarmSeq = 0;

export function cleanAlarm(a) {
  if (!a || typeof a !== 'object') return null;
  // Alarm ids come from the station (database ids, from 1); a missing one still gets a unique key
  // so the row shows. Snapshot alarms carry no `stored` flag: one the database refused has id 0.
  const unstored = a.stored === false || a.id === 0;
  const id = a.id !== undefined && a.id !== null && !unstored ? String(a.id) : `local-${++localAlarmSeq}`;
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
    mgrs: str(a.mgrs),
    // False when the station could not place the reading that raised it (robot link § 3.10):
    // shown as "position unknown", never as a place.
    positionKnown: a.position_known !== false && isNum(a.x_m) && isNum(a.y_m),
    received: str(a.received),
    // "station": raised by the station from a reading; "robot": the robot's own warning.
    source: str(a.source, 'station'),
    robotTime: str(a.robot_time),
    // Only an explicit false (alarm frames) or id 0 (snapshot) means the write failed.
    stored: !unstored,
    ...cleanAck(a),
    ...cleanLifecycle(a),
  };
}

// An alarm's life: active until its gas has gone (and, for A2, IDLH and TWA, until an operator
// acknowledged it); its peak so far.
function cleanLifecycle(a) {
  return {
    state: a.state === 'cleared' ? 'cleared' : 'active',
    condition: str(a.condition, 'level'),
    peak: num(a.peak_value),
    peakX: num(a.peak_x_m),
    peakY: num(a.peak_y_m),
    clearedAt: str(a.cleared_at),
  };
}

// Who acknowledged an alarm and when; ackedBy null while nobody has.
function cleanAck(a) {
  const by = typeof a.acked_by === 'string' && a.acked_by !== '' ? a.acked_by : null;
  const at = by ? str(a.acked_at) : '';
  return { ackedBy: by, ackedAt: at, ackedAtMs: parseTime(at) };
}

// Flat [x0, y0, x1, y1, …] arrays: half the memory of [[x, y]] and fast to stroke.
function cleanSlam(s) {
  if (!s || typeof s !== 'object') return null;
  return {
    particles: num(s.particles),
    processedScans: num(s.processed_scans),
    neff: num(s.neff),
    correctionM: num(s.correction_m),
    correctionRad: num(s.correction_rad),
  };
}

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
    this.hello = false; // a hello arrived on this connection
    this.version = null;
    this.grid = null;   // { resolution, cells }
    this.site = null;
    this.thresholds = new Map(); // gas → { gas, unit, oxygen, a1, a2, idlh } (gas_levels.js)
    this.robots = new Map();
    this.alarms = [];   // newest first
    this._alarmIds = new Set();
    this.alarmsKnown = 0; // distinct alarms received since hello (not reduced by ALARM_CAP)
    this.stats = null;
    this.commands = [];  // newest first
    this._commandById = new Map();
    this.missions = new Map(); // robot id → cleanMission
    this.planningVersion = null; // of the station's newest planning map (GET /api/planning/map)
    // robot id → { newest: robot-clock s of its newest reading, series: Map(gas → SERIES) }
    // SERIES: { unit, t: [robot-clock s, ascending], v: [], latest, recvMs: browser ms of the last
    // reading, only ever compared with the browser's own clock }
    this.gas = new Map();
    // Recent readings where they were taken, for the map: { x, y, robot, gas, flags }.
    this.readingPoints = [];
    this._clockSamples = [];
    this.clockOffsetMs = 0; // station clock − browser clock
  }

  // The station's clock now, in epoch ms. `last_seen` and `received` are station times and the
  // operator's laptop need not be synchronised with the station, so ages are computed with this.
  stationNow(browserMs = Date.now()) {
    return browserMs + this.clockOffsetMs;
  }

  // A frame that was queued behind others carries an older server_time, which can only make the
  // offset look too small, so the largest of the last few samples is the best estimate; keeping
  // only a few lets a stepped browser clock recover within seconds.
  _clockSample(serverTime, browserMs) {
    const t = parseTime(serverTime);
    if (!isNum(t)) return;
    this._clockSamples.push(t - browserMs);
    if (this._clockSamples.length > CLOCK_SAMPLES) this._clockSamples.shift();
    this.clockOffsetMs = Math.max(...this._clockSamples);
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
  applyHello(m, browserMs = Date.now()) {
    this.reset();
    this.hello = true;
    this._clockSample(m.server_time, browserMs);
    this.version = str(m.version, null);
    this.thresholds = cleanThresholds(m.thresholds);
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
      // How the site frame is tied to WGS84: "configured" or "gps_fit" (with its fit).
      source: s.source === 'gps_fit' ? 'gps_fit' : 'configured',
      fit: s.fit && typeof s.fit === 'object' ? {
        fixes: num(s.fit.correspondences),
        headingSigmaDeg: num(s.fit.x_axis_sigma_deg),
        originSigmaM: num(s.fit.origin_sigma_m),
      } : null,
    };
  }

  applySnapshot(m) {
    this.robots = new Map();
    this.alarms = [];
    this._alarmIds = new Set();
    this.alarmsKnown = 0;
    this.gas = new Map();
    if (Array.isArray(m.robots)) {
      for (const src of m.robots) {
        const r = this._upsertRobot(src);
        // Seed each chart with the latest reading, so values show before the next gas frame; oldest
        // first, so a sensor that went quiet long ago is not taken for the robot's clock jumping
        // back (the chart window ends at the newest).
        if (!r) continue;
        const seeds = Object.entries(r.gas).sort(
          ([, a], [, b]) => (parseTime(a.stamp) || 0) - (parseTime(b.stamp) || 0));
        for (const [name, g] of seeds) this._addReading(r.id, name, g.value, g.unit, g.stamp, 0);
      }
    }
    if (Array.isArray(m.alarms)) {
      // Snapshot alarms are newest first; keep that order.
      for (const a of m.alarms) {
        const c = cleanAlarm(a);
        if (c && !this._alarmIds.has(c.id)) {
          this._alarmIds.add(c.id);
          this.alarmsKnown++;
          this.alarms.push(c);
        }
      }
      this._trimAlarms();
    }
    this.commands = [];
    this._commandById = new Map();
    if (Array.isArray(m.commands)) for (const c of m.commands) this._putCommand(cleanCommand(c));
    this.missions = new Map();
    if (Array.isArray(m.missions)) {
      for (const src of m.missions) {
        const c = cleanMission(src);
        if (c) this.missions.set(c.robot, c);
      }
    }
    this.planningVersion = isNum(m.planning_version) ? m.planning_version : null;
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
    if (!r) return r;
    // SLAM moved the past (a loop closed): the frame carries the whole trail.
    if (m.trail_reset === true) r.trail.length = 0;
    appendPoints(r, m.trail);
    return r;
  }

  // Gas frames keep the robot's latest values fresh between pose frames and feed the chart.
  // Chart time is the reading's robot `stamp`: the simulator's clock runs ahead of the wall clock
  // (and a robot's clock need not match the station's), so the chart window ends at the robot's
  // newest stamp rather than at "now". Stalled readings are shown by their receive age instead.
  applyGas(m) {
    const id = str(m.robot);
    const name = str(m.gas);
    if (!id || !name || !isNum(m.value)) return false;
    const unit = str(m.unit);
    const stamp = str(m.stamp);
    const r = this.robots.get(id);
    const flags = str(m.sensor_flags);
    if (r) r.gas[name] = { value: m.value, unit, stamp, flags };
    this._addReading(id, name, m.value, unit, stamp, Date.now());
    if (isNum(m.x_m) && isNum(m.y_m)) {
      this.readingPoints.push({ x: m.x_m, y: m.y_m, robot: id, gas: name, flags });
      if (this.readingPoints.length > READING_POINTS_CAP) {
        this.readingPoints.splice(0, this.readingPoints.length - READING_POINTS_CAP);
      }
    }
    return true;
  }

  // recvMs: browser time the reading arrived, for "no reading for N s"; 0 when unknown (snapshot).
  _addReading(id, name, value, unit, stamp, recvMs) {
    const ms = parseTime(stamp);
    let g = this.gas.get(id);
    if (!g) this.gas.set(id, (g = { newest: -Infinity, series: new Map() }));
    let s = g.series.get(name);
    if (!s) g.series.set(name, (s = { unit, t: [], v: [], recvMs: 0 }));
    s.unit = unit || s.unit;
    s.recvMs = recvMs;
    s.latest = value; // shown even when the stamp is unusable
    if (!isNum(ms)) return;
    const t = ms / 1000;
    if (t < g.newest - GAS_WINDOW_S || t > g.newest + 2 * GAS_WINDOW_S) {
      // The robot's clock jumped (a reboot, or a clock set while running): the old history cannot
      // share a time axis with the new one, so start over rather than squash one of them.
      if (g.newest !== -Infinity) for (const other of g.series.values()) other.t.length = other.v.length = 0;
      g.newest = t;
    }
    if (t > g.newest) g.newest = t;
    // Readings of one gas arrive in stamp order; a rare late one is inserted in place, since
    // uPlot needs ascending x.
    let i = s.t.length;
    while (i > 0 && s.t[i - 1] > t) i--;
    if (i === s.t.length) {
      s.t.push(t);
      s.v.push(value);
    } else {
      s.t.splice(i, 0, t);
      s.v.splice(i, 0, value);
    }
    const cutoff = g.newest - GAS_WINDOW_S - 5;
    let drop = 0;
    while (drop < s.t.length && s.t[drop] < cutoff) drop++;
    if (s.t.length - drop > GAS_SERIES_CAP) drop = s.t.length - GAS_SERIES_CAP;
    if (drop > 0) {
      s.t.splice(0, drop);
      s.v.splice(0, drop);
    }
  }

  // Returns the new alarm, or null for a duplicate / malformed one.
  applyAlarm(m) {
    const a = cleanAlarm(m.alarm); // {"type":"alarm","alarm":ALARM}
    if (!a || this._alarmIds.has(a.id)) return null;
    this._alarmIds.add(a.id);
    this.alarmsKnown++;
    this.alarms.unshift(a);
    this._trimAlarms();
    return a;
  }

  // {"type":"alarm_ack","alarm":ALARM}, or the 200 answer to our own POST …/ack ({"alarm":ALARM}):
  // the alarm is updated in place. Returns the store's alarm, or null when it is not held here
  // (malformed, or older than ALARM_CAP).
  applyAlarmAck(m) {
    const src = m && m.alarm;
    if (!src || typeof src !== 'object' || src.id === undefined || src.id === null) return null;
    const a = this.alarms.find((x) => x.id === String(src.id));
    if (!a) return null;
    const ack = cleanAck(src);
    if (!ack.ackedBy) return null; // an acknowledgement frame always names who
    // The acknowledgement may also have cleared it (a latched alarm whose gas had gone).
    Object.assign(a, ack, cleanLifecycle(src));
    return a;
  }

  // {"type":"alarm_update","alarm":ALARM}: a new peak, an escalation (which takes the
  // acknowledgement back: a higher level is a new hazard), an acknowledgement or the clearing.
  // Returns the store's alarm, or null when it is not held here.
  applyAlarmUpdate(m) {
    const src = m && m.alarm;
    if (!src || typeof src !== 'object' || src.id === undefined || src.id === null) return null;
    const a = this.alarms.find((x) => x.id === String(src.id));
    if (!a) return null;
    Object.assign(a, {
      level: str(src.level, a.level).toUpperCase(),
      threshold: num(src.threshold) ?? a.threshold,
      ...cleanAck(src),
      ...cleanLifecycle(src),
    });
    // SLAM corrected where the robot was: the alarm moves with it.
    if (isNum(src.x_m) && isNum(src.y_m)) {
      Object.assign(a, {
        x: src.x_m,
        y: src.y_m,
        z: num(src.z_m) ?? a.z,
        lat: num(src.lat_deg) ?? a.lat,
        lon: num(src.lon_deg) ?? a.lon,
        alt: num(src.alt_m) ?? a.alt,
        mgrs: str(src.mgrs, a.mgrs),
      });
    }
    return a;
  }

  unackedCount() {
    let n = 0;
    for (const a of this.alarms) if (a.stored && !a.ackedBy) n++;
    return n;
  }

  // {"type":"command","command":COMMAND}: a new command or a state change. Frames on the socket
  // are in order, so the frame's version always replaces ours. Returns the entry, or null.
  applyCommand(m) {
    return this._putCommand(cleanCommand(m.command));
  }

  // The 202 answer to our own POST. It races the `command` frames on the socket, which may
  // already carry a later state, so it only adds a command not yet known.
  addPostedCommand(c) {
    const cmd = cleanCommand(c);
    if (!cmd) return null;
    return this._commandById.get(cmd.id) || this._putCommand(cmd);
  }

  _putCommand(cmd) {
    if (!cmd) return null;
    const old = this._commandById.get(cmd.id);
    if (old) {
      Object.assign(old, cmd);
      return old;
    }
    this._commandById.set(cmd.id, cmd);
    // Usually the newest: insert from the front.
    let i = 0;
    while (i < this.commands.length && this.commands[i].n > cmd.n) i++;
    this.commands.splice(i, 0, cmd);
    while (this.commands.length > COMMAND_CAP) this._commandById.delete(this.commands.pop().id);
    return cmd;
  }

  command(id) {
    return this._commandById.get(String(id)) || null;
  }

  // {"type":"mission",...}: the robot's mission replaced. Returns the entry, or null.
  applyMission(m) {
    const c = cleanMission(m.mission);
    if (c) this.missions.set(c.robot, c);
    return c;
  }

  // {"type":"planning","version":N,...}: a new planning map. True if the version is new.
  applyPlanning(m) {
    if (!isNum(m.version) || m.version === this.planningVersion) return false;
    this.planningVersion = m.version;
    return true;
  }

  applyStats(m, browserMs = Date.now()) {
    this._clockSample(m.server_time, browserMs);
    this.stats = {
      status: str(m.status),
      storageErrors: num(m.storage_errors),
      storageFailing: !!(m.storage && m.storage.failing === true),
      storageLastError: m.storage ? str(m.storage.last_error) : null,
      alarmsUnstored: m.storage ? num(m.storage.alarms_unstored) : null,
      uptime: num(m.uptime_s),
      robotsConnected: num(m.robots_connected),
      accepted: num(m.messages_accepted),
      rejected: num(m.messages_rejected),
      alarmsTotal: num(m.alarms_total),
      liveClients: num(m.live_clients),
      droppedFrames: num(m.dropped_frames),
      authFailures: num(m.auth_failures),
      commandsSent: num(m.commands_sent),
      warningsStored: num(m.warnings_stored),
      readingsUnplaced: num(m.gas_readings_unplaced),
    };
  }

  // For the header: the station's count, but never behind the alarms this page has already shown
  // (stats come every 2 s, an alarm frame at once).
  alarmsTotal() {
    const s = this.stats && isNum(this.stats.alarmsTotal) ? this.stats.alarmsTotal : null;
    if (s === null) return this.hello || this.alarmsKnown > 0 ? this.alarmsKnown : null;
    return Math.max(s, this.alarmsKnown);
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
        sensors: [],
        gps: null,
        status: null,
        clockOffsetS: null, // station clock − robot clock
        rttS: null,
        warnings: null,     // robot-side warnings stored
        slam: null,         // its laser SLAM's state, once running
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
    // A robot frame carries the station's latest value per gas and replaces the map, but a gas
    // frame may overtake a queued robot frame (the station sends readings ahead of state to a
    // dashboard that lags), so a value already held with a newer stamp stays.
    if ('gas' in src) {
      const incoming = cleanGasMap(src.gas);
      const stamps = Object.values(incoming).map((g) => parseTime(g.stamp)).filter(isNum);
      const frameNewest = stamps.length ? Math.max(...stamps) : NaN;
      for (const [name, held] of Object.entries(r.gas || {})) {
        const heldMs = parseTime(held.stamp);
        const now = incoming[name];
        // Newer than the frame's value, or (a gas the frame does not have yet) than all of it; a
        // frame without any reading says there is none.
        const newer = now ? heldMs > parseTime(now.stamp) : isNum(frameNewest) && heldMs > frameNewest;
        if (newer) incoming[name] = held;
      }
      r.gas = incoming;
    }
    if ('gps' in src) r.gps = cleanGps(src.gps);
    if ('status' in src) r.status = cleanStatus(src.status);
    if ('clock_offset_s' in src) r.clockOffsetS = num(src.clock_offset_s);
    if ('rtt_s' in src) r.rttS = num(src.rtt_s);
    if ('warnings' in src) r.warnings = num(src.warnings);
    if ('slam' in src) r.slam = cleanSlam(src.slam);
    if ('sensors' in src) r.sensors = cleanSensors(src.sensors);
    return r;
  }
}
