// Canary dashboard entry point: wires the /live feed to the state store and the views.
// It starts with the operator's session (GET /api/session; without one, the login page): the
// role decides what is offered (viewers: no commands, no acknowledging; admins: the Admin tab).
// The map repaints on requestAnimationFrame when dirty; the DOM (header, lists, chart) is
// refreshed at most 4 Hz, because a 10 Hz-per-robot feed would otherwise thrash layout.

import { LiveConnection, liveUrl } from './connection.js';
import { Store } from './store.js';
import { TileLayer } from './tile_layer.js';
import { MapView } from './map_view.js';
import { GasLayer } from './gas_layer.js';
import { RobotList } from './robot_list.js';
import { AlarmList } from './alarm_list.js';
import { AlarmHistory } from './alarm_history.js';
import { GasChart } from './gas_chart.js';
import { CommandPanel } from './command_panel.js';
import { PlanningLayer } from './planning_layer.js';
import { CommandList } from './command_list.js';
import { fmtCount, fmtUptime } from './format.js';
import { api, apiPost, describeFailure, goToLogin, hasRole, isLeaving, loadSession, onLeave, session } from './api.js';
import { AdminPanel } from './admin_panel.js';
import { View3d } from './view_3d.js';
import { SensorsView } from './sensors_view.js';

const DOM_INTERVAL_MS = 250;
const ALARM_ROWS = 200;
const COMMAND_ROWS = 20;

const $ = (id) => document.getElementById(id);

const store = new Store();
const tiles = new TileLayer();
const counters = { frames: 0, ignored: 0, bad: 0 };
const dirty = { robots: true, alarms: true, stats: true, chart: true, commands: true };

let selected = null;        // robot whose gas is charted and whose marker is ringed
let userSelected = false;   // until the operator picks one, follow the first robot
let highlightAlarm = null;
let hadData = false;        // once true, a lost connection shows "last known data"
let status = { state: 'connecting', retryAt: 0, stale: false, silentMs: 0 };

const mapCanvas = $('map');
// Created before the map, which draws it; redraws go through `map`, set just below.
let map = null;
const gasLayer = new GasLayer({
  select: $('gas-layer'),
  fieldSelect: $('gas-field'),
  legend: $('gas-legend'),
  onChange: () => map && map.markDirty(),
});
const planningLayer = new PlanningLayer({
  select: $('plan-layer'),
  onChange: () => map && map.markDirty(),
});
map = new MapView(mapCanvas, {
  tiles,
  store,
  gasLayer,
  planningLayer,
  cursorEl: $('cursor-pos'),
  onSelectRobot: (id) => selectRobot(id),
  onViewModeChange: (autoFit) => $('map-fit').setAttribute('aria-pressed', String(autoFit)),
  // While "Go to…" is armed, a click on the map is the target, not a selection.
  onClick: (x, y) => {
    if (!commandPanel.armed) return false;
    commandPanel.sendGoTo(x, y);
    return true;
  },
});
const alarmIndex = (id) => store.alarms.find((x) => x.id === id) || null;
// O2 deficiency is the one alarm raised below its limit.
function isBelowLimit(a) {
  const th = store.thresholds.get(a.gas);
  if (th) return th.oxygen && a.level === 'A1';
  return a.value !== null && a.threshold !== null && a.value < a.threshold;
}
const robotList = new RobotList($('robot-list'), $('robot-empty'), { onSelect: (id) => selectRobot(id) });
const alarmList = new AlarmList($('alarm-list'), $('alarm-empty'), {
  max: ALARM_ROWS,
  onSelect: (id) => toggleAlarm(id),
  isBelow: isBelowLimit,
  canAck: () => hasRole('operator'),
  lookup: alarmIndex,
  onAck: (a) => acknowledgeAlarm(a),
});
// The filtered history: rows from GET /api/alarms, not the live feed.
const historyRows = new Map();
const historyList = new AlarmList($('history-list'), $('history-empty'), {
  max: 200,
  onSelect: (id) => toggleAlarm(id),
  isBelow: isBelowLimit,
  canAck: () => hasRole('operator'),
  lookup: (id) => historyRows.get(id) || alarmIndex(id),
  onAck: async (a) => {
    const r = await acknowledgeAlarm(a);
    history.refresh();
    return r;
  },
});
const history = new AlarmHistory({
  details: $('history'),
  form: $('history-filter'),
  list: {
    reset: (rows) => {
      historyRows.clear();
      for (const a of rows) historyRows.set(a.id, a);
      historyList.reset(rows);
    },
    flush: () => historyList.flush(),
  },
  countEl: $('history-count'),
  exportLinks: ['export-csv', 'export-geojson', 'export-kml', 'export-cap'].map($),
  exportWhat: $('export-what'),
  gases: () => [...new Set([...store.thresholds.keys(), ...store.alarms.map((a) => a.gas)])].sort(),
});
const chart = new GasChart($('gas-chart'), $('gas-empty'));
const commandPanel = new CommandPanel($('command-panel'), {
  onArmChange: (armed, robotId) => {
    mapCanvas.classList.toggle('armed', armed);
    const banner = $('map-armed');
    banner.hidden = !armed;
    if (armed) setText(banner, `Go to: click the target for ${robotId} — Esc cancels`);
    dirty.commands = true;
    scheduleDom();
  },
  // A plan waiting for the operator's yes: drawn on the map.
  onPreview: (plan) => map.setPreview(plan),
  // Our own 202 answer: the list shows the command even if its frame is still on the way.
  onPosted: (c) => {
    if (store.addPostedCommand(c)) {
      dirty.commands = true;
      map.markDirty();
      scheduleDom();
    }
  },
});
const commandList = new CommandList($('command-list'), $('command-empty'), { max: COMMAND_ROWS });

// ---- frames ------------------------------------------------------------------------------

function onFrame(m) {
  counters.frames++;
  hadData = true;
  switch (m.type) {
    case 'hello':
      store.applyHello(m);
      commandPanel.disarm();
      tiles.reset(store.grid && store.grid.resolution, store.grid && store.grid.cells);
      alarmList.reset([]);
      highlightAlarm = null;
      map.setHighlightAlarm(null);
      $('conn-status').title = store.version ? `station protocol ${store.version}` : '';
      if (store.version && !store.version.startsWith('0.')) {
        console.warn(`live: station speaks protocol ${store.version}, this dashboard knows 0.x`);
      }
      if (!store.grid) console.warn('live: hello without a usable grid; tiles will be ignored');
      commandPanel.setAvoidOptions([...store.thresholds.values()]);
      tilesChanged();
      markAllDirty();
      break;
    case 'mission':
      if (!store.applyMission(m)) {
        counters.ignored++;
        return;
      }
      dirty.commands = true;
      map.markDirty(); // its path
      break;
    case 'planning':
      if (store.applyPlanning(m)) planningLayer.setVersion(store.planningVersion);
      break;
    case 'snapshot':
      store.applySnapshot(m);
      planningLayer.setVersion(store.planningVersion);
      alarmList.reset(store.alarms);
      ensureSelection();
      markAllDirty();
      break;
    case 'tiles': {
      if (!Array.isArray(m.tiles)) {
        counters.ignored++;
        return;
      }
      let changed = false;
      for (const t of m.tiles) if (tiles.apply(t)) changed = true;
      if (changed) tilesChanged();
      return; // no DOM list depends on tiles
    }
    case 'robot':
      if (!store.applyRobot(m)) {
        counters.ignored++;
        return;
      }
      ensureSelection();
      dirty.robots = true;
      map.markDirty();
      break;
    case 'gas':
      if (!store.applyGas(m)) {
        counters.ignored++;
        return;
      }
      dirty.robots = true;
      if (!userSelected && m.robot !== selected) ensureSelection();
      if (m.robot === selected) dirty.chart = true;
      map.markDirty(); // the reading's dot
      break;
    case 'alarm': {
      const a = store.applyAlarm(m);
      if (!a) {
        counters.ignored++;
        return;
      }
      alarmList.push(a);
      dirty.alarms = true;
      dirty.stats = true; // "alarms total" must not wait for the next stats frame
      map.markDirty();
      break;
    }
    case 'alarm_update': {
      const a = store.applyAlarmUpdate(m);
      if (!a) {
        counters.ignored++;
        return;
      }
      alarmList.update(a);
      dirty.alarms = true;
      map.markDirty();
      break;
    }
    case 'alarm_ack': {
      const a = store.applyAlarmAck(m);
      if (!a) {
        counters.ignored++;
        return;
      }
      alarmList.update(a);
      dirty.alarms = true; // the unacknowledged count
      map.markDirty();
      break;
    }
    case 'command':
      if (!store.applyCommand(m)) {
        counters.ignored++;
        return;
      }
      dirty.commands = true;
      map.markDirty(); // go-to targets
      break;
    case 'stats':
      store.applyStats(m);
      dirty.stats = true;
      break;
    default:
      // Newer stations may add frame types; ignoring them keeps this dashboard usable.
      counters.ignored++;
      return;
  }
  scheduleDom();
}

function tilesChanged() {
  mapCanvas.dataset.tiles = String(tiles.count);
  mapCanvas.dataset.tileUpdates = String(tiles.updates);
  map.markDirty();
}

function markAllDirty() {
  dirty.robots = dirty.alarms = dirty.stats = dirty.chart = dirty.commands = true;
  map.markDirty();
}

// ---- selection ---------------------------------------------------------------------------

// Until the operator picks a robot, chart the most useful one: connected and reporting gas.
function ensureSelection() {
  if (userSelected && selected) return; // keep the operator's choice, even across a reconnect
  const robots = store.sortedRobots();
  const best = robots.find((r) => r.connected && Object.keys(r.gas).length > 0)
    || robots.find((r) => r.connected) || robots[0];
  setSelected(best ? best.id : null);
}

function selectRobot(id) {
  userSelected = true;
  setSelected(id);
  scheduleDom();
}

function setSelected(id) {
  if (id === selected) return;
  selected = id;
  commandPanel.disarm(); // the armed target was meant for the previous robot
  map.setSelectedRobot(id);
  dirty.robots = dirty.chart = dirty.commands = true;
}

function toggleAlarm(id) {
  highlightAlarm = highlightAlarm === id ? null : id;
  const a = highlightAlarm ? store.alarms.find((x) => x.id === highlightAlarm) : null;
  if (a) map.centreOn(a.x, a.y);
  map.setHighlightAlarm(highlightAlarm);
  alarmList.setHighlight(highlightAlarm);
}

// ---- DOM refresh (≤ 4 Hz) ----------------------------------------------------------------

let flushTimer = 0;
let lastFlush = -Infinity;

function scheduleDom() {
  if (flushTimer) return;
  const wait = Math.max(0, lastFlush + DOM_INTERVAL_MS - performance.now());
  flushTimer = setTimeout(flushDom, wait);
}

function flushDom() {
  flushTimer = 0;
  lastFlush = performance.now();
  const now = Date.now();
  const offline = document.body.classList.contains('offline');
  try {
    if (dirty.stats) {
      dirty.stats = false;
      renderStats();
    }
    const panelDirty = dirty.robots || dirty.commands;
    if (dirty.robots) {
      dirty.robots = false;
      robotList.render(store.sortedRobots(), selected,
        { nowMs: store.stationNow(now), offline, thresholds: store.thresholds });
    }
    if (panelDirty) {
      // The panel follows the selected robot's link state and its last command's state.
      commandPanel.render(selected ? store.robots.get(selected) || null : null, (id) => store.command(id));
      commandPanel.renderMission(selected ? store.missions.get(selected) || null : null);
    }
    if (dirty.commands) {
      dirty.commands = false;
      commandList.render(store.commands);
    }
    if (dirty.alarms) {
      dirty.alarms = false;
      alarmList.flush();
      if (highlightAlarm) alarmList.setHighlight(highlightAlarm);
      const n = store.alarms.length;
      const rows = Math.min(n, ALARM_ROWS);
      $('alarm-count').textContent = n === 0 ? '' : rows < n ? `(newest ${rows} of ${n})` : `(${n})`;
      const open = store.unackedCount();
      const unacked = $('alarm-unacked');
      unacked.hidden = open === 0;
      setText(unacked, `${open} not acknowledged`);
    }
    if (dirty.chart) {
      dirty.chart = false;
      const r = selected ? store.robots.get(selected) : null;
      setText($('chart-robot'), !selected ? 'no robot selected'
        : r && !r.connected ? `${selected} (link lost)` : selected);
      chart.show(selected, selected ? store.gas.get(selected) : undefined, store.thresholds, now);
    }
  } catch (err) {
    console.error('dashboard refresh failed', err);
  }
}

function renderStats() {
  const s = store.stats;
  setText($('stat-uptime'), s ? fmtUptime(s.uptime) : '—');
  setText($('stat-robots'), s ? fmtCount(s.robotsConnected) : '—');
  setText($('stat-rejected'), s ? fmtCount(s.rejected) : '—');
  $('stat-rejected').title = s && s.authFailures !== null
    ? `robot messages refused; ${fmtCount(s.authFailures)} failed robot logins` : '';
  setText($('stat-alarms'), fmtCount(store.alarmsTotal()));
  // Readings of unknown position: shown only once there are some.
  const unplaced = s ? s.readingsUnplaced : null;
  $('stat-unplaced-box').hidden = !(unplaced > 0);
  setText($('stat-unplaced'), unplaced > 0 ? fmtCount(unplaced) : '—');
  // A storage error means alarms may be missing from the history: the crew must know.
  const health = $('station-health');
  const degraded = !!(s && s.status && s.status !== 'ok');
  health.hidden = !degraded;
  health.classList.toggle('failing', !!(s && s.storageFailing));
  if (degraded) {
    const n = s.storageErrors;
    const held = s.alarmsUnstored;
    let text;
    if (s.storageFailing) {
      // Now, not in the past: say what fails and what is held.
      text = `DATABASE FAILING: ${s.storageLastError || 'unknown error'}`;
      if (held) text += ` — ${fmtCount(held)} alarm${held === 1 ? '' : 's'} not yet stored`;
    } else {
      text = `Station ${s.status}${n ? ` — ${fmtCount(n)} storage error${n === 1 ? '' : 's'}` : ''}`;
      if (s.storageLastError) text += ` (last: ${s.storageLastError})`;
    }
    setText(health, text);
    health.title = s.storageFailing
      ? 'The station cannot write its database (disk full, read-only, failing disk). Alarms are '
        + 'still shown here and retried; robots keep them in their outboxes until they are stored. '
        + 'Free space or fix the disk; nothing else is needed.'
      : 'The station reported a problem (GET /api/health). Alarms from the time of the storage '
        + 'errors may be missing from the history; they were shown here.';
  }
}

function setText(e, t) {
  if (e.textContent !== t) e.textContent = t;
}

// Ages ("3 s ago") and the chart's time window move even when no frame arrives.
setInterval(() => {
  dirty.robots = dirty.chart = true;
  scheduleDom();
}, 1000);

// ---- connection status -------------------------------------------------------------------

function renderStatus(st) {
  // A feed that will not come back may mean the login session is gone (the station refuses the
  // upgrade with 401, which the browser does not show us): ask, and a 401 leads to the login page.
  if (st.state === 'disconnected' && status.state !== 'disconnected') checkSession();
  status = st;
  const pill = $('conn-status');
  pill.dataset.state = st.state;
  pill.dataset.stale = st.stale ? 'true' : 'false';
  let text;
  if (st.state === 'live') {
    text = st.stale ? `Live — no data for ${Math.floor(st.silentMs / 1000)} s` : 'Live';
  } else if (st.state === 'connecting') {
    text = 'Connecting…';
  } else if (st.state === 'ended') {
    text = 'Session ended';
  } else {
    const s = Math.max(0, Math.ceil((st.retryAt - Date.now()) / 1000));
    text = `Disconnected — reconnecting in ${s} s`;
  }
  setText(pill, text);
  const offline = hadData && (st.state !== 'live' || st.stale);
  if (offline !== document.body.classList.contains('offline')) {
    document.body.classList.toggle('offline', offline);
    dirty.robots = true;
    scheduleDom();
  }
  const banner = $('map-offline');
  banner.hidden = !offline;
  if (offline) {
    setText(banner, st.state === 'live'
      ? `No data from station for ${Math.floor(st.silentMs / 1000)} s — showing last known state`
      : 'Connection lost — showing last known state');
  }
}

const conn = new LiveConnection(liveUrl(), {
  onFrame,
  onStatus: renderStatus,
  // The station closed the feed (1008): logged out, expired, disabled or role changed.
  onSessionEnded: () => goToLogin(loggingOut ? 'logout' : 'ended'),
  onBadFrame: (reason) => {
    counters.bad++;
    if (counters.bad <= 10) console.warn(`live: ignored frame (${reason})`);
  },
});

onLeave(() => conn.stop());

// ---- session -----------------------------------------------------------------------------

let loggingOut = false; // our own logout closes the feed too: that is not news
let sessionCheck = null;
function checkSession() {
  if (sessionCheck || isLeaving()) return;
  sessionCheck = api('/api/session').finally(() => {
    sessionCheck = null;
  });
}

async function acknowledgeAlarm(a) {
  const r = await apiPost(`/api/alarms/${encodeURIComponent(a.id)}/ack`, {});
  if (r.ok && r.body && r.body.alarm) {
    const got = store.applyAlarmAck(r.body);
    if (got) {
      dirty.alarms = true;
      scheduleDom();
    }
    return { ok: true };
  }
  if (r.status === 409) return { ok: false, text: 'Already acknowledged' };
  if (r.status === 404) return { ok: false, text: 'The station does not know this alarm' };
  return { ok: false, text: describeFailure(r, 'Not acknowledged') };
}

function renderSession() {
  setText($('user-name'), session.user || '?');
  const role = $('user-role');
  setText(role, session.role || '?');
  role.dataset.role = session.role || '';
  $('user-box').title = Number.isFinite(session.expiresMs)
    ? `logged in as ${session.user} (${session.role}) until ${new Date(session.expiresMs).toLocaleString()}` : '';
  $('user-box').hidden = false;
  $('password-user').value = session.user || '';
  commandPanel.setAllowed(hasRole('operator'),
    `View only: sending commands needs the operator role (you are ${session.role}).`);
  $('view-tabs').hidden = false;
  $('tab-admin').hidden = !hasRole('admin');
  document.body.dataset.role = session.role || '';
}

$('logout').addEventListener('click', async () => {
  const b = $('logout');
  b.disabled = true;
  setText(b, 'Logging out…');
  loggingOut = true;
  const r = await apiPost('/api/logout', {}, { reason: 'logout' });
  if (r.ok || r.status === 401) {
    goToLogin('logout');
    return;
  }
  // Still logged in on the station: on a shared tablet the next person must not inherit it.
  loggingOut = false;
  b.disabled = false;
  setText(b, 'Log out');
  const err = $('logout-error');
  err.textContent = `${describeFailure(r, 'Not logged out')}. Try again.`;
  err.hidden = false;
});

// ---- own password ------------------------------------------------------------------------

const pwForm = $('password-form');
function showPasswordForm(open) {
  pwForm.hidden = !open;
  $('password-open').setAttribute('aria-expanded', String(open));
  const msg = $('pw-msg');
  msg.hidden = true;
  pwForm.reset();
  $('password-user').value = session.user || '';
  if (open) $('pw-current').focus();
}
$('password-open').addEventListener('click', () => showPasswordForm(pwForm.hidden));
$('password-cancel').addEventListener('click', () => showPasswordForm(false));
pwForm.addEventListener('submit', async (e) => {
  e.preventDefault();
  const msg = $('pw-msg');
  const say = (text, kind) => {
    msg.textContent = text;
    msg.dataset.kind = kind;
    msg.hidden = false;
  };
  const f = pwForm.elements;
  if (f.new.value.length < 10) return say('The new password needs at least 10 characters', 'error');
  if (f.new.value !== f.confirm.value) return say('The two new passwords differ', 'error');
  const submit = pwForm.querySelector('button[type="submit"]');
  submit.disabled = true;
  say('Changing…', '');
  const r = await apiPost('/api/session/password', { current: f.current.value, new: f.new.value }, { timeoutMs: 15000 });
  submit.disabled = false;
  if (r.ok) {
    pwForm.reset();
    $('password-user').value = session.user || '';
    return say('Password changed. Your other sessions have ended.', 'ok');
  }
  if (r.error === 'invalid') {
    f.current.value = '';
    f.current.focus();
    return say('The current password is wrong', 'error');
  }
  return say(describeFailure(r, 'Password not changed'), 'error');
});

// ---- views: Live and (for admins) Admin --------------------------------------------------

let admin = null;
let view3d = null;
let sensorsView = null;
function showView() {
  const wantAdmin = hasRole('admin') && window.location.hash === '#admin';
  const want3d = window.location.hash === '#3d';
  const wantSensors = window.location.hash === '#sensors';
  $('admin').hidden = !wantAdmin;
  $('view3d').hidden = !want3d;
  $('sensors').hidden = !wantSensors;
  $('live-view').hidden = want3d || wantSensors;
  $('tab-live').setAttribute('aria-selected', String(!wantAdmin && !want3d && !wantSensors));
  $('tab-3d').setAttribute('aria-selected', String(want3d));
  $('tab-sensors').setAttribute('aria-selected', String(wantSensors));
  $('tab-admin').setAttribute('aria-selected', String(wantAdmin));
  document.body.dataset.view = wantAdmin ? 'admin' : want3d ? '3d' : wantSensors ? 'sensors' : 'live';
  if (wantSensors) {
    if (!sensorsView) sensorsView = new SensorsView($('sensors'), store, hasRole('operator'));
    sensorsView.show();
  } else if (sensorsView) {
    sensorsView.hide();
  }
  if (want3d) {
    if (!view3d) view3d = new View3d($('view3d'), store);
    view3d.show();
  } else if (view3d) {
    view3d.hide();
  }
  if (want3d || wantSensors) {
    commandPanel.disarm();
  } else if (wantAdmin) {
    commandPanel.disarm();
    if (!admin) admin = new AdminPanel($('admin'));
    admin.show();
  } else {
    map.markDirty();
  }
}
$('tab-live').addEventListener('click', () => {
  if (window.location.hash) window.history.replaceState(null, '', window.location.pathname + window.location.search);
  showView();
});
$('tab-3d').addEventListener('click', () => {
  if (window.location.hash !== '#3d') window.location.hash = '#3d';
  else showView();
});
$('tab-sensors').addEventListener('click', () => {
  if (window.location.hash !== '#sensors') window.location.hash = '#sensors';
  else showView();
});
$('tab-admin').addEventListener('click', () => {
  if (window.location.hash !== '#admin') window.location.hash = '#admin';
  else showView();
});
window.addEventListener('hashchange', showView);

// ---- controls ----------------------------------------------------------------------------

$('map-fit').addEventListener('click', () => map.fit());
$('map-zoom-in').addEventListener('click', () => map.zoomBy(1.5));
$('map-zoom-out').addEventListener('click', () => map.zoomBy(1 / 1.5));
document.addEventListener('keydown', (e) => {
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  if (e.key === 'Escape' && !pwForm.hidden) {
    e.preventDefault();
    showPasswordForm(false);
    $('password-open').focus();
    return;
  }
  const t = e.target;
  if (t && (t.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(t.tagName))) return;
  if (document.body.dataset.view !== 'live') return; // the map is not on show
  if (e.key === 'Escape' && commandPanel.armed) {
    e.preventDefault();
    commandPanel.disarm();
    return;
  }
  if (e.key === 'f' || e.key === 'F') map.fit();
  else if (e.key === '+' || e.key === '=') map.zoomBy(1.5);
  else if (e.key === '-' || e.key === '_') map.zoomBy(1 / 1.5);
});

// ---- debugging view ----------------------------------------------------------------------

// Read-only: getters return copies, so poking at it from the console cannot corrupt the UI.
const canaryState = Object.freeze({
  get user() {
    return session.user;
  },
  get role() {
    return session.role;
  },
  get connection() {
    return status.state;
  },
  get stale() {
    return status.stale;
  },
  get version() {
    return store.version;
  },
  get grid() {
    return store.grid ? { ...store.grid } : null;
  },
  get robots() {
    return store.sortedRobots().map((r) => ({
      id: r.id,
      kind: r.kind,
      connected: r.connected,
      pose: r.pose ? { x_m: r.pose.x, y_m: r.pose.y, z_m: r.pose.z, yaw_rad: r.pose.yaw } : null,
      last_seen: r.lastSeen,
      gas: JSON.parse(JSON.stringify(r.gas)),
      gps: r.gps ? { ...r.gps } : null,
      status: r.status ? { ...r.status, faults: [...r.status.faults] } : null,
      clockOffsetS: r.clockOffsetS,
      rttS: r.rttS,
      trailPoints: r.trail.length / 2,
    }));
  },
  get alarmCount() {
    return store.alarms.length;
  },
  get alarms() {
    return store.alarms.map((a) => ({ ...a }));
  },
  get commands() {
    return store.commands.map((c) => ({ ...c, args: JSON.parse(JSON.stringify(c.args)) }));
  },
  get goToArmed() {
    return commandPanel.armed;
  },
  get missions() {
    return [...store.missions.values()].map((m) => ({ ...m, path: [...m.path], goal: m.goal && { ...m.goal } }));
  },
  get preview() {
    return map.preview ? JSON.parse(JSON.stringify(map.preview)) : null;
  },
  get planningLayer() {
    return { mode: planningLayer.mode, version: planningLayer.data ? planningLayer.data.version : null,
      objects: planningLayer.objectCount, wanted: planningLayer.wanted };
  },
  get alarmsTotal() {
    return store.alarmsTotal();
  },
  get clockOffsetMs() {
    return store.clockOffsetMs;
  },
  get thresholds() {
    return [...store.thresholds.values()].map((t) => ({ ...t }));
  },
  get tileCount() {
    return tiles.count;
  },
  get tileUpdates() {
    return tiles.updates;
  },
  get tilesRejected() {
    return tiles.rejected;
  },
  get stats() {
    return store.stats ? { ...store.stats } : null;
  },
  get selectedRobot() {
    return selected;
  },
  get autoFit() {
    return map.autoFit;
  },
  get view() {
    return { ...map.view };
  },
  get frames() {
    return { ...counters };
  },
});
Object.defineProperty(window, 'canaryState', { value: canaryState, enumerable: true });

renderStats();

// The session first: without one the station would refuse the feed anyway.
async function boot() {
  for (let attempt = 0; ; attempt++) {
    const r = await loadSession();
    if (r.ok && session.user) break;
    if (r.status === 401 || isLeaving()) return; // on the way to the login page
    // Station unreachable or failing: say so and try again (the feed would fail the same way).
    const wait = Math.min(10000, 1000 * 2 ** Math.min(attempt, 4));
    renderStatus({ state: 'disconnected', retryAt: Date.now() + wait, stale: false, silentMs: 0 });
    await new Promise((res) => setTimeout(res, wait));
  }
  renderSession();
  showView();
  conn.start();
}
boot();
