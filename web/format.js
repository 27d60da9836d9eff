// Display formatting shared by the views. Pure functions, no DOM.

export const DASH = '—';

// Sensor flags that say what a value is, not that it is wrong (robot link § 5.10): a sensor with
// only these is trusted.
export const ADVISORY_FLAGS = new Set(['calibrated_on_robot']);

// The flags that make a sensor untrusted, from a list or a '|'-joined string.
export function untrustedFlags(flags) {
  const list = Array.isArray(flags) ? flags : String(flags || '').split('|');
  return list.filter((f) => f && !ADVISORY_FLAGS.has(f));
}

export function isNum(v) {
  return typeof v === 'number' && Number.isFinite(v);
}

export function fmtFixed(v, digits) {
  return isNum(v) ? v.toFixed(digits) : DASH;
}

// Site coordinates: centimetres are the useful precision for a 5 cm grid.
export function fmtMetres(v) {
  return fmtFixed(v, 2);
}

// Yaw in degrees, wrapped to (-180, 180] so the operator never sees 370°.
export function fmtYawDeg(rad) {
  if (!isNum(rad)) return DASH;
  // Round before wrapping, so -179.8° reads 180°, not -180°.
  let d = Math.round((rad * 180) / Math.PI);
  d = ((((d + 180) % 360) + 360) % 360) - 180;
  if (d === -180) d = 180;
  return `${d}°`;
}

// Gas readings span 0.05 %vol CH4 to several hundred ppm CO; keep about three significant
// digits without scientific notation.
export function fmtGasValue(v) {
  if (!isNum(v)) return DASH;
  const a = Math.abs(v);
  if (a >= 100) return v.toFixed(0);
  if (a >= 1) return v.toFixed(1);
  return v.toFixed(2);
}

// Configured limits are round numbers: show them as written (1, 1.5, 19.5, 1200), no padding.
export function fmtLimit(v) {
  return isNum(v) ? String(+v.toPrecision(4)) : DASH;
}

export function fmtGas(v, unit) {
  const s = fmtGasValue(v);
  return unit && s !== DASH ? `${s} ${unit}` : s;
}

export function fmtLatLon(lat, lon) {
  if (!isNum(lat) || !isNum(lon)) return DASH;
  return `${lat.toFixed(6)}, ${lon.toFixed(6)}`;
}

// "33UUS6860237012" as printed on maps: "33U US 68602 37012".
export function fmtMgrs(mgrs) {
  if (typeof mgrs !== 'string' || mgrs === '') return DASH;
  const m = /^(\d{0,2}[A-Z])([A-Z]{2})(\d*)$/.exec(mgrs);
  if (!m) return mgrs;
  const half = m[3].length / 2;
  return [m[1], m[2], m[3].slice(0, half), m[3].slice(half)].filter(Boolean).join(' ');
}

function pad2(n) {
  return n < 10 ? `0${n}` : `${n}`;
}

// Local wall-clock HH:MM:SS (24 h, no locale surprises); the full UTC string goes in a tooltip.
export function fmtClock(ms) {
  if (!isNum(ms)) return DASH;
  const d = new Date(ms);
  return `${pad2(d.getHours())}:${pad2(d.getMinutes())}:${pad2(d.getSeconds())}`;
}

export function fmtAge(seconds) {
  if (!isNum(seconds)) return DASH;
  const s = Math.max(0, seconds);
  if (s < 1) return 'now';
  if (s < 120) return `${Math.floor(s)} s ago`;
  if (s < 7200) return `${Math.floor(s / 60)} min ago`;
  if (s < 172800) return `${Math.floor(s / 3600)} h ago`;
  return `${Math.floor(s / 86400)} d ago`;
}

export function fmtUptime(seconds) {
  if (!isNum(seconds) || seconds < 0) return DASH;
  const t = Math.floor(seconds);
  const d = Math.floor(t / 86400);
  const h = Math.floor((t % 86400) / 3600);
  const m = Math.floor((t % 3600) / 60);
  const s = t % 60;
  const hms = `${h}:${pad2(m)}:${pad2(s)}`;
  return d > 0 ? `${d} d ${hms}` : hms;
}

export function fmtCount(v) {
  return isNum(v) ? String(Math.round(v)) : DASH;
}

// Scale-bar labels: "50 cm", "2 m", "1 km".
export function fmtDistance(m) {
  if (m < 1) return `${Math.round(m * 100)} cm`;
  if (m < 1000) return `${+m.toPrecision(3)} m`;
  return `${+(m / 1000).toPrecision(3)} km`;
}

// ISO 8601 → epoch ms, or NaN. Date.parse handles the protocol's "…T05:09:40.123Z" form.
export function parseTime(iso) {
  if (typeof iso !== 'string' || iso === '') return NaN;
  return Date.parse(iso);
}
