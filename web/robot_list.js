// Robot table. Rows are created once per robot and then only their changed texts are written,
// so a 4 Hz refresh does not rebuild the DOM or lose hover/focus.

import { DASH, fmtAge, fmtGas, fmtMetres, fmtYawDeg, isNum, untrustedFlags } from './format.js';
import { levelOf } from './gas_levels.js';

// What the robot panel says of a flagged sensor, worst first.
const SENSOR_FLAG_LABELS = {
  bump_failed: 'BUMP FAILED',
  calibration_failed: 'CAL FAILED',
  no_calibration: 'NO CAL',
  calibration_overdue: 'CAL DUE',
  bump_overdue: 'BUMP DUE',
  warming_up: 'WARM-UP',
  over_range: 'OVER RANGE',
  zero_drift: 'ZERO DRIFT',
};

const SILENT_S = 10; // a connected robot not heard from for this long gets its age highlighted
const BATTERY_LOW_PCT = 20;
const LINK_WEAK_PCT = 30;
const CLOCK_HINT_S = 1; // show the robot's clock offset beyond this

// Modes the operator must notice at a glance get a filled badge (style.css, .mode[data-mode]).
const MODE_LABELS = {
  idle: 'IDLE',
  manual: 'MANUAL',
  autonomous: 'AUTO',
  returning: 'RETURNING',
  stopped: 'STOPPED',
  emergency_stop: 'E-STOP',
  fault: 'FAULT',
};

function fmtOffset(s) {
  const a = Math.abs(s);
  return a >= 100 ? `${Math.round(a)} s` : `${a.toFixed(1)} s`;
}

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function setText(e, s) {
  if (e.textContent !== s) e.textContent = s;
}

function setAttr(e, name, value) {
  if (value === null) {
    if (e.hasAttribute(name)) e.removeAttribute(name);
  } else if (e.getAttribute(name) !== value) {
    e.setAttribute(name, value);
  }
}

export class RobotList {
  constructor(tbody, emptyEl, { onSelect }) {
    this.tbody = tbody;
    this.emptyEl = emptyEl;
    this.onSelect = onSelect;
    this.rows = new Map(); // id → { tr, cells… }

    // One delegated listener: rows come and go with reconnects.
    const pick = (e) => {
      const tr = e.target.closest('tr[data-robot]');
      if (tr) this.onSelect(tr.dataset.robot);
    };
    tbody.addEventListener('click', pick);
    tbody.addEventListener('keydown', (e) => {
      if (e.key === 'Enter' || e.key === ' ') {
        e.preventDefault();
        pick(e);
      }
    });
  }

  // robots: sorted array of store entries. nowMs: the station's clock (last_seen is a station
  // time). offline: the station is unreachable, so the connected flags are last known values and
  // must not be shown as current. thresholds: Map(gas → …) from hello, for the level tags.
  render(robots, selectedId, { nowMs, offline = false, thresholds = new Map() }) {
    const seen = new Set();
    let prev = null;
    for (const r of robots) {
      seen.add(r.id);
      let row = this.rows.get(r.id);
      if (!row) {
        row = this._createRow(r);
        this.rows.set(r.id, row);
      }
      // Keep DOM order equal to the sorted order without re-appending unchanged rows.
      const want = prev ? prev.nextSibling : this.tbody.firstChild;
      if (want !== row.tr) this.tbody.insertBefore(row.tr, want);
      prev = row.tr;
      this._updateRow(row, r, r.id === selectedId, nowMs, offline, thresholds);
    }
    for (const [id, row] of this.rows) {
      if (!seen.has(id)) {
        row.tr.remove();
        this.rows.delete(id);
      }
    }
    this.emptyEl.hidden = robots.length > 0;
  }

  _createRow(r) {
    const tr = el('tr');
    tr.dataset.robot = r.id;
    tr.tabIndex = 0;

    const tdId = el('td', 'robot-id');
    const swatch = el('span', 'swatch');
    swatch.style.background = r.colour;
    const name = el('span', 'name', r.id);
    const kind = el('div', 'sub');
    tdId.append(swatch, name, kind);

    const tdLink = el('td', 'link');
    const badge = el('span', 'badge');
    const age = el('div', 'sub');
    const radio = el('div', 'sub radio');
    const clock = el('div', 'sub clock-hint');
    clock.hidden = true;
    tdLink.append(badge, age, radio, clock);

    const tdStatus = el('td', 'status');
    const batt = el('div', 'batt');
    const bar = el('span', 'batt-bar');
    const fill = el('i');
    bar.append(fill);
    const pct = el('span', 'batt-pct num');
    batt.append(bar, pct);
    const mode = el('span', 'badge mode');
    const faults = el('div', 'faults');
    faults.hidden = true;
    tdStatus.append(batt, mode, faults);

    const tdPose = el('td', 'pose num');
    const x = el('span');
    const y = el('span');
    const yaw = el('div', 'sub');
    const source = el('span', 'badge source');
    source.hidden = true;
    const tum = el('a', 'tum', 'TUM');
    tum.hidden = true;
    tum.setAttribute('download', '');
    tum.title = 'download the SLAM trajectory (TUM format: t x y z qx qy qz qw)';
    tdPose.append(el('span', 'lbl', 'x '), x, el('span', 'lbl', '  y '), y, yaw, source, tum);

    const tdGas = el('td', 'gas');

    tr.append(tdId, tdLink, tdStatus, tdPose, tdGas);
    return {
      tr, swatch, kind, badge, age, radio, clock, batt, fill, pct, mode, faults, x, y, yaw, source, tum, tdGas,
      gasKey: null, gasCells: new Map(),
    };
  }

  _updateRow(row, r, selected, nowMs, offline, thresholds) {
    const tr = row.tr;
    tr.classList.toggle('selected', selected);
    tr.classList.toggle('lost', !r.connected);
    setAttr(tr, 'aria-selected', selected ? 'true' : 'false');
    setAttr(tr, 'data-connected', r.connected ? 'true' : 'false');
    // Raw numbers for tests and tooling; the cells show rounded values.
    setAttr(tr, 'data-x', r.pose ? String(r.pose.x) : null);
    setAttr(tr, 'data-y', r.pose ? String(r.pose.y) : null);
    setAttr(tr, 'data-yaw', r.pose && isNum(r.pose.yaw) ? String(r.pose.yaw) : null);
    row.swatch.style.background = r.colour;

    setText(row.kind, r.kind || DASH);
    if (offline) {
      setText(row.badge, 'STALE');
      row.badge.className = 'badge unknown';
    } else {
      setText(row.badge, r.connected ? 'LINK' : 'LOST');
      row.badge.className = r.connected ? 'badge ok' : 'badge bad';
    }
    const ageS = isNum(r.lastSeenMs) ? (nowMs - r.lastSeenMs) / 1000 : NaN;
    setText(row.age, fmtAge(ageS));
    row.age.classList.toggle('silent', r.connected && !offline && ageS > SILENT_S);
    setAttr(row.age, 'title', r.lastSeen ? `last seen ${r.lastSeen}` : null);

    this._updateLinkExtras(row, r);
    this._updateStatus(row, r);

    setText(row.x, r.pose ? fmtMetres(r.pose.x) : DASH);
    setText(row.y, r.pose ? fmtMetres(r.pose.y) : DASH);
    setText(row.yaw, r.pose ? `yaw ${fmtYawDeg(r.pose.yaw)}` : 'no odometry');
    // Where the pose comes from: laser SLAM (and how far it corrected the odometry) or odometry.
    const sl = r.slam;
    setText(row.source, sl ? 'SLAM' : r.pose ? 'odometry' : '');
    row.source.className = sl ? 'badge ok source' : 'badge unknown source';
    row.source.hidden = !r.pose;
    setAttr(tr, 'data-pose-source', sl ? 'slam' : r.pose ? 'odometry' : null);
    setAttr(row.source, 'title', sl
      ? `laser SLAM, ${sl.particles} particles, ${sl.processedScans} scans processed, N_eff ${isNum(sl.neff) ? sl.neff.toFixed(1) : '?'}; ` +
        `odometry corrected by ${isNum(sl.correctionM) ? sl.correctionM.toFixed(2) : '?'} m, ${isNum(sl.correctionRad) ? fmtYawDeg(sl.correctionRad) : '?'}`
      : 'dead reckoning (odometry and compass): no SLAM update yet');
    row.tum.hidden = !sl;
    setAttr(row.tum, 'href', sl ? `/api/robots/${encodeURIComponent(r.id)}/trajectory.tum` : null);

    const names = Object.keys(r.gas).sort();
    const key = names.join('\u0000');
    if (key !== row.gasKey) {
      row.gasKey = key;
      row.gasCells.clear();
      row.tdGas.replaceChildren();
      if (names.length === 0) row.tdGas.append(el('span', 'sub', 'no readings'));
      for (const n of names) {
        const line = el('div', 'gas-line');
        const v = el('span', 'num');
        const tag = el('span', 'tag');
        tag.hidden = true;
        const sensor = el('span', 'sensor-tag');
        line.append(el('span', 'gas-name', n), v, tag, sensor);
        line.dataset.gas = n;
        row.tdGas.append(line);
        row.gasCells.set(n, { v, tag, sensor, line });
      }
    }
    for (const n of names) {
      const g = r.gas[n];
      const cell = row.gasCells.get(n);
      setText(cell.v, fmtGas(g.value, g.unit));
      // The level in text next to the value: the alarm list only says when a level was entered.
      const level = levelOf(thresholds.get(n), g.value, g.unit);
      cell.tag.hidden = level === null;
      if (level !== null) {
        setText(cell.tag, level);
        setAttr(cell.tag, 'data-level', level);
      }
      this._updateSensor(cell, (r.sensors || []).find((x) => x.gas === n), g);
    }
  }

  // Whether the gas's sensor can be trusted: its calibration and last bump test, and what is
  // wrong when it cannot (a failed bump, an overdue calibration, warming up, out of range).
  _updateSensor(cell, s, g) {
    const all = s ? s.flags : (g.flags ? g.flags.split('|') : []);
    // calibrated_on_robot is advisory: it says whose calibration made the value.
    const flags = untrustedFlags(all);
    const flagged = flags.length > 0;
    const onRobot = all.includes('calibrated_on_robot');
    cell.line.classList.toggle('flagged', flagged);
    setAttr(cell.line, 'data-sensor-state', flagged ? 'flagged' : s ? 'ok' : null);
    setAttr(cell.line, 'data-flags', flagged ? flags.join(' ') : null);
    let text = '';
    if (flagged) {
      // The worst of them: a failed test before a due date.
      const worst = Object.keys(SENSOR_FLAG_LABELS).find((f) => flags.includes(f)) || flags[0];
      text = SENSOR_FLAG_LABELS[worst] || worst;
    }
    else if (s && s.calibration) text = `cal v${s.calibration.version}`;
    else if (onRobot) text = 'cal on robot';
    setText(cell.sensor, text);
    cell.sensor.className = flagged ? 'sensor-tag flagged' : 'sensor-tag ok';
    const lines = [];
    if (s && s.sensorId) lines.push(`sensor ${s.sensorId}`);
    if (s && s.calibration) {
      const c = s.calibration;
      lines.push(`calibration v${c.version} (${c.model}) by ${c.by || '?'} on ${(c.at || '').slice(0, 10)}` +
        (isNum(c.fitRms) ? `, fit RMS ${c.fitRms} ${c.unit}` : '') + (isNum(c.t90S) && c.t90S > 0 ? `, t90 ${c.t90S} s` : ''));
    } else if (s && s.calibratedOnRobot) {
      const o = s.calibratedOnRobot;
      lines.push(`calibrated on the robot (its hello says so)${o.calibratedAt ? `, last ${o.calibratedAt.slice(0, 10)}` : ', date not given'}`);
    } else if (s) {
      lines.push('no station calibration');
    }
    if (s && s.calibrationDue) lines.push(`calibration due ${s.calibrationDue.slice(0, 10)}`);
    if (s && s.lastBump) {
      const b = s.lastBump;
      lines.push(`last bump test ${b.passed ? 'passed' : 'FAILED'} ${b.at.replace('T', ' ').slice(0, 16)}` +
        (isNum(b.response) && isNum(b.applied) ? ` (read ${b.response} of ${b.applied})` : ''));
    } else if (s && s.calibratedOnRobot && s.calibratedOnRobot.bumpTestedAt) {
      const o = s.calibratedOnRobot;
      lines.push(`last bump test on the robot ${o.bumpPassed === false ? 'FAILED' : 'passed'} ${o.bumpTestedAt.replace('T', ' ').slice(0, 16)}`);
    } else if (s) {
      lines.push('never bump tested');
    }
    if (s && s.bumpBeforeNextMission) lines.push('bump test due before the next mission');
    if (flagged) lines.push(`readings flagged: ${flags.join(', ')}`);
    setAttr(cell.sensor, 'title', lines.length ? lines.join('\n') : null);
    setAttr(cell.line, 'title', lines.length ? lines.join('\n') : null);
  }

  // Radio quality as the robot sees it, and its clock when it disagrees with the station's.
  _updateLinkExtras(row, r) {
    const st = r.status;
    const q = st ? st.linkPct : null;
    setText(row.radio, isNum(q) ? `radio ${Math.round(q)} %` : '');
    row.radio.classList.toggle('silent', isNum(q) && q < LINK_WEAK_PCT);
    setAttr(row.radio, 'title', isNum(q) ? 'link quality reported by the robot' : null);

    const off = r.clockOffsetS;
    const show = isNum(off) && Math.abs(off) > CLOCK_HINT_S;
    row.clock.hidden = !show;
    setAttr(row.tr, 'data-clock-offset', isNum(off) ? String(off) : null);
    if (show) {
      setText(row.clock, `clock off by ${fmtOffset(off)}`);
      setAttr(row.clock, 'title', `The robot's clock is ${fmtOffset(off)} ${off > 0 ? 'behind' : 'ahead of'} `
        + `the station's${isNum(r.rttS) ? ` (round trip ${Math.round(r.rttS * 1000)} ms)` : ''}. `
        + 'Alarm times are corrected to the station clock.');
    }
  }

  _updateStatus(row, r) {
    const st = r.status;
    setAttr(row.tr, 'data-battery', st && isNum(st.batteryPct) ? String(st.batteryPct) : null);
    setAttr(row.tr, 'data-mode', st && st.mode ? st.mode : null);
    if (!st) {
      row.batt.hidden = true;
      setText(row.mode, 'NO STATUS');
      row.mode.className = 'badge mode';
      setAttr(row.mode, 'data-mode', null);
      setAttr(row.mode, 'title', 'no status message from this robot yet');
      row.faults.hidden = true;
      return;
    }
    const b = st.batteryPct;
    row.batt.hidden = !isNum(b);
    if (isNum(b)) {
      const low = b < BATTERY_LOW_PCT;
      row.batt.classList.toggle('low', low);
      const w = `${Math.max(0, Math.min(100, b))}%`;
      if (row.fill.style.width !== w) row.fill.style.width = w;
      setText(row.pct, `${Math.round(b)} %`);
      setAttr(row.batt, 'title', `battery ${b.toFixed(1)} %${isNum(st.batteryV) ? `, ${st.batteryV.toFixed(1)} V` : ''}`
        + (low ? ' (low)' : ''));
    }
    setText(row.mode, MODE_LABELS[st.mode] || (st.mode ? st.mode.toUpperCase() : '?'));
    row.mode.className = 'badge mode';
    setAttr(row.mode, 'data-mode', st.mode || null);
    setAttr(row.mode, 'title', st.mode ? `mode: ${st.mode.replace('_', ' ')}` : null);
    row.faults.hidden = st.faults.length === 0;
    const ft = st.faults.join(', ');
    setText(row.faults, ft);
    setAttr(row.faults, 'title', st.faults.length ? `active faults: ${ft}` : null);
  }
}
