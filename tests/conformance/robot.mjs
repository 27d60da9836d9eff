// A robot-side implementation of the Canary robot link, protocol 1, written from
// docs/robot-link.md alone (not from the station's code or from robot-link/), the way a robot
// vendor would write one. It is also a test instrument: every frame it sends and receives is
// recorded (for schema validation, tests/schema/robot_link_schema.mjs) and timestamped, and a test
// can send raw text, frames with explicit sequence numbers, or malformed binary frames, cut the
// TCP connection abruptly and reconnect.
//
// Terms are the document's: rx = robot -> station, tx = station -> robot (as in the station's
// capture format, so the records can go straight to validateFrame).
import { EventEmitter } from 'node:events';
import { performance } from 'node:perf_hooks';
import WebSocket from 'ws';

// § 2: the three unsequenced types carry seq 0; every other type is sequenced (seq >= 1).
export const UNSEQUENCED = new Set(['hello', 'heartbeat', 'time_reply']);
// § 3.8: reliable messages stay in the outbox until acknowledged; everything else is bulk.
export const RELIABLE = new Set(['gas', 'warning', 'command_state']);
// § 6: the binary types.
export const BINARY_TYPES = new Set(['stereo_frame', 'point_cloud']);

// § 3.8: "the queue holds at most 256 of them" (bulk messages waiting under backpressure).
const BULK_QUEUE_MAX = 256;
// Backpressure threshold: above this many bytes buffered in the socket, bulk data waits.
const BULK_BACKPRESSURE_BYTES = 1 << 20;

// A link id, unique across every robot of the process: the `session` of a capture record.
let nextSession = 1;

export const nowS = () => Date.now() / 1000;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// § 6: "CNRY", uint32 LE header length, header (UTF-8 JSON envelope), blob.
export function encodeBinary(header, blob = Buffer.alloc(0), { magic = 'CNRY', headerLength } = {}) {
  const h = Buffer.isBuffer(header) ? header
    : Buffer.from(typeof header === 'string' ? header : JSON.stringify(header), 'utf8');
  const prefix = Buffer.alloc(8);
  prefix.write(magic.slice(0, 4).padEnd(4, '\0'), 0, 'latin1');
  prefix.writeUInt32LE(headerLength ?? h.length, 4);
  return Buffer.concat([prefix, h, blob]);
}

// § 3.9: 1 s, doubling to at most 8 s, each varied by ±20 %.
export function backoffDelayMs(attempt) {
  const base = Math.min(8000, 1000 * 2 ** Math.max(0, attempt));
  return base * (0.8 + 0.4 * Math.random());
}

// One robot: its identity, its sequence counter and outbox (they survive reconnects, as a robot's
// would survive a link cut), and the current link.
export class Robot extends EventEmitter {
  // id, kind, token, bootId: § 3.2, § 3.5, § 5.1. sensors: the hello's list (undefined = the
  // field is left out). recorder: an array that receives {record, expect, note} for every frame.
  // commandHandler: 'auto' answers accepted, running, done (§ 7.1); 'none' leaves it to the test;
  // a function (robot, command) does whatever it likes.
  constructor({ url, id, kind = 'ugv', token, bootId, sensors, software = 'canary-conformance-robot/1',
    recorder = [], commandHandler = 'auto', autoHeartbeat = true, autoTimeReply = true,
    stampClock = nowS } = {}) {
    super();
    Object.assign(this, { url, id, kind, token, sensors, software, recorder, commandHandler,
      autoHeartbeat, autoTimeReply, stampClock });
    this.bootId = bootId ?? `${id}-boot-${Date.now().toString(36)}`;
    this.nextSeq = 1; // § 2: per boot, strictly increasing, from 1.
    this.outbox = []; // reliable frames not yet acknowledged: {seq, type, text}
    this.bulkQueue = new Map(); // § 3.8: bulk data waiting under backpressure, keyed by type/sensor
    this.received = []; // every station frame: {t (performance ms), wall (s), session, text, frame}
    this.sent = []; // every frame sent: {t, wall, session, seq, type, text|bytes}
    this.acks = []; // {t, wall, session, seq}
    this.maxAck = 0; // the highest ack received on any link of this boot
    this.ackWentBackwards = []; // acks lower than an earlier one: must stay empty (§ 3.7)
    this.commands = new Map(); // command_id -> the state this robot is in (§ 7.1 resends)
    this.closes = []; // {session, code, reason, t}
    this.ws = null;
    this.session = null;
    this.welcomed = false;
    this.welcome = null;
    this.lastSentAt = 0;
    this.lastHeartbeatAt = 0;
    this.startedAt = performance.now();
    this.timer = null;
  }

  // ---- recording -------------------------------------------------------------------------

  // expect: 'valid' (must validate against the schemas), 'invalid' (sent invalid on purpose,
  // must fail validation), 'session' (schema-valid but refused for session reasons: before
  // hello, another robot's id, …) or 'skip' (malformed framing a capture record cannot express).
  record(record, expect = 'valid', note = '') {
    this.recorder.push({ record, expect, note, robot: this.id });
  }

  // ---- connecting ------------------------------------------------------------------------

  // Opens a WebSocket to `url` without an Origin header (§ 1: a robot sends none; ws sends one only
  // when asked to). Resolves once open; rejects on an HTTP refusal (403, 503) or a network error.
  open(url = this.url) {
    this.url = url;
    this.welcomed = false;
    this.welcome = null;
    const session = nextSession++;
    const ws = new WebSocket(`${url.replace(/\/$/, '')}/robot`, { perMessageDeflate: false, handshakeTimeout: 5000 });
    ws.canarySession = session;
    // Errors end in 'close', which is what the tests look at; this keeps a late one (after a
    // refused upgrade, say) from being an unhandled 'error' event.
    ws.on('error', () => {});
    this.ws = ws;
    this.session = session;
    ws.on('message', (data, isBinary) => this.onMessage(ws, session, data, isBinary));
    ws.on('close', (code, reason) => {
      this.closes.push({ session, code, reason: reason.toString(), t: performance.now() });
      if (this.ws === ws) {
        this.welcomed = false;
        this.stopTimer();
      }
      this.emit('close', { session, code, reason: reason.toString() });
    });
    return new Promise((resolve, reject) => {
      ws.once('open', () => resolve(ws));
      ws.once('unexpected-response', (req, res) => {
        reject(Object.assign(new Error(`upgrade refused: HTTP ${res.statusCode}`), { status: res.statusCode }));
        req.destroy();
      });
      ws.once('error', (e) => reject(e));
    });
  }

  helloFrame(overrides = {}, dataOverrides = {}) {
    const data = { kind: this.kind, token: this.token, boot_id: this.bootId, software: this.software };
    if (this.sensors !== undefined) data.sensors = this.sensors;
    return { v: 1, type: 'hello', robot: this.id, seq: 0, stamp: this.stampClock(), data: { ...data, ...dataOverrides }, ...overrides };
  }

  // Opens a link, says hello and waits for the welcome (or an error, or the close). On a welcome,
  // drops from the outbox what welcome.last_seq covers and resends the rest in order (§ 3.3,
  // § 3.8), then starts the heartbeat. Resolves to {welcome, error, close}.
  async connect({ url = this.url, hello, expect = 'valid', timeoutMs = 8000 } = {}) {
    await this.open(url);
    return this.hello({ frame: hello, expect, timeoutMs });
  }

  async hello({ frame, expect = 'valid', timeoutMs = 8000 } = {}) {
    const ws = this.ws;
    const from = this.received.length;
    this.sendFrame(frame ?? this.helloFrame(), { expect });
    const result = await this.waitFor((f) => f.frame?.type === 'welcome' || f.frame?.type === 'error',
      { from, timeoutMs, what: `${this.id}: welcome`, orClose: ws }).catch((e) => {
      if (e.close) return { close: e.close };
      throw e;
    });
    if (result.close) return { close: result.close };
    if (result.frame.type === 'error') return { error: result.frame };
    return { welcome: result.frame };
  }

  // Connects with the backoff of § 3.9 until welcomed (or `attempts` runs out).
  async connectWithRetry({ url = this.url, attempts = 6 } = {}) {
    let last;
    for (let i = 0; i < attempts; i++) {
      try {
        const r = await this.connect({ url });
        if (r.welcome) return r;
        last = new Error(`not welcomed: ${JSON.stringify(r.error ?? r.close)}`);
      } catch (e) {
        last = e;
      }
      await sleep(backoffDelayMs(i));
    }
    throw last;
  }

  onWelcome(welcome) {
    this.welcomed = true;
    this.welcome = welcome;
    // § 3.3: "the robot may discard everything up to it from its outbox".
    this.outbox = this.outbox.filter((e) => e.seq > welcome.last_seq);
    if (welcome.last_seq > this.maxAck) this.maxAck = welcome.last_seq;
    // § 3.8: resent, in order, after a reconnect.
    for (const e of this.outbox) this.transmit(e.text, { seq: e.seq, type: e.type, resend: true });
    this.startTimer();
  }

  // ---- receiving -------------------------------------------------------------------------

  onMessage(ws, session, data, isBinary) {
    const t = performance.now();
    const wall = nowS();
    const text = isBinary ? null : data.toString('utf8');
    let frame = null;
    try { frame = JSON.parse(text); } catch { /* recorded below; validation reports it */ }
    const entry = { t, wall, session, text, frame, binary: isBinary };
    this.received.push(entry);
    if (isBinary) {
      // The station sends no binary frames (§ 7); keep something validateFrame will refuse.
      this.record({ t: wall, dir: 'tx', session, binary_header: '', blob_bytes: data.length, frame_bytes: data.length }, 'valid', 'binary from station');
    } else {
      this.record({ t: wall, dir: 'tx', session, text });
    }
    if (ws !== this.ws || !frame) {
      this.emit('frame', entry);
      return;
    }
    switch (frame.type) {
      case 'welcome':
        this.onWelcome(frame);
        break;
      case 'ack':
        if (Number.isInteger(frame.seq)) {
          if (frame.seq < this.maxAck) this.ackWentBackwards.push({ seq: frame.seq, after: this.maxAck, session });
          this.acks.push({ t, wall, session, seq: frame.seq });
          if (frame.seq > this.maxAck) this.maxAck = frame.seq;
          // § 3.7: every message up to N is decided; the robot forgets them.
          this.outbox = this.outbox.filter((e) => e.seq > frame.seq);
        }
        break;
      case 'time_sync':
        // § 3.6: answer at once with t1, t2 (arrival) and t3 (answer).
        if (this.autoTimeReply && this.welcomed) {
          const t2 = wall;
          this.sendFrame({ v: 1, type: 'time_reply', robot: this.id, seq: 0, stamp: nowS(),
            data: { t1: frame.t1, t2, t3: Math.max(t2, nowS()) } });
        }
        break;
      case 'command':
        this.onCommand(frame);
        break;
      default:
        break;
    }
    this.emit('frame', entry);
  }

  // § 7.1: accepted at once, then running, then done; a command id seen before is a resend,
  // answered with the state the robot is in.
  onCommand(cmd) {
    if (this.commandHandler === 'none') return;
    if (typeof this.commandHandler === 'function') {
      this.commandHandler(this, cmd);
      return;
    }
    const id = cmd.command_id;
    if (this.commands.has(id)) {
      this.send('command_state', { command_id: id, state: this.commands.get(id) });
      return;
    }
    this.commands.set(id, 'accepted');
    this.send('command_state', { command_id: id, state: 'accepted' });
    setTimeout(() => {
      this.commands.set(id, 'running');
      this.send('command_state', { command_id: id, state: 'running', progress_pct: 50 });
      setTimeout(() => {
        this.commands.set(id, 'done');
        this.send('command_state', { command_id: id, state: 'done', progress_pct: 100 });
      }, 50);
    }, 50);
  }

  // ---- sending ---------------------------------------------------------------------------

  envelope(type, data, { seq, stamp } = {}) {
    return { v: 1, type, robot: this.id, seq: seq ?? (UNSEQUENCED.has(type) ? 0 : this.nextSeq++),
      stamp: stamp ?? this.stampClock(), data };
  }

  // Reserves `n` sequence numbers for frames a test numbers itself; returns the first.
  reserve(n) {
    const first = this.nextSeq;
    this.nextSeq += n;
    return first;
  }

  // Sends a message the way a robot does. Reliable ones get their seq now and go into the outbox
  // (sent at once when the link is up, else kept); bulk ones are sent only on a live link, get
  // their seq when they leave (so a dropped one leaves no gap; gaps would be allowed anyway) and
  // are never kept for later (§ 3.8). Returns the frame, or null for bulk data dropped.
  send(type, data, { stamp } = {}) {
    stamp = stamp ?? this.stampClock();
    if (RELIABLE.has(type)) {
      const frame = this.envelope(type, data, { stamp });
      const text = JSON.stringify(frame);
      this.outbox.push({ seq: frame.seq, type, text });
      if (this.welcomed) this.transmit(text, { seq: frame.seq, type });
      return frame;
    }
    if (UNSEQUENCED.has(type)) {
      if (!this.welcomed) return null;
      const frame = this.envelope(type, data, { stamp });
      this.transmit(JSON.stringify(frame), { seq: 0, type });
      return frame;
    }
    if (!this.welcomed) return null; // bulk: never kept
    if (this.ws.bufferedAmount > BULK_BACKPRESSURE_BYTES) {
      // § 3.8: a newer message of the same type and sensor replaces the queued older one.
      const key = `${type}/${data.sensor_id ?? data.camera_id ?? ''}`;
      this.bulkQueue.delete(key);
      if (this.bulkQueue.size >= BULK_QUEUE_MAX) this.bulkQueue.delete(this.bulkQueue.keys().next().value);
      this.bulkQueue.set(key, { type, data, stamp });
      return null;
    }
    const frame = this.envelope(type, data, { stamp });
    this.transmit(JSON.stringify(frame), { seq: frame.seq, type });
    return frame;
  }

  // A binary bulk message (§ 6): `data` is the header's payload, `blob` the bytes after it.
  sendBinary(type, data, blob, { stamp, seq, expect = 'valid' } = {}) {
    if (!this.welcomed) return null;
    const frame = this.envelope(type, data, { stamp, seq });
    const header = JSON.stringify(frame);
    const bytes = encodeBinary(header, blob);
    this.transmitBinary(bytes, { header, blobBytes: blob.length, seq: frame.seq, type, expect });
    return frame;
  }

  // Sends `frame` (an object) as it is: no outbox, the seq it carries. For tests.
  sendFrame(frame, { expect = 'valid', note } = {}) {
    if (Number.isSafeInteger(frame.seq) && frame.seq >= this.nextSeq && !UNSEQUENCED.has(frame.type)) {
      this.nextSeq = frame.seq + 1;
    }
    this.transmit(JSON.stringify(frame), { seq: frame.seq, type: frame.type, expect, note });
    return frame;
  }

  // Sends raw text (not necessarily JSON). For tests.
  sendRaw(text, { expect = 'invalid', note } = {}) {
    this.transmit(text, { expect, note });
  }

  // Sends raw bytes as a binary frame. `header` (string) is what a capture record would hold.
  sendRawBinary(bytes, { header = '', blobBytes = 0, expect = 'skip', note } = {}) {
    this.transmitBinary(bytes, { header, blobBytes, expect, note, raw: true });
  }

  transmit(text, { seq, type, expect = 'valid', note, resend = false } = {}) {
    const ws = this.ws;
    if (!ws || ws.readyState !== WebSocket.OPEN) return false;
    ws.send(text);
    const wall = nowS();
    this.lastSentAt = performance.now();
    this.sent.push({ t: this.lastSentAt, wall, session: this.session, seq, type, text, resend });
    this.record({ t: wall, dir: 'rx', session: this.session, text }, expect, note);
    return true;
  }

  transmitBinary(bytes, { header, blobBytes, seq, type, expect = 'valid', note, raw = false }) {
    const ws = this.ws;
    if (!ws || ws.readyState !== WebSocket.OPEN) return false;
    ws.send(bytes, { binary: true });
    const wall = nowS();
    this.lastSentAt = performance.now();
    this.sent.push({ t: this.lastSentAt, wall, session: this.session, seq, type, bytes: bytes.length, binary: true });
    this.record({ t: wall, dir: 'rx', session: this.session, binary_header: header, blob_bytes: blobBytes,
      frame_bytes: bytes.length }, expect, note ?? (raw ? 'raw binary' : ''));
    return true;
  }

  // ---- keep-alive and bulk queue ---------------------------------------------------------

  // § 1: a heartbeat when nothing else went out for 2 s, and at least every 5 s. Also drains the
  // bulk queue when the socket has room again.
  startTimer() {
    this.stopTimer();
    this.timer = setInterval(() => {
      if (!this.welcomed) return;
      const now = performance.now();
      if (this.autoHeartbeat && (now - this.lastSentAt >= 2000 || now - this.lastHeartbeatAt >= 5000)) {
        this.lastHeartbeatAt = now;
        this.send('heartbeat', { uptime_s: Math.round((now - this.startedAt) / 10) / 100 });
      }
      while (this.bulkQueue.size && this.ws.bufferedAmount <= BULK_BACKPRESSURE_BYTES) {
        const [key, m] = this.bulkQueue.entries().next().value;
        this.bulkQueue.delete(key);
        const frame = this.envelope(m.type, m.data, { stamp: m.stamp });
        this.transmit(JSON.stringify(frame), { seq: frame.seq, type: m.type });
      }
    }, 200);
    this.timer.unref?.();
  }

  stopTimer() {
    if (this.timer) clearInterval(this.timer);
    this.timer = null;
  }

  // ---- ending a link ---------------------------------------------------------------------

  // Cuts the TCP connection without a close frame (RST): what a robot sees when a radio link
  // drops. The outbox stays; the robot is not welcomed until it connects again.
  reset() {
    const ws = this.ws;
    this.welcomed = false;
    this.stopTimer();
    if (ws?._socket) ws._socket.resetAndDestroy();
    else ws?.terminate();
    return this.waitClose(ws);
  }

  async close(code = 1000) {
    const ws = this.ws;
    this.welcomed = false;
    this.stopTimer();
    if (!ws || ws.readyState === WebSocket.CLOSED) return null;
    ws.close(code);
    return this.waitClose(ws);
  }

  // Resolves to {code, reason} once `ws` (default: the current link) has closed.
  waitClose(ws = this.ws, timeoutMs = 15000) {
    if (!ws) return Promise.resolve(null);
    if (ws.readyState === WebSocket.CLOSED) {
      const c = this.closes.findLast((x) => x.session === ws.canarySession);
      return Promise.resolve(c ? { code: c.code, reason: c.reason } : { code: null, reason: '' });
    }
    return new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error(`${this.id}: link did not close within ${timeoutMs} ms`)), timeoutMs);
      ws.once('close', (code, reason) => { clearTimeout(timer); resolve({ code, reason: reason.toString() }); });
    });
  }

  get isOpen() {
    return this.ws?.readyState === WebSocket.OPEN;
  }

  // ---- waiting ---------------------------------------------------------------------------

  // Resolves to the first received entry from index `from` on that satisfies `pred`. With
  // `orClose`, rejects with {close} as soon as that WebSocket closes.
  waitFor(pred, { from = 0, timeoutMs = 5000, what = 'a frame', orClose = null } = {}) {
    for (let i = from; i < this.received.length; i++) if (pred(this.received[i])) return Promise.resolve(this.received[i]);
    const closedAlready = orClose && orClose.readyState === WebSocket.CLOSED
      ? this.closes.findLast((x) => x.session === orClose.canarySession) : null;
    if (closedAlready) {
      return Promise.reject(Object.assign(new Error(`${this.id}: link closed (${closedAlready.code}) waiting for ${what}`),
        { close: { code: closedAlready.code, reason: closedAlready.reason } }));
    }
    return new Promise((resolve, reject) => {
      const onFrame = (entry) => {
        if (pred(entry)) { cleanup(); resolve(entry); }
      };
      const onClose = ({ session, code, reason }) => {
        if (orClose && session === orClose.canarySession) { cleanup(); reject(Object.assign(new Error(`${this.id}: link closed (${code} ${reason}) waiting for ${what}`), { close: { code, reason } })); }
      };
      const timer = setTimeout(() => { cleanup(); reject(new Error(`${this.id}: timed out after ${timeoutMs} ms waiting for ${what}`)); }, timeoutMs);
      const cleanup = () => { clearTimeout(timer); this.off('frame', onFrame); this.off('close', onClose); };
      this.on('frame', onFrame);
      this.on('close', onClose);
    });
  }

  // The next error frame received after index `from`.
  async nextError(from, timeoutMs = 3000) {
    const e = await this.waitFor((f) => f.frame?.type === 'error', { from, timeoutMs, what: 'an error frame' });
    return e.frame;
  }

  // Resolves once an ack covering `seq` has arrived.
  async waitAck(seq, timeoutMs = 5000) {
    if (this.maxAck >= seq) return this.maxAck;
    await this.waitFor(() => this.maxAck >= seq, { timeoutMs, what: `ack >= ${seq} (last ${this.maxAck})` });
    return this.maxAck;
  }

  // Resolves once every reliable message is acknowledged.
  async drainOutbox(timeoutMs = 10000) {
    const deadline = performance.now() + timeoutMs;
    while (this.outbox.length) {
      if (performance.now() > deadline) throw new Error(`${this.id}: ${this.outbox.length} reliable messages unacknowledged (first seq ${this.outbox[0].seq}, last ack ${this.maxAck})`);
      await sleep(50);
    }
  }

  errorsReceived() {
    return this.received.filter((f) => f.frame?.type === 'error').map((f) => f.frame);
  }
}
