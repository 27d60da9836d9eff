// Command table, newest first, the last `max` commands of every robot. Rows are keyed by command
// id and only their changed texts are rewritten, so states update in place as `command` frames
// arrive.

import { DASH, fmtClock } from './format.js';
import { argsSummary, commandLabel, stateKind } from './commands.js';

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function setText(e, s) {
  if (e.textContent !== s) e.textContent = s;
}

export class CommandList {
  constructor(tbody, emptyEl, { max = 20 } = {}) {
    this.tbody = tbody;
    this.emptyEl = emptyEl;
    this.max = max;
    this.rows = new Map(); // id → { tr, cells… }
  }

  // commands: the store's list, newest first.
  render(commands) {
    const shown = commands.slice(0, this.max);
    const seen = new Set();
    let prev = null;
    for (const c of shown) {
      seen.add(c.id);
      let row = this.rows.get(c.id);
      if (!row) {
        row = this._createRow(c);
        this.rows.set(c.id, row);
      }
      const want = prev ? prev.nextSibling : this.tbody.firstChild;
      if (want !== row.tr) this.tbody.insertBefore(row.tr, want);
      prev = row.tr;
      this._updateRow(row, c);
    }
    for (const [id, row] of this.rows) {
      if (!seen.has(id)) {
        row.tr.remove();
        this.rows.delete(id);
      }
    }
    this.emptyEl.hidden = shown.length > 0;
  }

  _createRow(c) {
    const tr = el('tr');
    tr.dataset.commandId = c.id;
    const time = el('td', 'num');
    const robot = el('td', 'robot');
    const robotName = el('div');
    const by = el('div', 'sub by');
    robot.append(robotName, by);
    const what = el('td', 'what');
    const name = el('div', 'cmd-name');
    const args = el('div', 'sub num');
    what.append(name, args);
    const st = el('td', 'state');
    const badge = el('span', 'cmd-state');
    const msg = el('div', 'sub msg');
    st.append(badge, msg);
    tr.append(time, robot, what, st);
    return { tr, time, robotName, by, name, args, badge, msg, key: '' };
  }

  _updateRow(row, c) {
    const key = [c.state, c.message, c.progress, c.updated, c.robot, c.command, c.issuedBy].join('\u0000');
    if (key === row.key) return;
    row.key = key;
    const tr = row.tr;
    tr.dataset.state = c.state;
    tr.dataset.command = c.command;
    tr.dataset.robot = c.robot;
    const kind = stateKind(c.state);
    tr.className = `cmd-${kind}`;

    setText(row.time, Number.isFinite(c.updatedMs) ? fmtClock(c.updatedMs) : DASH);
    row.time.title = [c.created && `created ${c.created}`, c.updated && `updated ${c.updated}`]
      .filter(Boolean).join('\n');
    setText(row.robotName, c.robot || DASH);
    // Who sent it: the operator account (commands carry issued_by).
    setText(row.by, c.issuedBy ? `by ${c.issuedBy}` : '');
    row.by.hidden = !c.issuedBy;
    if (c.issuedBy) tr.dataset.issuedBy = c.issuedBy;
    setText(row.name, `${commandLabel(c.command)} #${c.id}`);
    const a = argsSummary(c.command, c.args);
    setText(row.args, a);
    row.args.hidden = a === '';
    row.badge.className = `cmd-state ${kind}`;
    const pct = c.progress !== null && kind === 'pending' ? ` ${Math.round(c.progress)} %` : '';
    setText(row.badge, `${(c.state || '?').toUpperCase()}${pct}`);
    setText(row.msg, c.message);
    row.msg.hidden = c.message === '';
    row.msg.title = c.message;
  }
}
