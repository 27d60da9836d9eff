// The /live WebSocket: connect, parse frames, reconnect with capped exponential backoff, and
// treat a silent socket as dead (stats arrive every 2 s, and a pulled cable can leave a TCP
// connection "open" for minutes). The station closes the socket with 1008 "session ended" when
// the operator's login session ends (logout, expiry, account disabled or changed): that is final,
// so there is no reconnect, only onSessionEnded.

const BACKOFF_MIN_MS = 1000;
const BACKOFF_MAX_MS = 10000;
const STALE_AFTER_MS = 5000;   // no frame for this long: warn the operator
const DEAD_AFTER_MS = 15000;   // no frame for this long: drop and reconnect
const CONNECT_TIMEOUT_MS = 10000; // handshake plus hello; an unreachable host can hang far longer
const CLOSE_POLICY = 1008;        // the station: "session ended"

export function liveUrl(loc = window.location) {
  const u = new URL('/live', loc.href);
  u.protocol = loc.protocol === 'https:' ? 'wss:' : 'ws:';
  return u.href;
}

export class LiveConnection {
  // onFrame(obj): one parsed frame. onStatus({ state, retryAt, stale, silentMs }).
  // onBadFrame(reason): a frame that was not a JSON object with a string `type`.
  // onSessionEnded(reason): the station closed the feed because the login session ended.
  // States: connecting, live, disconnected (a retry is scheduled), ended (no more retries).
  constructor(url, { onFrame, onStatus, onBadFrame, onSessionEnded }) {
    this.url = url;
    this.onFrame = onFrame;
    this.onStatus = onStatus;
    this.onBadFrame = onBadFrame || (() => {});
    this.onSessionEnded = onSessionEnded || (() => {});
    this.ws = null;
    this.state = 'connecting';
    this.retryAt = 0;
    this.attempt = 0;
    this.lastFrameAt = 0;
    this.stale = false;
    this.connectStartedAt = 0;
    this._timer = 0;
    setInterval(() => this._watchdog(), 1000);
    // The OS telling us the network is back is a better cue than waiting out the backoff.
    window.addEventListener('online', () => {
      if (this.state === 'disconnected') this._connectNow();
    });
  }

  start() {
    if (this.state === 'ended') return;
    this._connect();
  }

  // For good: logging out, or leaving for the login page.
  stop() {
    if (this.state === 'ended') return;
    clearTimeout(this._timer);
    const ws = this.ws;
    this.ws = null;
    if (ws) {
      ws.onmessage = ws.onclose = ws.onerror = null;
      try {
        ws.close(1000, 'logout');
      } catch {
        /* already closed */
      }
    }
    this._setStatus('ended');
  }

  _setStatus(state) {
    this.state = state;
    this.onStatus({ state, retryAt: this.retryAt, stale: this.stale, silentMs: this._silentMs() });
  }

  _silentMs() {
    return this.lastFrameAt ? Date.now() - this.lastFrameAt : 0;
  }

  _connect() {
    this.stale = false;
    this.connectStartedAt = Date.now();
    this._setStatus('connecting');
    let ws;
    try {
      ws = new WebSocket(this.url);
    } catch (err) {
      console.error('live: cannot open socket', err);
      this._scheduleReconnect();
      return;
    }
    this.ws = ws;
    let gotFrame = false;

    ws.onmessage = (ev) => {
      if (this.ws !== ws) return;
      this.lastFrameAt = Date.now();
      if (!gotFrame) {
        // "live" means data is flowing, not merely that the TCP handshake worked.
        gotFrame = true;
        this.attempt = 0;
        this.stale = false;
        this._setStatus('live');
      } else if (this.stale) {
        this.stale = false;
        this._setStatus('live');
      }
      if (typeof ev.data !== 'string') {
        this.onBadFrame('binary frame');
        return;
      }
      let msg;
      try {
        msg = JSON.parse(ev.data);
      } catch {
        this.onBadFrame('invalid JSON');
        return;
      }
      if (!msg || typeof msg !== 'object' || Array.isArray(msg) || typeof msg.type !== 'string') {
        this.onBadFrame('not a typed object');
        return;
      }
      try {
        this.onFrame(msg);
      } catch (err) {
        // One bad frame must never take the feed down.
        this.onBadFrame(`handler error in "${msg.type}"`);
        console.error('live: frame handler failed', msg.type, err);
      }
    };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      if (ev.code === CLOSE_POLICY) {
        this.stop();
        this.onSessionEnded(ev.reason || 'session ended');
        return;
      }
      this._dropped();
    };
    ws.onerror = () => {
      // onclose follows; nothing to do here.
    };
  }

  _dropped() {
    const ws = this.ws;
    this.ws = null;
    if (ws) {
      ws.onmessage = ws.onclose = ws.onerror = null;
      try {
        ws.close();
      } catch {
        /* already closed */
      }
    }
    this._scheduleReconnect();
  }

  _scheduleReconnect() {
    if (this.state === 'ended') return;
    const base = Math.min(BACKOFF_MAX_MS, BACKOFF_MIN_MS * 2 ** this.attempt);
    this.attempt = Math.min(this.attempt + 1, 10);
    // Jitter so several dashboards do not hammer a restarting station in lockstep.
    const delay = Math.round(base * (0.8 + Math.random() * 0.4));
    this.retryAt = Date.now() + delay;
    clearTimeout(this._timer);
    this._timer = setTimeout(() => this._connect(), delay);
    this._setStatus('disconnected');
  }

  _connectNow() {
    if (this.state === 'ended') return;
    clearTimeout(this._timer);
    this._connect();
  }

  _watchdog() {
    if (this.state === 'ended') return;
    if (this.state === 'disconnected') {
      this._setStatus('disconnected'); // refreshes the countdown
      return;
    }
    if (this.state === 'connecting') {
      if (this.ws && Date.now() - this.connectStartedAt > CONNECT_TIMEOUT_MS) {
        console.warn('live: connect timed out, retrying');
        this._dropped();
      }
      return;
    }
    const silent = this._silentMs();
    if (silent > DEAD_AFTER_MS) {
      console.warn(`live: no frame for ${Math.round(silent / 1000)} s, reconnecting`);
      this._dropped();
    } else if (silent > STALE_AFTER_MS) {
      this.stale = true;
      this._setStatus('live');
    }
  }
}
