// The login page. Before a login the station serves only login.html, this file, theme.js and
// style.css, so this module imports nothing from the dashboard: it posts the name and password
// to /api/login (the station sets the HttpOnly session cookie) and goes to the dashboard, or to
// the same-origin page it was sent here from (?next=).

const $ = (id) => document.getElementById(id);
const form = $('login-form');
const nameInput = $('login-name');
const passwordInput = $('login-password');
const submit = $('login-submit');
const errorEl = $('login-error');
const noticeEl = $('login-notice');
const showBtn = $('login-show');

const params = new URLSearchParams(window.location.search);
const LAST_USER_KEY = 'canary.lastUser'; // the name only, for the next login on this tablet

const NOTICES = {
  ended: 'Your session has ended: you logged out elsewhere, it expired, or an admin changed your account. '
    + 'Log in again.',
  expired: 'Your session has expired. Log in again.',
  logout: 'You have logged out.',
};

// Only a path on this station: never another site, never back to this page.
export function safeNext(raw, origin = window.location.origin) {
  if (typeof raw !== 'string' || raw === '' || raw[0] !== '/' || raw.startsWith('//') || raw.includes('\\')) {
    return '/';
  }
  let u;
  try {
    u = new URL(raw, origin);
  } catch {
    return '/';
  }
  if (u.origin !== origin || u.pathname === '/login.html') return '/';
  return u.pathname + u.search + u.hash;
}

// "45 s", "14 min 5 s", "1 h 2 min".
function fmtWait(s) {
  const t = Math.max(0, Math.ceil(s));
  if (t < 60) return `${t} s`;
  if (t < 3600) return `${Math.floor(t / 60)} min${t % 60 ? ` ${t % 60} s` : ''}`;
  return `${Math.floor(t / 3600)} h${Math.floor((t % 3600) / 60) ? ` ${Math.floor((t % 3600) / 60)} min` : ''}`;
}

let countdown = 0;
let blockedUntil = 0; // rate-limited: this device may not try before then

function showError(text, kind = 'error') {
  clearInterval(countdown);
  countdown = 0;
  errorEl.textContent = text;
  errorEl.dataset.kind = kind;
  errorEl.hidden = text === '';
}

// The station's wait, counted down on screen. 'locked' delays this account's logins (from this
// address, or from everywhere during a guessing attack); 'rate_limited' is for this address, so
// the button waits too. Both are short at first and grow with each further wrong password.
function showWait(kind, seconds) {
  const until = Date.now() + seconds * 1000;
  const text = (left) => (kind === 'locked'
    ? `Too many failed logins for this account. Try again in ${fmtWait(left)}, or ask an admin to unlock it.`
    : `Too many failed logins from this device. Try again in ${fmtWait(left)}.`);
  showError(text(seconds), kind);
  if (kind === 'rate_limited') {
    blockedUntil = until;
    setBusy(false);
  }
  countdown = setInterval(() => {
    const left = (until - Date.now()) / 1000;
    if (left <= 0) {
      clearInterval(countdown);
      countdown = 0;
      blockedUntil = 0;
      setBusy(false);
      errorEl.textContent = 'You can try again now.';
      errorEl.dataset.kind = 'info';
      return;
    }
    errorEl.textContent = text(left);
  }, 1000);
}

function setBusy(busy) {
  const blocked = Date.now() < blockedUntil;
  submit.disabled = busy || blocked;
  submit.textContent = busy ? 'Logging in…' : 'Log in';
  form.setAttribute('aria-busy', String(busy));
}

// The wait from Retry-After, else from the message ("… try again in 900 s").
function waitSeconds(res, message) {
  const ra = Number(res.headers.get('retry-after'));
  if (Number.isFinite(ra) && ra > 0) return ra;
  const m = /(\d+)\s*s\b/.exec(message || '');
  return m ? Number(m[1]) : 60;
}

async function login(name, password) {
  const ctrl = new AbortController();
  const timer = setTimeout(() => ctrl.abort(), 20000); // Argon2id takes a moment; a busy station more
  try {
    const res = await fetch('/api/login', {
      method: 'POST',
      headers: { 'content-type': 'application/json' },
      body: JSON.stringify({ name, password }),
      cache: 'no-store',
      credentials: 'same-origin',
      signal: ctrl.signal,
    });
    let body = null;
    try {
      body = await res.json();
    } catch {
      /* described by the status */
    }
    return { res, body };
  } catch (err) {
    return { res: null, body: null, err };
  } finally {
    clearTimeout(timer);
  }
}

form.addEventListener('submit', async (e) => {
  e.preventDefault();
  if (submit.disabled) return;
  const name = nameInput.value.trim();
  const password = passwordInput.value;
  if (!name) {
    showError('Enter your name.');
    nameInput.focus();
    return;
  }
  if (!password) {
    showError('Enter your password.');
    passwordInput.focus();
    return;
  }
  showError('');
  setBusy(true);
  const { res, body, err } = await login(name, password);
  if (res && res.ok) {
    try {
      localStorage.setItem(LAST_USER_KEY, name);
    } catch {
      /* private mode: no matter */
    }
    submit.textContent = 'Opening the dashboard…';
    window.location.replace(safeNext(params.get('next')));
    return;
  }
  setBusy(false);
  const error = body && typeof body.error === 'string' ? body.error : '';
  const message = body && typeof body.message === 'string' ? body.message : '';
  if (!res) {
    showError(err && err.name === 'AbortError'
      ? 'The station did not answer in time. Try again.'
      : 'Cannot reach the station. Check the connection and try again.');
    return;
  }
  if (res.status === 401) {
    showError('Wrong name or password.', 'invalid');
    passwordInput.value = '';
    passwordInput.focus();
    return;
  }
  if (res.status === 429) {
    showWait(error === 'locked' ? 'locked' : 'rate_limited', waitSeconds(res, message));
    passwordInput.value = '';
    return;
  }
  if (res.status === 503) {
    showError(`The station could not log you in${message ? ` (${message})` : ''}. Try again in a moment.`);
    return;
  }
  showError(`Login refused${message ? `: ${message}` : error ? `: ${error}` : ` (${res.status})`}.`);
});

showBtn.addEventListener('click', () => {
  const show = passwordInput.type === 'password';
  passwordInput.type = show ? 'text' : 'password';
  showBtn.setAttribute('aria-pressed', String(show));
  showBtn.textContent = show ? 'Hide' : 'Show';
  passwordInput.focus();
});

const notice = NOTICES[params.get('reason')];
if (notice) {
  noticeEl.textContent = notice;
  noticeEl.hidden = false;
}
let last = '';
try {
  last = localStorage.getItem(LAST_USER_KEY) || '';
} catch {
  /* no storage */
}
if (last && !nameInput.value) nameInput.value = last;
(nameInput.value ? passwordInput : nameInput).focus();
