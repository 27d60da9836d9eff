// The Sensors view: every robot's gas sensors as the station judges them (calibration version
// and due date, last bump test, what is wrong with a flagged one), a form to record a bump test
// (operators), and a comparison of a sensor's stored readings with a reference instrument's log:
// the numbers (lag, bias, RMSE, correlation, drift) and both series on one plot.

import uPlot from './vendor/uPlot.esm.js';
import { api, apiPost } from './api.js';

// 'robot/sensor': robot ids have no '/', sensor ids may.
function splitChoice(value) {
  const at = value.indexOf('/');
  return at < 0 ? ['', ''] : [value.slice(0, at), value.slice(at + 1)];
}
import { DASH, isNum } from './format.js';

const REFRESH_MS = 2000;
const MAX_UPLOAD_BYTES = 60 * 1024; // the station takes request bodies of up to 64 KiB

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function day(iso) {
  return iso ? iso.slice(0, 10) : DASH;
}

function when(iso) {
  return iso ? iso.replace('T', ' ').slice(0, 16) : DASH;
}

function fmt(v, digits = 3) {
  return isNum(v) ? String(Math.round(v * 10 ** digits) / 10 ** digits) : DASH;
}

export class SensorsView {
  constructor(root, store, canOperate) {
    this.root = root;
    this.store = store;
    this.canOperate = canOperate;
    this.body = root.querySelector('#sensors-body');
    this.bumpSensor = root.querySelector('#bump-sensor');
    this.compareSensor = root.querySelector('#compare-sensor');
    this.timer = 0;
    this.chart = null;
    this.optionsKey = '';
    root.querySelector('#bump-panel').hidden = !canOperate;
    root.querySelector('#bump-form').addEventListener('submit', (e) => {
      e.preventDefault();
      this._recordBump();
    });
    root.querySelector('#compare-form').addEventListener('submit', (e) => {
      e.preventDefault();
      this._compare();
    });
  }

  show() {
    this.render();
    if (!this.timer) this.timer = setInterval(() => this.render(), REFRESH_MS);
  }

  hide() {
    clearInterval(this.timer);
    this.timer = 0;
  }

  _sensors() {
    const out = [];
    for (const r of this.store.sortedRobots()) {
      for (const s of r.sensors || []) out.push({ robot: r.id, latest: r.gas[s.gas], ...s });
    }
    return out;
  }

  render() {
    const sensors = this._sensors();
    const rows = [];
    for (const s of sensors) {
      const tr = el('tr');
      tr.dataset.robot = s.robot;
      tr.dataset.sensor = s.sensorId;
      tr.dataset.state = s.state;
      const flagged = s.flags.length > 0;
      const state = el('span', flagged ? 'sensor-tag flagged' : 'badge ok', flagged ? s.flags.join(', ') : 'OK');
      const cal = s.calibration
        ? `v${s.calibration.version} ${s.calibration.model}, ${s.calibration.by || '?'} ${day(s.calibration.at)}`
        : 'none';
      const bump = s.lastBump
        ? `${s.lastBump.passed ? 'passed' : 'FAILED'} ${when(s.lastBump.at)}` +
          (isNum(s.lastBump.response) ? ` (${s.lastBump.response} of ${s.lastBump.applied})` : '')
        : 'never';
      const bumpDue = s.bumpBeforeNextMission ? 'before next mission' : day(s.bumpDue);
      const latest = s.latest ? `${fmt(s.latest.value)} ${s.latest.unit}` : DASH;
      const cells = [s.robot, s.sensorId, s.gas, null, cal, day(s.calibrationDue), bump, bumpDue, latest];
      for (const c of cells) {
        const td = el('td');
        if (c === null) td.append(state);
        else td.textContent = c;
        tr.append(td);
      }
      if (s.lastBump && !s.lastBump.passed) tr.children[6].classList.add('flagged-text');
      rows.push(tr);
    }
    if (rows.length === 0) {
      const tr = el('tr');
      const td = el('td', 'sub', 'No sensor reported yet');
      td.colSpan = 9;
      tr.append(td);
      rows.push(tr);
    }
    this.body.replaceChildren(...rows);
    // Sensor choices, kept while the list is the same so a choice is not lost.
    const key = sensors.map((s) => `${s.robot}/${s.sensorId}`).join(',');
    if (key !== this.optionsKey) {
      this.optionsKey = key;
      for (const select of [this.bumpSensor, this.compareSensor]) {
        const was = select.value;
        select.replaceChildren(...sensors.map((s) => {
          const o = el('option', '', `${s.robot} / ${s.sensorId} (${s.gas})`);
          o.value = `${s.robot}/${s.sensorId}`;
          return o;
        }));
        if (was) select.value = was;
      }
    }
  }

  async _recordBump() {
    const status = this.root.querySelector('#bump-status');
    const [robot, sensor] = splitChoice(this.bumpSensor.value);
    if (!robot || !sensor) return;
    const body = {
      applied: Number(this.root.querySelector('#bump-applied').value),
      response: Number(this.root.querySelector('#bump-response').value),
      tolerance_pct: Number(this.root.querySelector('#bump-tolerance').value || 20),
    };
    status.textContent = 'Recording…';
    const r = await apiPost(`/api/sensors/${encodeURIComponent(robot)}/${encodeURIComponent(sensor)}/bump`, body);
    if (!r.ok) {
      status.textContent = r.message || `Not recorded (${r.status})`;
      status.dataset.state = 'error';
      return;
    }
    status.dataset.state = r.body.event.passed ? 'ok' : 'failed';
    status.textContent = r.body.event.passed
      ? `Passed (${body.response} of ${body.applied})`
      : `FAILED: ${body.response} of ${body.applied} is outside ${body.tolerance_pct} %; its readings are flagged`;
  }

  async _compare() {
    const status = this.root.querySelector('#compare-status');
    const file = this.root.querySelector('#compare-file').files[0];
    const [robot, sensor] = splitChoice(this.compareSensor.value);
    if (!file || !robot || !sensor) return;
    if (file.size > MAX_UPLOAD_BYTES) {
      status.textContent = `The log is ${Math.round(file.size / 1024)} KiB; the dashboard sends up to 60 KiB `
        + '(canary-calibrate compare takes any size)';
      status.dataset.state = 'error';
      return;
    }
    status.textContent = 'Comparing…';
    status.dataset.state = '';
    const lag = Number(this.root.querySelector('#compare-lag').value || 120);
    // The file as it is (CSV), not wrapped in JSON: escaping would grow it past the limit.
    const r = await api(
      `/api/sensors/${encodeURIComponent(robot)}/${encodeURIComponent(sensor)}/compare?max_lag_s=${lag}`,
      { method: 'POST', text: await file.text(), contentType: 'text/csv', timeoutMs: 30000 });
    const result = this.root.querySelector('#compare-result');
    if (!r.ok) {
      status.textContent = r.message || `No comparison (${r.status})`;
      status.dataset.state = 'error';
      result.hidden = true;
      return;
    }
    const c = r.body;
    status.textContent = `${c.pairs} pairs over ${fmt(c.span_s / 60, 1)} min`;
    status.dataset.state = 'ok';
    const items = [
      ['Lag', `${fmt(c.lag_s, 1)} s`, 'the sensor reads what the reference read this long before'],
      ['Bias', `${fmt(c.bias)} ${c.unit}`, 'mean of sensor − reference'],
      ['RMSE', `${fmt(c.rmse)} ${c.unit} (${fmt(c.rmse_at_zero_lag)} without the lag)`, ''],
      ['Correlation', fmt(c.correlation), "Pearson's r at the lag"],
      ['Drift', `${fmt(c.drift_per_hour)} ${c.unit}/h (${fmt(c.drift_over_span)} over the log)`,
        'slope of sensor − reference over time'],
    ];
    result.replaceChildren();
    for (const [k, v, title] of items) {
      const dt = el('dt', '', k);
      const dd = el('dd', '', v);
      dd.dataset.metric = k.toLowerCase();
      if (title) dd.title = title;
      result.append(dt, dd);
    }
    result.hidden = false;
    this._plot(c);
  }

  _plot(c) {
    const t = c.series.map((p) => p[0]);
    const sensor = c.series.map((p) => p[1]);
    const reference = c.series.map((p) => p[2]);
    const box = this.root.querySelector('#compare-chart');
    if (this.chart) this.chart.destroy();
    const width = Math.max(320, box.clientWidth || 800);
    this.chart = new uPlot({
      width,
      height: 260,
      series: [
        {},
        { label: `${c.robot}/${c.sensor_id}`, stroke: '#4fc3f7', width: 1.5 },
        { label: `reference (${fmt(c.lag_s, 1)} s earlier)`, stroke: '#ffb300', width: 1.5 },
      ],
      axes: [
        { stroke: '#c4ccd4', grid: { stroke: 'rgba(255,255,255,0.08)' } },
        { stroke: '#c4ccd4', grid: { stroke: 'rgba(255,255,255,0.08)' }, label: c.unit },
      ],
    }, [t, sensor, reference], box);
    box.dataset.points = String(t.length);
  }
}
