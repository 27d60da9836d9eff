// Administration, for admins only: operator accounts (role, disable/enable, unlock, password,
// new account), robot provisioning (the new token is shown once) and the audit log (newest
// first, by action, a page at a time). Everything goes through api.js, so every POST carries the
// CSRF token and a 401 leads to the login page. No dialogs: answers show inline.

import { api, apiPost, describeFailure, session } from './api.js';
import { DASH, fmtClock, parseTime } from './format.js';

export const AUDIT_PAGE = 20;
const ROLES = ['viewer', 'operator', 'admin'];
const MIN_PASSWORD = 10;
// The station's audit actions (server/app, server/auth).
export const AUDIT_ACTIONS = ['login', 'logout', 'password', 'user_create', 'user_change', 'alarm_ack',
  'command', 'robot_add', 'robot_rotate', 'denied'];

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else if (k.startsWith('data-')) e.dataset[k.slice(5).replace(/-(\w)/g, (_, c) => c.toUpperCase())] = v;
    else if (v === true) e.setAttribute(k, '');
    else e.setAttribute(k, v);
  }
  for (const c of children) if (c !== null && c !== undefined) e.append(c);
  return e;
}

// "12 Dec 14:03:22": the audit spans days, the alarm list does not.
function fmtWhen(iso) {
  const ms = parseTime(iso);
  if (!Number.isFinite(ms)) return DASH;
  const d = new Date(ms);
  const month = d.toLocaleString('en-GB', { month: 'short' });
  return `${d.getDate()} ${month} ${fmtClock(ms)}`;
}

// A status line under a heading: ok (green), error (red) or plain.
function say(elm, text, kind = '') {
  elm.textContent = text;
  elm.dataset.kind = kind;
  elm.hidden = text === '';
}

export class AdminPanel {
  // root: the #admin section (index.html holds the skeleton).
  constructor(root) {
    this.root = root;
    const $ = (sel) => root.querySelector(sel);
    this.usersBody = $('#user-list');
    this.usersMsg = $('#users-msg');
    this.createForm = $('#user-create');
    this.createMsg = $('#user-create-msg');
    this.robotForm = $('#robot-add');
    this.robotMsg = $('#robots-msg');
    this.robotsBody = $('#admin-robot-list');
    this.tokenBox = $('#robot-token');
    this.auditBody = $('#audit-list');
    this.auditMsg = $('#audit-msg');
    this.auditFilter = $('#audit-action');
    this.auditRange = $('#audit-range');
    this.auditNewer = $('#audit-newer');
    this.auditOlder = $('#audit-older');
    this.auditOffset = 0;
    this.auditTotal = 0;
    this.users = [];
    this._pwOpen = null; // the account whose "set password" form is open
    this._auditSeq = 0;

    for (const a of AUDIT_ACTIONS) this.auditFilter.append(el('option', { value: a, text: a }));

    root.addEventListener('click', (e) => {
      const b = e.target.closest('button[data-act]');
      if (b && !b.disabled) this._onAction(b);
    });
    this.usersBody.addEventListener('change', (e) => {
      const s = e.target.closest('select[data-act="role"]');
      if (s) this._changeUser(s.dataset.user, { role: s.value }, `role of ${s.dataset.user} set to ${s.value}`, s);
    });
    this.usersBody.addEventListener('submit', (e) => {
      e.preventDefault();
      const f = e.target.closest('form[data-user]');
      if (f) this._setPassword(f);
    });
    this.createForm.addEventListener('submit', (e) => {
      e.preventDefault();
      this._createUser();
    });
    this.robotForm.addEventListener('submit', (e) => {
      e.preventDefault();
      this._provision(this.robotForm.elements.id.value.trim(), this.robotForm.elements.kind.value, false);
    });
    this.auditFilter.addEventListener('change', () => {
      this.auditOffset = 0;
      this.loadAudit();
    });
    this.auditNewer.addEventListener('click', () => {
      this.auditOffset = Math.max(0, this.auditOffset - AUDIT_PAGE);
      this.loadAudit();
    });
    this.auditOlder.addEventListener('click', () => {
      if (this.auditOffset + AUDIT_PAGE < this.auditTotal) this.auditOffset += AUDIT_PAGE;
      this.loadAudit();
    });
  }

  // The tab was opened: fetch everything afresh.
  show() {
    this.loadUsers();
    this.loadRobots();
    this.loadAudit();
  }

  _onAction(b) {
    const user = b.dataset.user;
    switch (b.dataset.act) {
      case 'refresh-users':
        this.loadUsers();
        break;
      case 'refresh-robots':
        this.loadRobots();
        break;
      case 'refresh-audit':
        this.loadAudit();
        break;
      case 'disable':
        this._changeUser(user, { disabled: true }, `${user} disabled: their sessions have ended`, b);
        break;
      case 'enable':
        this._changeUser(user, { disabled: false }, `${user} enabled`, b);
        break;
      case 'unlock':
        this._changeUser(user, { unlock: true }, `${user} unlocked`, b);
        break;
      case 'password':
        this._pwOpen = this._pwOpen === user ? null : user;
        this._renderUsers();
        if (this._pwOpen) {
          const input = this.usersBody.querySelector(`form[data-user="${CSS.escape(user)}"] input`);
          if (input) input.focus();
        }
        break;
      case 'password-cancel':
        this._pwOpen = null;
        this._renderUsers();
        break;
      case 'rotate':
        this._provision(b.dataset.robot, '', true);
        break;
      case 'token-copy':
        this._copyToken();
        break;
      case 'token-done':
        this._hideToken();
        break;
      default:
        break;
    }
  }

  // ---- accounts --------------------------------------------------------------------------

  async loadUsers() {
    const r = await api('/api/users');
    if (!r.ok || !r.body || !Array.isArray(r.body.users)) {
      say(this.usersMsg, describeFailure(r, 'Loading the accounts'), 'error');
      return;
    }
    this.users = r.body.users;
    this._renderUsers();
  }

  _renderUsers() {
    const rows = this.users.map((u) => this._userRow(u));
    this.usersBody.replaceChildren(...rows);
  }

  _userRow(u) {
    const self = u.name === session.user;
    const tr = el('tr', { 'data-user': u.name, 'data-role': u.role, 'data-disabled': String(!!u.disabled),
      'data-locked': String(!!u.locked) });
    const name = el('td', { class: 'user-name' }, el('span', { class: 'name', text: u.name }));
    if (self) name.append(el('span', { class: 'sub', text: ' (you)' }));

    const role = el('select', {
      'data-act': 'role', 'data-user': u.name, 'aria-label': `Role of ${u.name}`,
      disabled: self, title: self ? 'Another admin must change your own role' : 'Change the role: their sessions end',
    });
    for (const r of ROLES) role.append(el('option', { value: r, text: r, selected: r === u.role }));

    const state = el('td', { class: 'user-state' });
    if (u.disabled) state.append(el('span', { class: 'badge bad', text: 'DISABLED' }));
    else if (u.locked) state.append(el('span', { class: 'badge warn', text: 'LOGINS DELAYED' }));
    else state.append(el('span', { class: 'badge ok', text: 'ACTIVE' }));
    if (u.locked && u.locked_until) state.append(el('div', { class: 'sub', text: `until ${fmtWhen(u.locked_until)}` }));
    if (u.failed_logins > 0) {
      state.append(el('div', { class: 'sub', text: `${u.failed_logins} failed login${u.failed_logins === 1 ? '' : 's'}` }));
    }

    const last = el('td', { class: 'num', text: u.last_login ? fmtWhen(u.last_login) : 'never' });
    last.title = `created ${u.created || '?'}`;

    const acts = el('td', { class: 'user-actions' });
    const box = el('div', { class: 'btn-row' });
    box.append(u.disabled
      ? el('button', { type: 'button', 'data-act': 'enable', 'data-user': u.name, text: 'Enable' })
      : el('button', {
        type: 'button', 'data-act': 'disable', 'data-user': u.name, text: 'Disable', disabled: self,
        title: self ? 'You cannot disable your own account' : 'Disable: their sessions end at once',
      }));
    if (u.locked) box.append(el('button', { type: 'button', 'data-act': 'unlock', 'data-user': u.name, text: 'Unlock' }));
    // Setting a password here ends all of that account's sessions, this one too for our own:
    // "Password" in the header changes one's own and keeps this session.
    box.append(el('button', {
      type: 'button', 'data-act': 'password', 'data-user': u.name, 'aria-expanded': String(this._pwOpen === u.name),
      text: 'Set password…', disabled: self,
      title: self ? 'Use "Password" at the top to change your own' : 'Set a new password: their sessions end',
    }));
    acts.append(box);
    if (this._pwOpen === u.name) {
      const f = el('form', { class: 'inline-form', 'data-user': u.name, autocomplete: 'off', novalidate: true },
        el('label', { class: 'sr-only', for: `pw-${u.name}`, text: `New password for ${u.name}` }),
        el('input', {
          id: `pw-${u.name}`, name: 'password', type: 'password', autocomplete: 'new-password',
          minlength: String(MIN_PASSWORD), placeholder: `new password (≥ ${MIN_PASSWORD} characters)`, required: true,
        }),
        el('button', { type: 'submit', text: 'Save' }),
        el('button', { type: 'button', 'data-act': 'password-cancel', text: 'Cancel' }));
      acts.append(f);
    }
    tr.append(name, el('td', {}, role), state, last, acts);
    return tr;
  }

  async _changeUser(name, change, okText, control) {
    if (control) control.disabled = true;
    say(this.usersMsg, `Saving ${name}…`);
    const r = await apiPost(`/api/users/${encodeURIComponent(name)}`, change);
    if (r.ok) say(this.usersMsg, okText[0].toUpperCase() + okText.slice(1), 'ok');
    else say(this.usersMsg, describeFailure(r, `Changing ${name}`), 'error');
    await this.loadUsers(); // the real state, whether it worked or not
    this.loadAudit();
  }

  async _setPassword(form) {
    const name = form.dataset.user;
    const input = form.elements.password;
    const pw = input.value;
    if (pw.length < MIN_PASSWORD) {
      say(this.usersMsg, `A password needs at least ${MIN_PASSWORD} characters`, 'error');
      input.focus();
      return;
    }
    for (const b of form.querySelectorAll('button')) b.disabled = true;
    say(this.usersMsg, `Setting the password of ${name}…`);
    const r = await apiPost(`/api/users/${encodeURIComponent(name)}`, { password: pw });
    input.value = '';
    if (r.ok) {
      this._pwOpen = null;
      say(this.usersMsg, `Password of ${name} set: their sessions have ended`, 'ok');
    } else {
      say(this.usersMsg, describeFailure(r, `Setting the password of ${name}`), 'error');
    }
    await this.loadUsers();
    this.loadAudit();
  }

  async _createUser() {
    const f = this.createForm.elements;
    const name = f.name.value.trim();
    const role = f.role.value;
    const password = f.password.value;
    if (!/^[A-Za-z0-9_.-]{1,32}$/.test(name)) {
      say(this.createMsg, 'A name is 1 to 32 letters, digits, "_", "." or "-"', 'error');
      f.name.focus();
      return;
    }
    if (password.length < MIN_PASSWORD) {
      say(this.createMsg, `A password needs at least ${MIN_PASSWORD} characters`, 'error');
      f.password.focus();
      return;
    }
    const submit = this.createForm.querySelector('button[type="submit"]');
    submit.disabled = true;
    say(this.createMsg, `Creating ${name}…`);
    const r = await apiPost('/api/users', { name, role, password });
    submit.disabled = false;
    if (r.ok) {
      say(this.createMsg, `Account ${name} (${role}) created`, 'ok');
      f.name.value = '';
      f.password.value = '';
    } else {
      say(this.createMsg, describeFailure(r, `Creating ${name}`), 'error');
    }
    await this.loadUsers();
    this.loadAudit();
  }

  // ---- robots ----------------------------------------------------------------------------

  async loadRobots() {
    const r = await api('/api/robots');
    if (!r.ok || !r.body || !Array.isArray(r.body.robots)) {
      say(this.robotMsg, describeFailure(r, 'Loading the robots'), 'error');
      return;
    }
    const rows = r.body.robots.map((x) => el('tr', { 'data-robot': x.id },
      el('td', { class: 'name', text: x.id }),
      el('td', { text: x.kind || DASH }),
      el('td', {}, el('span', { class: `badge ${x.connected ? 'ok' : 'unknown'}`, text: x.connected ? 'CONNECTED' : 'OFFLINE' })),
      el('td', {}, el('button', {
        type: 'button', 'data-act': 'rotate', 'data-robot': x.id, text: 'New token',
        title: 'Issue a new token; the old one stops working at once',
      }))));
    this.robotsBody.replaceChildren(...rows);
    this.root.querySelector('#admin-robot-empty').hidden = rows.length > 0;
  }

  async _provision(id, kind, rotate) {
    if (!/^[A-Za-z0-9_-]{1,32}$/.test(id)) {
      say(this.robotMsg, 'A robot id is 1 to 32 letters, digits, "_" or "-"', 'error');
      this.robotForm.elements.id.focus();
      return;
    }
    this._hideToken();
    say(this.robotMsg, rotate ? `Issuing a new token for ${id}…` : `Adding ${id}…`);
    const r = await apiPost('/api/robots', rotate ? { id, rotate: true } : { id, kind });
    if (!r.ok || !r.body || typeof r.body.token !== 'string') {
      say(this.robotMsg, describeFailure(r, rotate ? `New token for ${id}` : `Adding ${id}`), 'error');
      return;
    }
    say(this.robotMsg, rotate ? `${id} has a new token: the old one no longer works`
      : `${id} (${r.body.kind}) provisioned`, 'ok');
    if (!rotate) this.robotForm.elements.id.value = '';
    this._showToken(r.body.id, r.body.token);
    this.loadRobots();
    this.loadAudit();
  }

  _showToken(id, token) {
    const box = this.tokenBox;
    box.querySelector('.token-robot').textContent = id;
    box.querySelector('.token-value').textContent = token;
    say(box.querySelector('.token-copied'), '');
    box.dataset.robot = id;
    box.hidden = false;
    box.querySelector('button[data-act="token-copy"]').focus();
  }

  // The token leaves the page when dismissed: it must not linger for the next person.
  _hideToken() {
    const box = this.tokenBox;
    box.hidden = true;
    box.querySelector('.token-value').textContent = '';
    delete box.dataset.robot;
  }

  async _copyToken() {
    const value = this.tokenBox.querySelector('.token-value');
    const note = this.tokenBox.querySelector('.token-copied');
    const text = value.textContent;
    let ok = false;
    try {
      await navigator.clipboard.writeText(text);
      ok = true;
    } catch {
      // No clipboard API (or no permission): select it, and try the old way.
      const range = document.createRange();
      range.selectNodeContents(value);
      const sel = window.getSelection();
      sel.removeAllRanges();
      sel.addRange(range);
      try {
        ok = document.execCommand('copy');
      } catch {
        ok = false;
      }
    }
    say(note, ok ? 'Copied to the clipboard.' : 'Could not copy: the token is selected, copy it by hand.', ok ? 'ok' : 'error');
  }

  // ---- audit log -------------------------------------------------------------------------

  async loadAudit() {
    const seq = ++this._auditSeq;
    const action = this.auditFilter.value;
    const q = new URLSearchParams({ limit: String(AUDIT_PAGE), offset: String(this.auditOffset) });
    if (action) q.set('action', action);
    const r = await api(`/api/audit?${q}`);
    if (seq !== this._auditSeq) return; // a newer request is on its way
    if (!r.ok || !r.body || !Array.isArray(r.body.entries)) {
      say(this.auditMsg, describeFailure(r, 'Loading the audit log'), 'error');
      return;
    }
    say(this.auditMsg, '');
    this.auditTotal = Number(r.body.total) || 0;
    if (this.auditOffset > 0 && this.auditOffset >= this.auditTotal) {
      // The filter shrank the log under us: back to the newest page.
      this.auditOffset = 0;
      this.loadAudit();
      return;
    }
    const rows = r.body.entries.map((a) => {
      const outcome = String(a.outcome || '');
      const kind = outcome === 'ok' ? 'ok' : outcome === 'failed' || outcome === 'denied' ? 'bad' : 'unknown';
      const when = el('td', { class: 'num', text: fmtWhen(a.time) });
      when.title = a.time || '';
      return el('tr', { 'data-audit-id': String(a.id), 'data-action': a.action, 'data-actor': a.actor,
        'data-outcome': outcome },
      when,
      el('td', { class: 'actor', text: a.actor || DASH }),
      el('td', { class: 'action', text: a.action || DASH }),
      el('td', { class: 'target', text: a.target || DASH }),
      el('td', {}, el('span', { class: `badge ${kind}`, text: outcome.toUpperCase() || '?' })),
      el('td', { class: 'detail', text: a.detail || '' }),
      el('td', { class: 'num sub', text: a.remote || DASH }));
    });
    this.auditBody.replaceChildren(...rows);
    this.root.querySelector('#audit-empty').hidden = rows.length > 0;
    const first = rows.length ? this.auditOffset + 1 : 0;
    const last = this.auditOffset + rows.length;
    this.auditRange.textContent = rows.length ? `${first}–${last} of ${this.auditTotal}` : `0 of ${this.auditTotal}`;
    this.auditNewer.disabled = this.auditOffset === 0;
    this.auditOlder.disabled = last >= this.auditTotal;
  }
}
