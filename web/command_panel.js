// Commands for the selected robot: Stop (always first), Return home, Explore, and "Go to…", which
// arms the map so that the next click there asks the station for a plan to the clicked site
// point. The plan is previewed on the map with its length, clearance and ETA; "Drive" confirms
// it and the station dispatches it. "Explore" asks for a confirmation too: the station then
// picks frontier goals and drives the robot on its own until the area is mapped. The station's
// answer to each POST is shown at once (never an alert box), then the live state as `command`
// and `mission` frames update the store.

import { commandLabel, postCommand, postMission, stateKind } from './commands.js';
import { fmtClock, isNum } from './format.js';

function setText(e, s) {
  if (e.textContent !== s) e.textContent = s;
}

const round3 = (v) => Math.round(v * 1000) / 1000; // millimetres: the station's own precision

function fmtDuration(s) {
  if (!isNum(s)) return '—';
  if (s < 90) return `${Math.round(s)} s`;
  return `${Math.round(s / 60)} min`;
}

export class CommandPanel {
  // root holds button[data-command] (go_to_pose toggles the armed mode), .cmd-robot, .cmd-note
  // and .cmd-result. onArmChange(armed, robotId): show the armed state on the map.
  // onPosted(command): the 202 body's COMMAND, for the store. post: postCommand (tests swap it).
  // onPreview(plan|null): the plan to draw on the map. mission: postMission (tests swap it).
  constructor(root, { onArmChange, onPosted, onPreview, post = postCommand, mission = postMission }) {
    this.root = root;
    this.buttons = [...root.querySelectorAll('button[data-command]')];
    this.gotoBtn = root.querySelector('button[data-command="go_to_pose"]');
    this.robotEl = root.querySelector('.cmd-robot');
    this.noteEl = root.querySelector('.cmd-note');
    this.resultEl = root.querySelector('.cmd-result');
    this.onArmChange = onArmChange || (() => {});
    this.onPosted = onPosted || (() => {});
    this.post = post;
    this.postMission = mission;
    this.onPreview = onPreview || (() => {});
    this.planEl = root.querySelector('.cmd-plan');
    this.missionEl = root.querySelector('.cmd-mission');
    this.pending = null; // { kind: 'goal', plan } or { kind: 'explore' }: waiting for a yes
    this.avoidEl = root.querySelector('.cmd-avoid');
    this._avoid = new Map(); // option value → { gas, above, unit }
    this._missionKey = '';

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
      const c = e.target.closest('button[data-confirm]');
      if (c && !c.disabled) {
        if (c.dataset.confirm === 'yes') this.confirm();
        else this.discard();
        return;
      }
      const b = e.target.closest('button[data-command]');
      if (!b || b.disabled) return;
      const name = b.dataset.command;
      if (name === 'go_to_pose') {
        if (this.armed) this.disarm();
        else this.arm();
      } else if (name === 'explore') {
        this.disarm();
        this._ask({ kind: 'explore' });
      } else {
        this.disarm();
        this.discard();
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
    if (this.avoidEl) this.avoidEl.closest('label').hidden = !this.allowed;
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
    // A plan was for the robot selected when it was made, while it could be sent.
    if (this.pending && (!this.canSend || this.pending.robot !== this.robotId)) this.discard();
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

  // A map click while armed: x, y in the site frame (metres). Asks the station for a plan (a
  // preview: nothing moves) and shows it for confirmation.
  async sendGoTo(x, y) {
    this.disarm();
    this.discard();
    if (!this.canSend) return null;
    const robot = this.robotId;
    const seq = ++this._seq;
    this._last = { at: Date.now(), robot, command: 'go_to_pose', pending: true, ok: false, text: 'planning…', id: null };
    this._renderResult();
    const body = { x_m: round3(x), y_m: round3(y) };
    const avoid = this.avoidEl ? this._avoid.get(this.avoidEl.value) : null;
    if (avoid) body.avoid_gas = { gas: avoid.gas, above: avoid.above };
    const r = await this.postMission(robot, 'goal', body);
    if (seq !== this._seq) return r;
    if (r.ok && r.plan) {
      this._last = null;
      this.resultEl.hidden = true;
      this._resultKey = '';
      this._ask({ kind: 'goal', plan: r.plan, robot });
    } else {
      this._last = { at: this._last.at, robot, command: 'go_to_pose', pending: false, ok: false, text: r.text || 'no plan', id: null };
      this._renderResult();
    }
    return r;
  }

  // The gases a route may keep out of: each rising-hazard gas at its A1 level. thresholds: the
  // store's { gas, unit, oxygen, a1 } list.
  setAvoidOptions(thresholds) {
    if (!this.avoidEl) return;
    const keep = this.avoidEl.value;
    this._avoid = new Map();
    const options = [new Option('shortest', '')];
    for (const t of thresholds) {
      if (t.oxygen || !isNum(t.a1)) continue;
      this._avoid.set(t.gas, { gas: t.gas, above: t.a1, unit: t.unit });
      options.push(new Option(`out of ${t.gas} ≥ ${t.a1} ${t.unit}`, t.gas));
    }
    this.avoidEl.replaceChildren(...options);
    this.avoidEl.value = this._avoid.has(keep) ? keep : '';
  }

  // Shows the confirmation bar for a plan or for exploring.
  _ask(pending) {
    if (!this.canSend) return;
    this.pending = { ...pending, robot: pending.robot || this.robotId };
    this.onPreview(pending.kind === 'goal' ? pending.plan : null);
    this._renderPending();
  }

  // No: the preview goes, nothing is sent.
  discard() {
    if (!this.pending) return;
    this.pending = null;
    this.onPreview(null);
    this._renderPending();
  }

  // Yes: the station dispatches the plan, or starts exploring.
  async confirm() {
    const p = this.pending;
    if (!p || !this.canSend || p.robot !== this.robotId) return null;
    this.pending = null;
    this._renderPending();
    this.onPreview(null);  // now, not after the answer: a newer plan may be on show by then
    const seq = ++this._seq;
    const command = p.kind === 'goal' ? 'go_to_pose' : 'explore';
    this._last = { at: Date.now(), robot: p.robot, command, pending: true, ok: false, text: 'sending…', id: null };
    this._renderResult();
    const r = p.kind === 'goal'
      ? await this.postMission(p.robot, 'goal', { plan_id: p.plan.id, confirm: true })
      : await this.postMission(p.robot, 'explore', { confirm: true });
    if (seq !== this._seq) return r;
    const id = r.ok && r.mission && isNum(r.mission.command_id) ? String(r.mission.command_id) : null;
    this._last = {
      at: this._last.at, robot: p.robot, command, pending: false, ok: r.ok,
      text: r.ok ? '' : r.text, id, state: r.ok ? (id ? 'sent' : 'accepted') : null,
    };
    this._renderResult();
    return r;
  }

  _renderPending() {
    if (!this.planEl) return;
    const p = this.pending;
    this.planEl.hidden = !p;
    this.root.classList.toggle('confirming', !!p);
    if (!p) {
      this.planEl.replaceChildren();
      delete this.planEl.dataset.planId;
      return;
    }
    const text = document.createElement('span');
    text.className = 'cmd-plan-text';
    let yes = 'Drive';
    if (p.kind === 'goal') {
      const pl = p.plan;
      const eta = isNum(pl.eta_s) ? ` · ETA ${fmtDuration(pl.eta_s)}` : '';
      const clear = isNum(pl.min_clearance_m) ? ` · clearance ${pl.min_clearance_m.toFixed(2)} m` : '';
      const via = Array.isArray(pl.shapes_used) && pl.shapes_used.length
        ? ` · past ${pl.shapes_used.length} obstacle shape${pl.shapes_used.length === 1 ? '' : 's'}` : '';
      const gas = pl.avoid_gas && pl.avoid_gas.gas
        ? ` · out of ${pl.avoid_gas.gas} ≥ ${pl.avoid_gas.above}` : '';
      text.textContent = `Plan #${pl.id} for ${p.robot}: ${pl.length_m.toFixed(1)} m${eta}${clear}${via}${gas}. Drive it?`;
      this.planEl.dataset.planId = String(pl.id);
    } else {
      text.textContent = `Explore: ${p.robot} drives on its own to the edges of the map until the area is mapped. Start?`;
      yes = 'Start exploring';
      delete this.planEl.dataset.planId;
    }
    this.planEl.dataset.kind = p.kind;
    const ok = document.createElement('button');
    ok.type = 'button';
    ok.dataset.confirm = 'yes';
    ok.className = 'cmd-confirm';
    ok.textContent = yes;
    const no = document.createElement('button');
    no.type = 'button';
    no.dataset.confirm = 'no';
    no.textContent = 'Cancel';
    this.planEl.replaceChildren(text, ok, no);
  }

  // The selected robot's mission: mode, state, progress, ETA.
  renderMission(m) {
    if (!this.missionEl) return;
    let line = '';
    let kind = 'off';
    if (m && m.mode !== 'none') {
      const parts = [m.mode === 'explore' ? 'Explore' : 'Goal', m.state];
      if (m.state === 'driving' && isNum(m.progressPct)) parts.push(`${Math.round(m.progressPct)} %`);
      if (m.state === 'driving' && isNum(m.etaS)) parts.push(`ETA ${fmtDuration(m.etaS)}`);
      if (m.mode === 'explore') {
        if (isNum(m.goalsReached)) parts.push(`${m.goalsReached} goals reached`);
        if (isNum(m.frontiers)) parts.push(`${m.frontiers} frontiers`);
      }
      if (m.replans) parts.push(`${m.replans} replans`);
      line = parts.join(' · ') + (m.message ? ` — ${m.message}` : '');
      kind = m.state === 'done' ? 'ok' : m.state === 'failed' ? 'bad' : m.state === 'stopped' ? 'off' : 'pending';
    }
    const key = `${line}\u0000${kind}`;
    if (key === this._missionKey) return;
    this._missionKey = key;
    this.missionEl.textContent = line;
    this.missionEl.hidden = line === '';
    this.missionEl.dataset.state = m ? m.state : '';
    this.missionEl.dataset.mode = m ? m.mode : '';
    this.missionEl.dataset.kind = kind;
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
      id.textContent = l.id ? ` #${l.id} ` : ' '; // explore has no command until it picks a goal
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
