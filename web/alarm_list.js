// Alarm table, newest first. New alarms are queued and inserted in one batch per refresh; the
// DOM never holds more than `max` rows however long the mission runs.

import { DASH, fmtClock, fmtGas, fmtLatLon, fmtLimit, fmtMetres } from './format.js';
import { LEVELS } from './theme.js';

function td(cls, text) {
  const e = document.createElement('td');
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

export class AlarmList {
  // isBelow(alarm): true when the alarm is for a value under its limit (O2 deficiency).
  constructor(tbody, emptyEl, { onSelect, isBelow, max = 200 }) {
    this.tbody = tbody;
    this.isBelow = isBelow || (() => false);
    this.emptyEl = emptyEl;
    this.max = max;
    this.onSelect = onSelect;
    this._pending = [];   // newest last
    this._resetTo = null; // full list (newest first) to rebuild from, after a snapshot

    tbody.addEventListener('click', (e) => {
      const tr = e.target.closest('tr[data-alarm-id]');
      if (tr) this.onSelect(tr.dataset.alarmId);
    });
  }

  // Replace everything (snapshot / reconnect). Applied on the next flush.
  reset(alarmsNewestFirst) {
    this._resetTo = alarmsNewestFirst.slice(0, this.max);
    this._pending = [];
  }

  push(alarm) {
    this._pending.push(alarm);
    // A burst larger than the table only needs its newest rows.
    if (this._pending.length > this.max) this._pending.splice(0, this._pending.length - this.max);
  }

  get dirty() {
    return this._resetTo !== null || this._pending.length > 0;
  }

  flush() {
    if (this._resetTo) {
      const frag = document.createDocumentFragment();
      for (const a of this._resetTo) frag.append(this._row(a, false));
      this.tbody.replaceChildren(frag);
      this._resetTo = null;
    }
    if (this._pending.length) {
      const frag = document.createDocumentFragment();
      for (let i = this._pending.length - 1; i >= 0; i--) frag.append(this._row(this._pending[i], true));
      this._pending = [];
      this.tbody.prepend(frag);
      while (this.tbody.rows.length > this.max) this.tbody.lastElementChild.remove();
    }
    this.emptyEl.hidden = this.tbody.rows.length > 0;
  }

  setHighlight(id) {
    for (const tr of this.tbody.querySelectorAll('tr.highlight')) tr.classList.remove('highlight');
    if (id === null) return;
    const tr = this.tbody.querySelector(`tr[data-alarm-id="${CSS.escape(id)}"]`);
    if (tr) tr.classList.add('highlight');
  }

  _row(a, fresh) {
    const tr = document.createElement('tr');
    tr.dataset.alarmId = a.id;
    tr.dataset.level = a.level;
    tr.dataset.gas = a.gas;
    tr.dataset.stored = a.stored ? 'true' : 'false';
    tr.dataset.source = a.source;
    tr.className = `level-${LEVELS.includes(a.level) ? a.level.toLowerCase() : 'unknown'}${fresh ? ' fresh' : ''}`;

    // `time` is the robot's stamp corrected to the station clock; `robot_time` the stamp itself.
    const time = td('num', Number.isFinite(a.timeMs) ? fmtClock(a.timeMs) : DASH);
    time.title = [a.time && `measured ${a.time} (station clock)`, a.robotTime && `robot clock ${a.robotTime}`,
      a.received && `received by station ${a.received}`].filter(Boolean).join('\n');

    // The level is spelled out, never colour alone; the limit says which way it was crossed.
    const level = td('level');
    const badge = document.createElement('span');
    badge.className = 'lvl';
    badge.textContent = a.level || '?';
    level.append(badge);
    if (a.source === 'robot') {
      // The robot judged this itself (its own thresholds, its own position estimate).
      const src = document.createElement('span');
      src.className = 'src-robot';
      src.textContent = 'robot';
      src.title = "The robot's own warning: the level it judged crossed, where it believes it was "
        + 'and how much it measured. Station alarms carry no tag.';
      level.append(src);
    }
    if (!a.stored) {
      const ns = document.createElement('span');
      ns.className = 'not-stored';
      ns.textContent = 'NOT STORED';
      ns.title = 'The station could not write this alarm to its database. The alarm is real, '
        + 'but it will be missing from the stored alarm history: record it by hand.';
      level.append(ns);
    }

    const value = td('num value');
    const v = document.createElement('div');
    v.textContent = fmtGas(a.value, a.unit);
    value.append(v);
    if (a.threshold !== null) {
      const below = this.isBelow(a);
      const lim = document.createElement('div');
      lim.className = 'sub';
      lim.textContent = `limit ${below ? '≤' : '≥'} ${fmtLimit(a.threshold)}`;
      lim.title = `alarm threshold ${fmtGas(a.threshold, a.unit)}`;
      value.append(lim);
    }

    const pos = td('num pos');
    const xy = document.createElement('div');
    xy.textContent = a.x !== null && a.y !== null ? `${fmtMetres(a.x)}, ${fmtMetres(a.y)} m` : DASH;
    const ll = document.createElement('div');
    ll.className = 'sub';
    ll.textContent = fmtLatLon(a.lat, a.lon);
    pos.append(xy, ll);

    tr.append(time, td('robot', a.robot || DASH), td('gas', a.gas || DASH), value, level, pos);
    return tr;
  }
}
