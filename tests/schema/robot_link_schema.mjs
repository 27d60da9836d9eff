// Validates robot link traffic (docs/robot-link.md, protocol 1) against the
// JSON Schema set in docs/schema/robot-link/, plus the cross-field rules a
// schema cannot express. Input is the station's traffic capture
// (`canary-station --capture FILE`), one JSON record a line:
//   {"t": 1797052180.123, "dir": "rx"|"tx", "session": 7, "text": "<frame>"}
//   {"t": ..., "dir": "rx", "session": 7, "binary_header": "<header JSON>",
//    "blob_bytes": 12345, "frame_bytes": 12400}
// rx = robot -> station (robot/<type>.json), tx = station -> robot
// (station/<type>.json).
//
// Also a command: node tests/schema/robot_link_schema.mjs CAPTURE.jsonl
import Ajv2020 from 'ajv/dist/2020.js';
import { readFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
export const DEFAULT_SCHEMA_DIR = resolve(here, '../../docs/schema/robot-link');

const TEXT_FRAME_MAX_BYTES = 256 * 1024;
const FRAME_MAX_BYTES = 4 * 1024 * 1024;
const HEADER_MIN_BYTES = 2;
const HEADER_MAX_BYTES = 65536;
const BINARY_PREFIX_BYTES = 8; // "CNRY" + uint32 header length.
const MAX_SEQ = Number.MAX_SAFE_INTEGER; // 2^53 - 1
const BINARY_TYPES = new Set(['stereo_frame', 'point_cloud']);

let current = null;

// Loads index.json and every schema it lists from 'schemaDir' into a fresh
// Ajv (strict mode); compiles them all. Returns {ajv, index, robot, station,
// envelope} (compiled validators by type) and makes it the set validateFrame
// uses.
export function loadSchemas(schemaDir = DEFAULT_SCHEMA_DIR) {
  const index = JSON.parse(readFileSync(join(schemaDir, 'index.json'), 'utf8'));
  const ajv = new Ajv2020({ strict: true, allErrors: true });
  const files = [index.envelope, ...Object.values(index.robot), ...Object.values(index.station)];
  const ids = {};
  for (const file of files) {
    const schema = JSON.parse(readFileSync(join(schemaDir, file), 'utf8'));
    if (!schema.$id) throw new Error(`${file}: no $id`);
    if (schema.$id !== new URL(file, index.base).href) {
      throw new Error(`${file}: $id ${schema.$id} does not match its path under ${index.base}`);
    }
    ajv.addSchema(schema);
    ids[file] = schema.$id;
  }
  const compile = (file) => {
    const v = ajv.getSchema(ids[file]);
    if (!v) throw new Error(`${file}: did not compile`);
    return v;
  };
  const robot = {};
  for (const [type, file] of Object.entries(index.robot)) robot[type] = compile(file);
  const station = {};
  for (const [type, file] of Object.entries(index.station)) station[type] = compile(file);
  const envelope = ajv.getSchema(`${ids[index.envelope]}#/$defs/robotEnvelope`);
  const stationFrame = ajv.getSchema(`${ids[index.envelope]}#/$defs/stationFrame`);
  current = { ajv, index, robot, station, envelope, stationFrame, schemaDir };
  return current;
}

function schemas() {
  return current ?? loadSchemas();
}

function ajvErrors(errors) {
  const seen = new Set();
  return (errors ?? []).map((e) => {
    let message = e.message ?? e.keyword;
    if (e.keyword === 'enum') message += `: ${e.params.allowedValues.map((x) => JSON.stringify(x)).join(', ')}`;
    if (e.keyword === 'const') message += `: ${JSON.stringify(e.params.allowedValue)}`;
    if (e.keyword === 'additionalProperties') message += `: ${e.params.additionalProperty}`;
    return { instancePath: e.instancePath, message, keyword: e.keyword };
  }).filter((e) => {
    const key = `${e.instancePath}\n${e.message}`;
    if (seen.has(key)) return false;
    seen.add(key);
    return true;
  });
}

function err(instancePath, message) {
  return { instancePath, message, keyword: 'canary' };
}

const isNum = (x) => typeof x === 'number' && Number.isFinite(x);
const isObj = (x) => x !== null && typeof x === 'object' && !Array.isArray(x);
// C++ std::round: halves away from zero (JS Math.round rounds -2.5 to -2).
const roundHalfAway = (x) => Math.sign(x) * Math.round(Math.abs(x));

// The seq the station can read from a frame: an integer 0 .. 2^53-1 in its
// "seq" field, whatever else is wrong with it; null otherwise.
function readableSeq(frame) {
  if (!isObj(frame)) return null;
  const s = frame.seq;
  return Number.isInteger(s) && s >= 0 && s <= MAX_SEQ ? s : null;
}

// Cross-field rules of the spec that the schemas only describe. 'binary' is
// {headerBytes, blobBytes, frameBytes} for a binary frame's header.
export function extraChecks(dir, type, frame, binary = null) {
  const out = [];
  const d = isObj(frame) ? frame.data : undefined;
  if (dir === 'rx' && isObj(d)) {
    if (type === 'laser_scan') {
      if (isNum(d.range_min_m) && isNum(d.range_max_m) && !(d.range_max_m > d.range_min_m)) {
        out.push(err('/data/range_max_m', `must be greater than range_min_m (${d.range_min_m})`));
      }
      if (d.angle_increment_rad === 0) out.push(err('/data/angle_increment_rad', 'must not be 0'));
      if (isNum(d.angle_min_rad) && isNum(d.angle_max_rad) && isNum(d.angle_increment_rad) &&
          d.angle_increment_rad !== 0 && Array.isArray(d.ranges_m)) {
        const expected = roundHalfAway((d.angle_max_rad - d.angle_min_rad) / d.angle_increment_rad) + 1;
        if (Math.abs(d.ranges_m.length - expected) > 1) {
          out.push(err('/data/ranges_m', `has ${d.ranges_m.length} entries but the angles imply ${expected} (±1)`));
        }
      }
      // § 5.6: empty means none; otherwise one per range.
      if (Array.isArray(d.intensities) && Array.isArray(d.ranges_m) &&
          d.intensities.length > 0 && d.intensities.length !== d.ranges_m.length) {
        out.push(err('/data/intensities', `has ${d.intensities.length} entries, ranges_m ${d.ranges_m.length}`));
      }
    } else if (type === 'imu') {
      const q = d.orientation_xyzw;
      if (Array.isArray(q) && q.length === 4 && q.every(isNum)) {
        const norm = Math.hypot(...q);
        if (Math.abs(norm - 1) > 0.01) {
          out.push(err('/data/orientation_xyzw', `must be a unit quaternion within 1 % (norm ${norm})`));
        }
      }
    } else if (type === 'time_reply') {
      if (isNum(d.t2) && isNum(d.t3) && d.t3 < d.t2) out.push(err('/data/t3', `must not be before t2 (${d.t2})`));
    } else if (type === 'stereo_frame') {
      const { width, height, left_bytes: left, right_bytes: right } = d;
      if (d.encoding === 'mono8' && Number.isInteger(width) && Number.isInteger(height)) {
        if (left !== width * height) out.push(err('/data/left_bytes', `must be width × height = ${width * height} for mono8`));
        if (right !== width * height) out.push(err('/data/right_bytes', `must be width × height = ${width * height} for mono8`));
      }
      if (binary && Number.isInteger(left) && Number.isInteger(right) && binary.blobBytes !== left + right) {
        out.push(err('/blob_bytes', `blob has ${binary.blobBytes} bytes, header says left_bytes + right_bytes = ${left + right}`));
      }
    } else if (type === 'point_cloud') {
      const { points, width, height } = d;
      if (Number.isInteger(points) && Number.isInteger(width) && Number.isInteger(height) &&
          width * height !== points) {
        out.push(err('/data/width', `width × height = ${width * height} must equal points (${points})`));
      }
      const per = d.fields === 'xyzi' ? 4 : d.fields === 'xyz' ? 3 : null;
      if (binary && Number.isInteger(points) && per !== null && binary.blobBytes !== points * per * 4) {
        out.push(err('/blob_bytes', `blob has ${binary.blobBytes} bytes, header says points × ${per} × 4 = ${points * per * 4}`));
      }
    }
  }
  if (dir === 'tx' && type === 'command' && isObj(frame) && frame.command === 'explore' &&
      isObj(frame.args) && isObj(frame.args.bounds)) {
    const b = frame.args.bounds;
    if (isNum(b.min_x_m) && isNum(b.max_x_m) && !(b.max_x_m > b.min_x_m)) {
      out.push(err('/args/bounds/max_x_m', `must be greater than min_x_m (${b.min_x_m})`));
    }
    if (isNum(b.min_y_m) && isNum(b.max_y_m) && !(b.max_y_m > b.min_y_m)) {
      out.push(err('/args/bounds/max_y_m', `must be greater than min_y_m (${b.min_y_m})`));
    }
  }
  return out;
}

// Validates one capture record. Returns {ok, dir, session, type, seq,
// binary, errors: [{instancePath, message}]}: type is the frame's type
// string (null when unreadable); seq is the seq the station can read from
// the frame (rx) or the seq field of the frame (tx), null when none.
export function validateFrame(record) {
  const s = schemas();
  const result = { ok: false, dir: null, session: null, type: null, seq: null, binary: false, errors: [] };
  const fail = (path, message) => { result.errors.push(err(path, message)); return result; };
  if (!isObj(record)) return fail('', 'capture record must be an object');
  result.dir = record.dir;
  result.session = record.session ?? null;
  if (record.dir !== 'rx' && record.dir !== 'tx') fail('/dir', 'capture record dir must be "rx" or "tx"');
  if (!isNum(record.t)) fail('/t', 'capture record t must be a number');
  if (!Number.isInteger(record.session)) fail('/session', 'capture record session must be an integer');
  const hasText = typeof record.text === 'string';
  const hasBinary = typeof record.binary_header === 'string';
  if (hasText === hasBinary) return fail('', 'capture record must have exactly one of text, binary_header');
  if (result.errors.length) return result;

  // Framing first: it does not depend on the header being readable.
  let binary = null;
  if (hasBinary) {
    result.binary = true;
    if (record.dir !== 'rx') fail('/dir', 'the station sends no binary frames');
    const headerBytes = Buffer.byteLength(record.binary_header, 'utf8');
    if (headerBytes < HEADER_MIN_BYTES || headerBytes > HEADER_MAX_BYTES) {
      fail('/binary_header', `header is ${headerBytes} bytes, must be ${HEADER_MIN_BYTES}–${HEADER_MAX_BYTES}`);
    }
    if (!Number.isInteger(record.blob_bytes) || record.blob_bytes < 0) {
      fail('/blob_bytes', 'capture record blob_bytes must be a non-negative integer');
    }
    if (record.frame_bytes !== undefined) {
      if (record.frame_bytes !== BINARY_PREFIX_BYTES + headerBytes + record.blob_bytes) {
        fail('/frame_bytes', `frame_bytes ${record.frame_bytes} != 8 + header ${headerBytes} + blob ${record.blob_bytes}`);
      }
      if (record.frame_bytes > FRAME_MAX_BYTES) fail('/frame_bytes', `frame over 4 MiB (${record.frame_bytes} bytes)`);
    }
    binary = { headerBytes, blobBytes: record.blob_bytes, frameBytes: record.frame_bytes };
  } else {
    const bytes = Buffer.byteLength(record.text, 'utf8');
    if (bytes > TEXT_FRAME_MAX_BYTES) fail('', `text frame is ${bytes} bytes, over 256 KiB (too_large)`);
  }

  const what = hasText ? 'frame' : 'binary header';
  let frame;
  try {
    frame = JSON.parse(hasText ? record.text : record.binary_header);
  } catch (e) {
    return fail('', `${what} is not JSON: ${e.message}`);
  }
  if (!isObj(frame)) return fail('', `${what} is not a JSON object`);
  result.type = typeof frame.type === 'string' ? frame.type : null;
  result.seq = record.dir === 'rx' ? readableSeq(frame)
    : (Number.isInteger(frame.seq) ? frame.seq : null);
  if (hasBinary && !BINARY_TYPES.has(result.type)) {
    fail('/type', `binary frame header type must be stereo_frame or point_cloud, not ${JSON.stringify(frame.type)}`);
  }
  if (hasText && record.dir === 'rx' && BINARY_TYPES.has(result.type)) {
    fail('/type', `${result.type} is only valid as a binary frame's header`);
  }

  const table = record.dir === 'rx' ? s.robot : s.station;
  const validate = result.type !== null && Object.hasOwn(table, result.type) ? table[result.type] : null;
  if (validate) {
    if (!validate(frame)) result.errors.push(...ajvErrors(validate.errors));
  } else {
    fail('/type', result.type === null ? 'type is missing or not a string'
      : `unknown ${record.dir === 'rx' ? 'robot' : 'station'} message type ${JSON.stringify(result.type)}`);
    // Still report what is wrong with the envelope.
    const generic = record.dir === 'rx' ? s.envelope : s.stationFrame;
    if (!generic(frame)) result.errors.push(...ajvErrors(generic.errors).filter((e) => e.instancePath !== '/type'));
  }
  result.errors.push(...extraChecks(record.dir, result.type, frame, binary));
  result.ok = result.errors.length === 0;
  return result;
}

function formatErrors(errors) {
  return errors.map((e) => `${e.instancePath || '/'} ${e.message}`).join('; ');
}

// Checks a whole capture (an array of parsed records, in file order).
// Returns {counts, invalidRx, unansweredInvalid, invalidTx, badRecords}:
//  counts: {rx: {type: {total, invalid}}, tx: {...}} (unreadable frames
//    under "(unreadable)");
//  invalidRx: every rx frame the schemas or the session rules refuse, as
//    {index, t, session, type, seq, errors, summary};
//  unansweredInvalid: those of invalidRx whose session got no later tx
//    "error" frame with the same seq (null for a frame whose seq could not
//    be read); each error frame answers one invalid frame;
//  invalidTx: tx frames that do not validate (must be empty);
//  badRecords: records that are not capture records at all.
// Session rules: in a session, a frame before the first schema-valid hello
// is refused (hello_required), and one whose robot differs from that
// hello's is refused (robot_mismatch).
export function checkCapture(records) {
  const counts = { rx: {}, tx: {} };
  const invalidRx = [];
  const invalidTx = [];
  const badRecords = [];
  const helloRobot = new Map(); // session -> robot id of its hello
  const errorsBySession = new Map(); // session -> [{index, seq, used}]
  records.forEach((record, index) => {
    const r = validateFrame(record);
    if (r.dir !== 'rx' && r.dir !== 'tx') {
      badRecords.push({ index, errors: r.errors, summary: formatErrors(r.errors) });
      return;
    }
    if (r.dir === 'rx' && r.ok) {
      const frame = JSON.parse(record.text ?? record.binary_header);
      if (r.type === 'hello') {
        if (!helloRobot.has(r.session)) helloRobot.set(r.session, frame.robot);
      } else if (!helloRobot.has(r.session)) {
        r.ok = false;
        r.errors.push(err('/type', `session: ${r.type} before hello (hello_required)`));
      } else if (frame.robot !== helloRobot.get(r.session)) {
        r.ok = false;
        r.errors.push(err('/robot', `session: robot ${JSON.stringify(frame.robot)} differs from the hello's ${JSON.stringify(helloRobot.get(r.session))} (robot_mismatch)`));
      }
    }
    const key = r.type ?? '(unreadable)';
    const c = (counts[r.dir][key] ??= { total: 0, invalid: 0 });
    c.total++;
    if (!r.ok) c.invalid++;
    const entry = { index, t: record.t, session: r.session, type: r.type, seq: r.seq, binary: r.binary,
      errors: r.errors, summary: formatErrors(r.errors) };
    if (r.dir === 'tx') {
      if (!r.ok) invalidTx.push(entry);
      if (r.type === 'error') {
        const frame = JSON.parse(record.text);
        const list = errorsBySession.get(r.session) ?? [];
        list.push({ index, seq: Number.isInteger(frame.seq) ? frame.seq : null, code: frame.code, used: false });
        errorsBySession.set(r.session, list);
      }
    } else if (!r.ok) {
      invalidRx.push(entry);
    }
  });
  const unansweredInvalid = [];
  for (const entry of invalidRx) {
    const answer = (errorsBySession.get(entry.session) ?? [])
      .find((e) => !e.used && e.index > entry.index && e.seq === entry.seq);
    if (answer) {
      answer.used = true;
      entry.answeredBy = { index: answer.index, code: answer.code };
    } else {
      unansweredInvalid.push(entry);
    }
  }
  return { counts, invalidRx, unansweredInvalid, invalidTx, badRecords };
}

// Reads a capture file (JSON Lines) and checks it. Returns checkCapture's
// result plus {records, badLines: [{line, message}], failures (invalidRx,
// invalidTx and badRecords, in file order)}.
export function validateCapture(path) {
  const records = [];
  const badLines = [];
  const lines = readFileSync(path, 'utf8').split('\n');
  lines.forEach((line, i) => {
    if (line.trim() === '') return;
    try {
      records.push(JSON.parse(line));
    } catch (e) {
      badLines.push({ line: i + 1, message: e.message });
    }
  });
  const result = checkCapture(records);
  const failures = [...result.invalidRx, ...result.invalidTx, ...result.badRecords]
    .sort((a, b) => a.index - b.index);
  return { ...result, records: records.length, badLines, failures };
}

// Human-readable per-type counts and failures of validateCapture's result.
export function formatSummary(result) {
  const lines = [];
  for (const dir of ['rx', 'tx']) {
    for (const [type, c] of Object.entries(result.counts[dir]).sort()) {
      lines.push(`${dir} ${type.padEnd(16)} ${String(c.total).padStart(7)}${c.invalid ? `  (${c.invalid} invalid)` : ''}`);
    }
  }
  if (result.badLines?.length) lines.push(`${result.badLines.length} lines are not JSON`);
  for (const f of (result.failures ?? []).slice(0, 50)) {
    const answered = f.answeredBy ? ` [answered: ${f.answeredBy.code}]` : '';
    lines.push(`record ${f.index}: session ${f.session} ${f.type ?? '?'} seq ${f.seq}: ${f.summary}${answered}`);
  }
  lines.push(`${result.invalidRx.length} invalid rx (${result.unansweredInvalid.length} unanswered), ` +
    `${result.invalidTx.length} invalid tx`);
  return lines.join('\n');
}

if (process.argv[1] && resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  if (process.argv.length !== 3) {
    console.error('usage: node robot_link_schema.mjs CAPTURE.jsonl');
    process.exit(2);
  }
  const result = validateCapture(process.argv[2]);
  console.log(formatSummary(result));
  process.exit(result.invalidTx.length || result.unansweredInvalid.length || result.badLines.length ? 1 : 0);
}
