// Alarm thresholds from `hello.thresholds` and the level a reading is at, mirroring the station's
// rules (mapping/gas/gas_alarm_rules.cc) without hysteresis: this is a display of where a value
// stands, the station alone raises alarms. Pure functions, no DOM.

import { isNum } from './format.js';

// Concentration units the station converts between (ConvertConcentration).
const PPM_PER = { ppm: 1, ppb: 1e-3, '%vol': 1e4 };
// Lower explosive limits in %vol, for readings in %LEL: the station's table
// (LowerExplosiveLimitPercentVol in mapping/gas/gas_alarm_rules.cc).
const LEL_PERCENT_VOL = { CH4: 5.0, H2: 4.0, C3H8: 2.1, CO: 12.5 };

// value in `from` → `to`, or null when either unit is unknown. %LEL only with `gas` (its lower
// explosive limit), as the station's ConvertGasConcentration.
export function convertConcentration(value, from, to, gas) {
  if (from === to) return value;
  if (from === '%LEL' || to === '%LEL') {
    const lel = LEL_PERCENT_VOL[gas];
    if (!lel) return null;
    if (from === '%LEL') return convertConcentration((value / 100) * lel, '%vol', to);
    const vol = convertConcentration(value, from, '%vol');
    return vol === null ? null : (vol / lel) * 100;
  }
  const f = PPM_PER[from];
  const t = PPM_PER[to];
  return f && t ? (value * f) / t : null;
}

// hello.thresholds → Map(gas → { gas, unit, oxygen, a1, a2, idlh }); malformed entries are skipped.
export function cleanThresholds(list) {
  const out = new Map();
  if (!Array.isArray(list)) return out;
  for (const t of list) {
    if (!t || typeof t !== 'object' || typeof t.gas !== 'string' || !t.gas) continue;
    if (!isNum(t.a1) || !isNum(t.a2)) continue;
    out.set(t.gas, {
      gas: t.gas,
      unit: typeof t.unit === 'string' ? t.unit : '',
      oxygen: t.direction === 'o2',
      a1: t.a1,
      a2: t.a2,
      idlh: isNum(t.idlh) ? t.idlh : null,
    });
  }
  return out;
}

// Threshold lines in `unit`, least severe first: [{ level, value, below }]. `below` marks a
// deficiency limit (O2 A1: the alarm is under the line). Null when the units cannot be converted.
export function thresholdLines(th, unit) {
  if (!th) return null;
  const u = unit || th.unit;
  const conv = (v) => convertConcentration(v, th.unit, u, th.gas);
  if (conv(th.a1) === null) return null;
  const lines = [
    { level: 'A1', value: conv(th.a1), below: th.oxygen },
    { level: 'A2', value: conv(th.a2), below: false },
  ];
  if (th.idlh !== null) lines.push({ level: 'IDLH', value: conv(th.idlh), below: false });
  return lines;
}

// The level `value` (in `unit`) is at: 'IDLH', 'A2', 'A1' or null.
export function levelOf(th, value, unit) {
  if (!th || !isNum(value)) return null;
  const v = convertConcentration(value, unit || th.unit, th.unit, th.gas);
  if (v === null) return null;
  if (th.oxygen) {
    if (v >= th.a2) return 'A2'; // enrichment
    if (v <= th.a1) return 'A1'; // deficiency
    return null;
  }
  if (th.idlh !== null && v >= th.idlh) return 'IDLH';
  if (v >= th.a2) return 'A2';
  if (v >= th.a1) return 'A1';
  return null;
}
