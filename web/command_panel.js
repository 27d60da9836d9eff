// Commands for the selected robot: Stop (always first), Return home, Explore, and "Go to…", which
// arms the map so that the next click there sends go_to_pose to the clicked site point. The
// station's answer to the POST is shown at once (never an alert box), then the command's live
// state as `command` frames update the store.

import { commandLabel, postCommand, stateKind } from './commands.js';
import { fmtClock } from './format.js';

function setText(e, s) {
  if (e.textContent !== s) e.textContent = s;
}

const round3 = (v) => Math.round(v * 1000) / 1000; // millimetres: the station's own precision

export class CommandPanel {
  // root holds button[data-command] (go_to_pose toggles the armed mode), .cmd-robot, .cmd-note
  // and .cmd-result. onArmChange(armed, robotId): show the armed state on the map.
  // onPosted(command): the 202 body's COMMAND, for the store. post: postCommand (tests swap it).
  constructor(root, { onArmChange, onPosted, post = postCommand }) {
    this.root = root;
    this.buttons = [...root.querySelectorAll('button[data-command]')];
    this.gotoBtn = root.querySelector('button[data-command="go_to_pose"]');
    this.robotEl = root.querySelector('.cmd-robot');
    this.noteEl = root.querySelector('.cmd-note');
    this.resultEl = root.querySelector('.cmd-result');
    this.onArmChange = onArmChange || (() => {});
    this.onPosted = onPosted || (() => {});
    this.post = post;

    this.buttonBox = root.querySelector('.cmd-buttons');
    this.permEl = root.querySelector('.cmd-perm');
    this.allowed = true; // the session's role may send commands

    this.robotId = null;
    this.connected = false;
    this._hasRobot = false;
    this.armed = false;
    this._seq = 0;      // only the newest request's answer is shown
    this._last = null;  // { at, robot, command, pending, ok, text, id }
    this._resultKey = '';
    this._lookup = null;

    root.addEventListener('click', (e) => {
      const b = e.target.closest('button[data-command]');
      if (!b || b.disabled) return;
      const name = b.dataset.command;
      if (name === 'go_to_pose') {
        if (this.armed) this.disarm();
        else this.arm();
      } else {
        this.disarm();
        this.send(name, {});
      }
    });
  }

  get canSend() {
    return this.allowed && this.robotId !== null && this.connected;
  }

  // Viewers see no command controls, only why. note: the text to show instead.
  setAllowed(allowed, note = '') {
    this.allowed = !!allowed;
    if (!this.allowed) this.disarm();
    this.root.dataset.allowed = String(this.allowed);
    if (this.buttonBox) this.buttonBox.hidden = !this.allowed;
    if (this.permEl) {
      setText(this.permEl, this.allowed ? '' : note);
      this.permEl.hidden = this.allowed;
    }
    this._renderArmed();
  }

  // robot: the selected store entry or null. lookup(id): the store's command, for live state.
  render(robot, lookup) {
    this.robotId = robot ? robot.id : null;
    this.connected = !!(robot && robot.connected);
    this._hasRobot = !!robot;
    if (this.armed && !this.canSend) this.disarm();
    setText(this.robotEl, !robot ? 'no robot selected' : robot.connected ? robot.id : `${robot.id} (link lost)`);
    for (const b of this.buttons) {
      const off = !this.canSend;
      if (b.disabled !== off) b.disabled = off;
    }
    this._renderArmed();
    this._lookup = lookup || null;
    this._renderResult();
  }

  arm() {
    if (this.armed || !this.canSend) return;
    this.armed = true;
    this._renderArmed();
    this.onArmChange(true, this.robotId);
  }

  disarm() {
    if (!this.armed) return;
    this.armed = false;
    this._renderArmed();
    this.onArmChange(false, this.robotId);
  }

  // At once, not at the next refresh: the operator must see that the next map click is a target.
  _renderArmed() {
    const pressed = String(this.armed);
    if (this.gotoBtn.getAttribute('aria-pressed') !== pressed) this.gotoBtn.setAttribute('aria-pressed', pressed);
    setText(this.gotoBtn, this.armed ? 'Click the map…' : 'Go to…');
    this.root.classList.toggle('armed', this.armed);
    let note = '';
    if (!this.allowed) note = '';
    else if (this.armed) note = `Click the target for ${this.robotId} on the map. Esc cancels.`;
    else if (!this._hasRobot) note = 'Select a robot in the list or on the map.';
    else if (!this.connected) note = 'Link lost: commands disabled.';
    setText(this.noteEl, note);
    this.noteEl.hidden = note === '';
  }

  // A map click while armed: x, y in the site frame (metres).
  sendGoTo(x, y) {
    this.disarm();
    return this.send('go_to_pose', { x_m: round3(x), y_m: round3(y) });
  }

  async send(command, args) {
    if (!this.canSend) return null;
    const robot = this.robotId;
    const seq = ++this._seq;
    this._last = { at: Date.now(), robot, command, pending: true, ok: false, text: 'sending…', id: null };
    this._renderResult();
    const r = await this.post(robot, command, args);
    if (r.ok) this.onPosted(r.command);
    if (seq !== this._seq) return r; // a newer request is on show
    this._last = {
      at: this._last.at, robot, command, pending: false, ok: r.ok,
      text: r.ok ? '' : r.text, id: r.ok ? String(r.command.id) : null,
      state: r.ok ? String(r.command.state || 'sent') : null,
    };
    this._renderResult();
    return r;
  }

  _renderResult() {
    const l = this._last;
    const lookup = this._lookup;
    if (!l) {
      this.resultEl.hidden = true;
      return;
    }
    // After a 202 the list's live state is the news: rejected, done, failed…
    let state = l.state || null;
    let message = '';
    if (l.ok && lookup) {
      const c = lookup(l.id);
      if (c) {
        state = c.state;
        message = c.message;
      }
    }
    const outcome = l.pending ? 'pending' : !l.ok ? 'error' : stateKind(state);
    const key = [outcome, l.at, l.text, l.id, state, message].join('\u0000');
    if (key === this._resultKey) return;
    this._resultKey = key;

    const head = document.createElement('span');
    head.className = 'cmd-what';
    head.textContent = `${fmtClock(l.at)}  ${commandLabel(l.command)} → ${l.robot}`;
    const parts = [head];
    if (l.ok) {
      const id = document.createElement('span');
      id.className = 'sub';
      id.textContent = ` #${l.id} `;
      const badge = document.createElement('span');
      badge.className = `cmd-state ${stateKind(state)}`;
      badge.textContent = (state || 'sent').toUpperCase();
      parts.push(id, badge);
      if (message) parts.push(document.createTextNode(` ${message}`));
    } else {
      parts.push(document.createTextNode(`: ${l.text}`));
    }
    this.resultEl.replaceChildren(...parts);
    this.resultEl.dataset.outcome = outcome;
    this.resultEl.dataset.command = l.command;
    if (l.id) this.resultEl.dataset.commandId = l.id;
    else delete this.resultEl.dataset.commandId;
    this.resultEl.hidden = false;
  }
}
