// Alarm table, newest first. New alarms are queued and inserted in one batch per refresh; the
// DOM never holds more than `max` rows however long the mission runs. Each row says whether the
// alarm was acknowledged, by whom and when; operators get an Acknowledge button on the others.

import { DASH, fmtClock, fmtGas, fmtLatLon, fmtLimit, fmtMetres, fmtMgrs } from './format.js';
import { LEVELS } from './theme.js';

function td(cls, text) {
  const e = document.createElement('td');
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

export class AlarmList {
  // isBelow(alarm): true when the alarm is for a value under its limit (O2 deficiency).
  // canAck(): whether this operator may acknowledge. onAck(alarm): POST the acknowledgement;
  // resolves to { ok, text } (text: why not). lookup(id): the store's alarm.
  constructor(tbody, emptyEl, { onSelect, isBelow, max = 200, canAck, onAck, lookup }) {
    this.tbody = tbody;
    this.isBelow = isBelow || (() => false);
    this.emptyEl = emptyEl;
    this.max = max;
    this.onSelect = onSelect;
    this.canAck = canAck || (() => false);
    this.onAck = onAck || (async () => ({ ok: false, text: 'not available' }));
    this.lookup = lookup || (() => null);
    this._pending = [];   // newest last
    this._resetTo = null; // full list (newest first) to rebuild from, after a snapshot
    this._acking = new Map(); // alarm id → { busy, error } while or after an acknowledgement fails

    tbody.addEventListener('click', (e) => {
      const btn = e.target.closest('button[data-ack]');
      if (btn) {
        if (!btn.disabled) this._ack(btn.dataset.ack);
        return; // acknowledging must not also select the alarm on the map
      }
      const tr = e.target.closest('tr[data-alarm-id]');
      if (tr) this.onSelect(tr.dataset.alarmId);
    });
  }

  // The alarm changed (an alarm_ack or alarm_update frame, or our own POST): redraw its row.
  update(alarm) {
    if (alarm.ackedBy) this._acking.delete(alarm.id);
    const tr = this.tbody.querySelector(`tr[data-alarm-id="${CSS.escape(alarm.id)}"]`);
    if (!tr) return; // not shown (yet): a later flush builds the row from the same object
    const hadFocus = tr.contains(document.activeElement);
    const fresh = this._row(alarm, false);
    tr.replaceWith(fresh);
    if (hadFocus) {
      const b = fresh.querySelector('button');
      (b || fresh).focus({ preventScroll: true });
    }
  }

  async _ack(id) {
    const a = this.lookup(id);
    if (!a || a.ackedBy || !this.canAck()) return;
    const st = this._acking.get(id);
    if (st && st.busy) return;
    this._acking.set(id, { busy: true, error: '' });
    this.update(a);
    let r;
    try {
      r = await this.onAck(a);
    } catch (err) {
      r = { ok: false, text: String((err && err.message) || err) };
    }
    if (r.ok || a.ackedBy) this._acking.delete(id);
    else this._acking.set(id, { busy: false, error: r.text || 'not acknowledged' });
    this.update(a);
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
    tr.dataset.state = a.state || 'active';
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
    // Active until its gas has gone (A2, IDLH and TWA also wait for an acknowledgement).
    const st = document.createElement('span');
    st.className = a.state === 'cleared' ? 'state cleared' : 'state active';
    st.textContent = a.state === 'cleared' ? 'cleared' : 'ACTIVE';
    st.title = a.state === 'cleared'
      ? `Over${a.clearedAt ? ` since ${a.clearedAt}` : ''}: the gas went back below its threshold`
        + ' (and it was acknowledged, where that is needed)'
      : 'The hazard is still present, or it needs an acknowledgement before it clears';
    level.append(st);
    if (a.condition && a.condition !== 'level') {
      const c = document.createElement('span');
      c.className = 'condition';
      c.textContent = { o2_low: 'O₂ low', o2_high: 'O₂ high', twa: 'TWA 8 h', stel: 'STEL 15 min' }[a.condition]
        || a.condition;
      level.append(c);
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
    if (a.peak !== null && a.peak !== undefined && a.peak !== a.value) {
      const pk = document.createElement('div');
      pk.className = 'sub peak';
      pk.textContent = `peak ${fmtGas(a.peak, a.unit)}`;
      pk.title = 'The most hazardous reading of this alarm so far'
        + (a.peakX !== null ? `, at ${fmtMetres(a.peakX)}, ${fmtMetres(a.peakY)} m` : '');
      value.append(pk);
    }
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
    if (a.positionKnown) {
      xy.textContent = `${fmtMetres(a.x)}, ${fmtMetres(a.y)} m`;
    } else {
      xy.textContent = 'position unknown';
      xy.className = 'pos-unknown';
      xy.title = 'The station could not place the reading that raised this alarm (it came late '
        + 'without the robot\'s own pose): the gas is real, where it was is not known.';
    }
    const ll = document.createElement('div');
    ll.className = 'sub';
    ll.textContent = fmtLatLon(a.lat, a.lon);
    const grid = document.createElement('div');
    grid.className = 'sub mgrs';
    grid.textContent = a.mgrs ? `MGRS ${fmtMgrs(a.mgrs)}` : '';
    pos.append(xy, ll, grid);

    tr.dataset.acked = a.ackedBy ? 'true' : 'false';
    tr.append(time, td('robot', a.robot || DASH), td('gas', a.gas || DASH), value, level, pos,
      this._ackCell(a));
    return tr;
  }

  // Narrow on purpose (the side panel must not squeeze the map): "✓ by NAME / at HH:MM:SS" under
  // the "Ack" heading, which reads as "acknowledged by NAME at HH:MM:SS" (also the title and, for
  // screen readers, the text); an "Ack" button while open.
  _ackCell(a) {
    const cell = td('ack');
    if (a.ackedBy) {
      const full = `Acknowledged by ${a.ackedBy} at ${Number.isFinite(a.ackedAtMs) ? fmtClock(a.ackedAtMs) : DASH}`;
      const by = document.createElement('span');
      by.className = 'ack-by';
      const sr = document.createElement('span');
      sr.className = 'sr-only';
      sr.textContent = 'Acknowledged ';
      by.append(sr, `by ${a.ackedBy}`);
      const at = document.createElement('span');
      at.className = 'ack-at num';
      at.textContent = ` at ${Number.isFinite(a.ackedAtMs) ? fmtClock(a.ackedAtMs) : DASH}`;
      cell.append(by, at);
      cell.title = `${full}${a.ackedAt ? ` (${a.ackedAt}, station clock)` : ''}`;
      cell.dataset.ackedBy = a.ackedBy;
      return cell;
    }
    if (!a.stored) {
      // No database id: the station cannot record an acknowledgement for it.
      cell.textContent = DASH;
      cell.title = 'Not stored by the station, so it cannot be acknowledged here';
      return cell;
    }
    if (!this.canAck()) {
      const s = document.createElement('span');
      s.className = 'ack-open';
      s.textContent = 'not yet';
      s.title = 'Not acknowledged yet. Acknowledging needs the operator role.';
      cell.append(s);
      return cell;
    }
    const st = this._acking.get(a.id) || { busy: false, error: '' };
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'ack-btn';
    b.dataset.ack = a.id;
    b.disabled = st.busy;
    b.textContent = st.busy ? '…' : 'Ack';
    const what = `${a.level || ''} ${a.gas || ''} alarm of ${a.robot || '?'}`.replace(/\s+/g, ' ').trim();
    b.setAttribute('aria-label', `Acknowledge ${what}`);
    b.title = `Acknowledge this ${what}: it is seen and being dealt with`;
    cell.append(b);
    if (st.error) {
      const e = document.createElement('div');
      e.className = 'ack-error';
      e.setAttribute('role', 'alert');
      e.textContent = st.error;
      cell.append(e);
    }
    return cell;
  }
}
