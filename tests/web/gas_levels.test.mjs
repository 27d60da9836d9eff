// web/gas_levels.js under node: the thresholds the dashboard takes from `hello.thresholds` and the
// level it shows for a reading. The station alone raises alarms, but a chart that tags 25 ppm H2S
// as fine, or a falling O2 as safe, misleads the crew, so the rules must be the station's
// (mapping/gas/gas_alarm_rules.cc: GasAlarmTracker::LevelFor from no level, i.e. without hysteresis).
//   node --test tests/web/gas_levels.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { cleanThresholds, convertConcentration, levelOf, thresholdLines } from '../../web/gas_levels.js';

// The station's defaults (DefaultGasThresholds in gas_alarm_rules.cc), as hello sends them.
const HELLO_THRESHOLDS = [
  { gas: 'CH4', unit: '%vol', direction: 'rising', a1: 1.0, a2: 1.5, idlh: null },
  { gas: 'O2', unit: '%vol', direction: 'o2', a1: 19.5, a2: 23.5, idlh: null },
  { gas: 'CO', unit: 'ppm', direction: 'rising', a1: 35, a2: 70, idlh: 1200 },
  { gas: 'H2S', unit: 'ppm', direction: 'rising', a1: 10, a2: 20, idlh: 100 },
];
const TH = cleanThresholds(HELLO_THRESHOLDS);

test('hello thresholds become one entry per gas, O2 marked as the falling gas', () => {
  assert.deepEqual([...TH.keys()], ['CH4', 'O2', 'CO', 'H2S']);
  assert.deepEqual(TH.get('CH4'), { gas: 'CH4', unit: '%vol', oxygen: false, a1: 1, a2: 1.5, idlh: null });
  assert.deepEqual(TH.get('O2'), { gas: 'O2', unit: '%vol', oxygen: true, a1: 19.5, a2: 23.5, idlh: null });
  assert.deepEqual(TH.get('CO'), { gas: 'CO', unit: 'ppm', oxygen: false, a1: 35, a2: 70, idlh: 1200 });
});

test('malformed threshold entries are skipped, the good ones kept', () => {
  const th = cleanThresholds([
    null, 'CH4', 42, [],
    { unit: 'ppm', a1: 1, a2: 2 },                        // no gas
    { gas: '', unit: 'ppm', a1: 1, a2: 2 },               // empty gas
    { gas: 7, unit: 'ppm', a1: 1, a2: 2 },                // gas not a string
    { gas: 'NO2', unit: 'ppm', a1: '3', a2: 6 },          // a1 a string
    { gas: 'SO2', unit: 'ppm', a1: 2 },                   // no a2
    { gas: 'CO2', unit: '%vol', a1: 0.5, a2: null },      // a2 null
    { gas: 'H2', unit: 'ppm', a1: NaN, a2: 2 },           // a1 not finite
    { gas: 'H2S', unit: 'ppm', direction: 'rising', a1: 10, a2: 20, idlh: 100 },
  ]);
  assert.deepEqual([...th.keys()], ['H2S']);
  for (const bad of [undefined, null, {}, 'thresholds', { gas: 'CH4', a1: 1, a2: 2 }]) {
    assert.equal(cleanThresholds(bad).size, 0, JSON.stringify(bad));
  }
});

test('optional threshold fields fall back rather than spoil the entry', () => {
  const th = cleanThresholds([
    { gas: 'CO', a1: 35, a2: 70, idlh: '1200' },          // no unit, idlh a string
    { gas: 'O2', unit: 5, direction: 'O2', a1: 19.5, a2: 23.5 }, // unit not a string; only 'o2' is O2
    { gas: 'H2S', unit: 'ppm', direction: 'falling', a1: 10, a2: 20 },
  ]);
  assert.deepEqual(th.get('CO'), { gas: 'CO', unit: '', oxygen: false, a1: 35, a2: 70, idlh: null });
  assert.equal(th.get('O2').unit, '');
  assert.equal(th.get('O2').oxygen, false);
  // An unknown direction is not taken for O2's falling rule.
  assert.equal(th.get('H2S').oxygen, false);
});

test('concentrations convert between ppm, ppb and %vol as the station does', () => {
  // 1 %vol = 10 000 ppm, 1 ppm = 1000 ppb (ConvertConcentration).
  assert.equal(convertConcentration(1, '%vol', 'ppm'), 10000);
  assert.equal(convertConcentration(5000, 'ppm', '%vol'), 0.5);
  assert.equal(convertConcentration(2500, 'ppb', 'ppm'), 2.5);
  assert.equal(convertConcentration(2.5, 'ppm', 'ppb'), 2500);
  assert.ok(Math.abs(convertConcentration(19.5, '%vol', 'ppb') - 1.95e8) < 1e-6);
  assert.equal(convertConcentration(0, '%vol', 'ppm'), 0);
  // The same unit needs no table, even one it does not know.
  assert.equal(convertConcentration(30, '%LEL', '%LEL'), 30);
  assert.equal(convertConcentration(3, 'mg/m3', 'mg/m3'), 3);
  // Unknown units are not guessed at.
  assert.equal(convertConcentration(3, 'mg/m3', 'ppm'), null);
  assert.equal(convertConcentration(3, 'ppm', 'mg/m3'), null);
  assert.equal(convertConcentration(3, '', 'ppm'), null);
  assert.equal(convertConcentration(3, 'PPM', 'ppm'), null);
});

test('a rising gas is at A1, A2 and IDLH from each threshold up, inclusive', () => {
  const h2s = TH.get('H2S');
  const cases = [
    [0, null], [9.99, null], [10, 'A1'], [19.99, 'A1'], [20, 'A2'], [99.9, 'A2'], [100, 'IDLH'], [5000, 'IDLH'],
    [-1, null],
  ];
  for (const [v, want] of cases) assert.equal(levelOf(h2s, v, 'ppm'), want, `H2S ${v} ppm`);
  // Without an IDLH the top level is A2, however high.
  const ch4 = TH.get('CH4');
  assert.equal(levelOf(ch4, 0.99, '%vol'), null);
  assert.equal(levelOf(ch4, 1.0, '%vol'), 'A1');
  assert.equal(levelOf(ch4, 1.5, '%vol'), 'A2');
  assert.equal(levelOf(ch4, 100, '%vol'), 'A2');
});

test('O2 alarms when it falls to A1 and when it rises to A2, normal air in between', () => {
  const o2 = TH.get('O2');
  const cases = [
    [20.9, null], [19.6, null], [23.4, null],
    [19.5, 'A1'], [19.4, 'A1'], [16, 'A1'], [0, 'A1'], // deficiency: at or below a1
    [23.5, 'A2'], [25, 'A2'], [100, 'A2'],             // enrichment: at or above a2
  ];
  for (const [v, want] of cases) assert.equal(levelOf(o2, v, '%vol'), want, `O2 ${v} %vol`);
  // A falling gas never reads as IDLH: there is no "more" O2 hazard above enrichment.
  assert.equal(levelOf({ ...o2, idlh: 30 }, 35, '%vol'), 'A2');
  assert.equal(levelOf({ ...o2, idlh: 30 }, 5, '%vol'), 'A1');
});

test('readings in another unit are judged after conversion', () => {
  // 195 000 ppm is 19.5 %vol: O2 deficiency; 209 000 ppm (20.9 %vol) is normal air.
  assert.equal(levelOf(TH.get('O2'), 195000, 'ppm'), 'A1');
  assert.equal(levelOf(TH.get('O2'), 209000, 'ppm'), null);
  // 15 000 ppm CH4 is 1.5 %vol: A2.
  assert.equal(levelOf(TH.get('CH4'), 15000, 'ppm'), 'A2');
  assert.equal(levelOf(TH.get('CH4'), 9999, 'ppm'), null);
  // 20 000 ppb H2S is 20 ppm: A2. 0.01 %vol CO is 100 ppm: A2.
  assert.equal(levelOf(TH.get('H2S'), 20000, 'ppb'), 'A2');
  assert.equal(levelOf(TH.get('CO'), 0.01, '%vol'), 'A2');
  // No unit given: the thresholds' own.
  assert.equal(levelOf(TH.get('CO'), 70), 'A2');
  assert.equal(levelOf(TH.get('CO'), 70, ''), 'A2');
});

test('no level for bad input: no thresholds, no number, or a unit that cannot be compared', () => {
  const co = TH.get('CO');
  for (const v of [null, undefined, NaN, Infinity, '1500', {}]) assert.equal(levelOf(co, v, 'ppm'), null, String(v));
  assert.equal(levelOf(undefined, 1500, 'ppm'), null);
  assert.equal(levelOf(null, 1500, 'ppm'), null);
  // The chart asks with thresholds.get(gas) for a gas the station has none for.
  assert.equal(levelOf(TH.get('NH3'), 1500, 'ppm'), null);
  assert.equal(levelOf(co, 1500, 'mg/m3'), null);
});

// The station judges a reading with ConvertGasConcentration (server/app/station.cc, HandleGas),
// which also converts %LEL for gases with a known lower explosive limit (docs/robot-link.md: CH4
// 5.0 %vol). A methane detector reporting 31 %LEL (1.55 %vol) gets an A2 alarm from the station.
test('a CH4 reading in %LEL is judged as the station judges it', () => {
  const ch4 = TH.get('CH4');
  assert.equal(levelOf(ch4, 31, '%LEL'), 'A2');
  assert.equal(levelOf(ch4, 20, '%LEL'), 'A1');
  assert.equal(levelOf(ch4, 10, '%LEL'), null);
  const lines = thresholdLines(ch4, '%LEL');
  assert.ok(lines, 'threshold lines in %LEL');
  for (const [i, want] of [20, 30].entries()) assert.ok(Math.abs(lines[i].value - want) < 1e-9, `${lines[i].value}`);
});

test('threshold lines come least severe first, O2 deficiency marked as below its line', () => {
  assert.deepEqual(thresholdLines(TH.get('O2')), [
    { level: 'A1', value: 19.5, below: true },
    { level: 'A2', value: 23.5, below: false },
  ]);
  assert.deepEqual(thresholdLines(TH.get('CH4'), '%vol'), [
    { level: 'A1', value: 1, below: false },
    { level: 'A2', value: 1.5, below: false },
  ]);
  assert.deepEqual(thresholdLines(TH.get('H2S'), 'ppm'), [
    { level: 'A1', value: 10, below: false },
    { level: 'A2', value: 20, below: false },
    { level: 'IDLH', value: 100, below: false },
  ]);
});

test('threshold lines are drawn in the series unit, or not at all', () => {
  // A robot reporting CO in ppb: the lines must sit at 35 000 / 70 000 / 1 200 000 ppb.
  assert.deepEqual(thresholdLines(TH.get('CO'), 'ppb').map((l) => l.value), [35000, 70000, 1200000]);
  assert.deepEqual(thresholdLines(TH.get('CH4'), 'ppm').map((l) => l.value), [10000, 15000]);
  // Unknown unit: no lines rather than lines at the wrong height.
  assert.equal(thresholdLines(TH.get('CO'), 'mg/m3'), null);
  assert.equal(thresholdLines(undefined, 'ppm'), null);
  assert.equal(thresholdLines(null), null);
});
