// Robot commands: names, states and the POST that issues one (docs/live-protocol.md, "Commands").
// Shared by the command panel, the command list and the map. No DOM.

import { isNum } from './format.js';
import { apiPost } from './api.js';

export const COMMAND_LABELS = {
  stop: 'Stop',
  return_home: 'Return home',
  explore: 'Explore',
  go_to_pose: 'Go to',
  follow_path: 'Follow path',
  set_thresholds: 'Set thresholds',
};

export function commandLabel(name) {
  return COMMAND_LABELS[name] || name || '?';
}

// What a state means for the operator: still in progress, succeeded, failed, or withdrawn.
const STATE_KIND = {
  sent: 'pending',
  accepted: 'pending',
  running: 'pending',
  done: 'ok',
  rejected: 'bad',
  failed: 'bad',
  timeout: 'bad',
  cancelled: 'off',
};

export function stateKind(state) {
  return STATE_KIND[state] || 'off';
}

export function isActive(state) {
  return stateKind(state) === 'pending';
}

const f2 = (v) => (isNum(v) ? v.toFixed(2) : '?');

// One short line: enough to tell two commands apart in the list.
export function argsSummary(name, args) {
  const a = args && typeof args === 'object' ? args : {};
  switch (name) {
    case 'go_to_pose': {
      const yaw = isNum(a.yaw_rad) ? `, yaw ${Math.round((a.yaw_rad * 180) / Math.PI)}°` : '';
      return `x ${f2(a.x_m)}, y ${f2(a.y_m)} m${yaw}`;
    }
    case 'follow_path': {
      const p = Array.isArray(a.path) ? a.path : [];
      const last = p[p.length - 1];
      const end = Array.isArray(last) ? ` to ${f2(last[0])}, ${f2(last[1])}` : '';
      return `${p.length} point${p.length === 1 ? '' : 's'}${end}`;
    }
    case 'explore': {
      const b = a.bounds;
      return b && typeof b === 'object'
        ? `x ${f2(b.min_x_m)}…${f2(b.max_x_m)}, y ${f2(b.min_y_m)}…${f2(b.max_y_m)}` : '';
    }
    case 'set_thresholds': {
      const t = Array.isArray(a.thresholds) ? a.thresholds : [];
      return t.map((x) => (x && typeof x.gas === 'string' ? x.gas : '?')).join(', ');
    }
    case 'stop':
    case 'return_home':
      return '';
    default: {
      const s = JSON.stringify(a);
      return s === '{}' ? '' : s.length > 60 ? `${s.slice(0, 59)}…` : s;
    }
  }
}

const POST_TIMEOUT_MS = 8000;

// POST /api/robots/ID/commands (with the session's CSRF token, api.js). Resolves (never rejects)
// to { ok: true, command } or { ok: false, status, error, message, text } where `text` is what
// the operator should read. status 0: no HTTP answer at all.
export async function postCommand(robotId, command, args = {}, { timeoutMs = POST_TIMEOUT_MS } = {}) {
  const r = await apiPost(`/api/robots/${encodeURIComponent(robotId)}/commands`, { command, args },
    { timeoutMs });
  if (r.status === 202 && r.body && r.body.command && typeof r.body.command === 'object') {
    return { ok: true, status: 202, command: r.body.command };
  }
  return failure(r.status, r.error, r.message);
}

// Mission control (docs/live-protocol.md, "Missions"). POST /api/robots/ID/goal: without
// confirm a preview, { ok, status: 200, plan }; with { plan_id, confirm: true } the dispatch,
// { ok, status: 202, mission }. POST /api/robots/ID/explore { confirm: true }: { ok, mission }.
export async function postMission(robotId, what, body, { timeoutMs = POST_TIMEOUT_MS } = {}) {
  const r = await apiPost(`/api/robots/${encodeURIComponent(robotId)}/${what}`, body, { timeoutMs });
  if ((r.status === 200 || r.status === 202) && r.body && typeof r.body === 'object') {
    return { ok: true, status: r.status, plan: r.body.plan || null, mission: r.body.mission || null };
  }
  if (r.status === 422) {
    return { ok: false, status: r.status, error: r.error, message: r.message, text: `No route: ${r.message || r.error}` };
  }
  if (r.status === 503 && r.error === 'no_map') {
    return { ok: false, status: r.status, error: r.error, message: r.message, text: 'The map is not ready for planning yet' };
  }
  return failure(r.status, r.error, r.message);
}

function failure(status, error, message) {
  return { ok: false, status, error, message, text: failureText(status, error, message) };
}

function failureText(status, error, message) {
  if (status === 0 && error === 'timeout') {
    // The station may have sent it: the list below will say.
    return 'No answer from the station in time: check the command list before sending again';
  }
  if (status === 0) return 'Station unreachable: command not sent';
  if (status === 409) return 'Robot not connected: command not sent';
  if (status === 404) return 'The station does not know this robot: command not sent';
  if (status === 401) return 'Not logged in: command not sent';
  if (status === 403 && error === 'forbidden') return `Not allowed: ${message || 'needs the operator role'}`;
  if (status === 403 && error === 'csrf') return 'Refused (session token mismatch): reload the page';
  if (status === 403) return 'Refused by the station (request from another site)';
  if (status === 400) return `Refused: ${message || error || 'bad command'}`;
  return `Station error ${status}${message ? `: ${message}` : error ? `: ${error}` : ''}`;
}
