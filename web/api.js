// The operator's session and the one fetch every dashboard request goes through.
//
// The station answers every /api/ path except POST /api/login with 401 without a valid session
// cookie (never logged in, logged out in another tab, expired, or the account was disabled or
// changed by an admin): any 401 sends the browser to the login page. State-changing requests
// carry the session's CSRF token in X-CSRF-Token; it is kept here, in memory only.
//
// The login page (login.html) must not import this: before a login only login.js, theme.js and
// style.css may be fetched.

const ROLE_RANK = { viewer: 0, operator: 1, admin: 2 };
const DEFAULT_TIMEOUT_MS = 8000;
export const CSRF_HEADER = 'X-CSRF-Token';

// Filled by loadSession(); read-only for everybody else.
export const session = { user: null, role: null, csrf: null, expires: null, expiresMs: NaN };

// True when the session's role is `min` or above (viewer < operator < admin).
export function hasRole(min) {
  const have = ROLE_RANK[session.role];
  return have !== undefined && have >= ROLE_RANK[min];
}

const leaveHooks = [];
let leaving = false;

// fn() runs once just before the page leaves for the login page (close the live socket, …).
export function onLeave(fn) {
  leaveHooks.push(fn);
}

export function isLeaving() {
  return leaving;
}

// The login page, with where to come back to. reason: 'ended' | 'expired' | 'logout' | ''.
export function loginUrl(reason = '', loc = window.location) {
  const params = new URLSearchParams();
  const here = loc.pathname + loc.search + loc.hash;
  if (here !== '/' && here !== '/index.html') params.set('next', here);
  if (reason) params.set('reason', reason);
  const q = params.toString();
  return `/login.html${q ? `?${q}` : ''}`;
}

export function goToLogin(reason = '') {
  if (leaving) return;
  leaving = true;
  for (const fn of leaveHooks) {
    try {
      fn();
    } catch (err) {
      console.warn('leave hook failed', err);
    }
  }
  window.location.replace(loginUrl(reason));
}

function applySession(body) {
  session.user = typeof body.user === 'string' ? body.user : null;
  session.role = typeof body.role === 'string' ? body.role : null;
  session.csrf = typeof body.csrf_token === 'string' ? body.csrf_token : null;
  session.expires = typeof body.expires === 'string' ? body.expires : null;
  session.expiresMs = session.expires ? Date.parse(session.expires) : NaN;
}

// body: sent as JSON; text (with contentType): sent as it is (a CSV file).
async function rawFetch(path, { method = 'GET', body, text, contentType, timeoutMs = DEFAULT_TIMEOUT_MS }) {
  const ctrl = new AbortController();
  const timer = setTimeout(() => ctrl.abort(), timeoutMs);
  const headers = {};
  if (body !== undefined) headers['content-type'] = 'application/json';
  if (text !== undefined) headers['content-type'] = contentType || 'text/plain';
  if (method !== 'GET' && method !== 'HEAD' && session.csrf) headers[CSRF_HEADER] = session.csrf;
  let res;
  try {
    res = await fetch(path, {
      method,
      headers,
      body: text !== undefined ? text : body === undefined ? undefined : JSON.stringify(body),
      cache: 'no-store',
      credentials: 'same-origin',
      signal: ctrl.signal,
    });
  } catch (err) {
    const timedOut = err && err.name === 'AbortError';
    return {
      ok: false, status: 0, body: null, error: timedOut ? 'timeout' : 'network',
      message: String((err && err.message) || err), retryAfter: null,
    };
  } finally {
    clearTimeout(timer);
  }
  let data = null;
  try {
    data = await res.json();
  } catch {
    /* not JSON: the status alone describes it */
  }
  const error = data && typeof data.error === 'string' ? data.error : '';
  const message = data && typeof data.message === 'string' ? data.message : '';
  const ra = Number(res.headers.get('retry-after'));
  return {
    ok: res.ok, status: res.status, body: data, error, message,
    retryAfter: Number.isFinite(ra) ? ra : null,
  };
}

// Resolves (never rejects) to { ok, status, body, error, message, retryAfter }; status 0 means no
// HTTP answer (error 'timeout' or 'network'). A 401 also sends the browser to the login page
// (opts.reason: what the login page says; 'ended' when the station says an account change ended
// the session, else 'expired', unless given).
// A 403 "csrf" (the token went stale, e.g. the cookie was replaced by a login in another tab)
// reloads the session once and retries, unless somebody else is now logged in.
export async function api(path, opts = {}) {
  let r = await rawFetch(path, opts);
  if (r.status === 403 && r.error === 'csrf' && !opts._retried) {
    const who = session.user;
    const s = await rawFetch('/api/session', {});
    if (s.status === 401) {
      goToLogin(opts.reason ?? reasonOf401(s));
      return s;
    }
    if (s.ok && s.body) {
      if (s.body.user !== who || s.body.role !== session.role) {
        // Another account in this browser now: this page's view of rights is wrong.
        window.location.reload();
        return r;
      }
      applySession(s.body);
      r = await rawFetch(path, { ...opts, _retried: true });
    }
  }
  if (r.status === 401) goToLogin(opts.reason ?? reasonOf401(r));
  return r;
}

// What the login page says after a 401: the station names a session that an account change ended.
function reasonOf401(r) {
  return r.error === 'session_ended' ? 'ended' : 'expired';
}

export const apiPost = (path, body = {}, opts = {}) => api(path, { ...opts, method: 'POST', body });

// GET /api/session. Resolves to the api() result; on success `session` is filled. At start-up a
// 401 is no news (the station sends pages without a session to the login page itself).
export async function loadSession({ reason = '' } = {}) {
  const r = await api('/api/session', { reason });
  if (r.ok && r.body && typeof r.body.user === 'string') applySession(r.body);
  return r;
}

// What an operator should read for a refused request (the station's own message when it has one).
export function describeFailure(r, what = 'Request') {
  if (r.status === 0 && r.error === 'timeout') return `${what}: no answer from the station in time`;
  if (r.status === 0) return `${what}: station unreachable`;
  if (r.status === 401) return `${what}: not logged in`;
  if (r.status === 403 && r.error === 'forbidden') return `${what}: not allowed — ${r.message || 'wrong role'}`;
  if (r.status === 403 && r.error === 'csrf') return `${what}: refused (session token mismatch) — reload the page`;
  if (r.status === 403 && r.error === 'cross_origin') return `${what}: refused (request from another site)`;
  const detail = r.message || r.error;
  return `${what} refused${r.status ? ` (${r.status})` : ''}${detail ? `: ${detail}` : ''}`;
}
