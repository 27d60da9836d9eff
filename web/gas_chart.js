// Gas time series of the selected robot as small multiples: one compact uPlot per gas, stacked,
// each with its own y scale in that gas's unit (CH4 in %vol next to O2 at 20.9 %vol on one axis
// hid the methane entirely) and the alarm thresholds from `hello.thresholds` as dashed lines.
// Time is the robot's clock: the window is the last GAS_WINDOW_S seconds ending at the robot's
// newest reading (see Store.applyGas).

import uPlot from './vendor/uPlot.esm.js';
import { GAS_WINDOW_S } from './store.js';
import { DASH, fmtGas, fmtLimit } from './format.js';
import { gasColour, levelColour } from './theme.js';
import { levelOf, thresholdLines } from './gas_levels.js';

const AXIS_FONT = '12px system-ui, "Segoe UI", Roboto, "DejaVu Sans", sans-serif';
const AXIS_STROKE = '#c4ccd4';
const GRID_STROKE = 'rgba(255, 255, 255, 0.08)';
const STALE_S = 10;      // a gas with no new reading for this long is marked in its heading
const NEAR_FRACTION = 0.5; // a higher threshold joins the y range once the data is half way to it

// One-line local time ticks; uPlot's default adds a date line that a small chart cannot fit.
function clockLabel(sec) {
  const d = new Date(sec * 1000);
  const p = (n) => String(n).padStart(2, '0');
  const hm = `${p(d.getHours())}:${p(d.getMinutes())}`;
  return d.getSeconds() === 0 ? hm : `${hm}:${p(d.getSeconds())}`;
}

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function setText(e, t) {
  if (e.textContent !== t) e.textContent = t;
}

// "A1 ≤ 19.5 · A2 ≥ 23.5 %vol": the limits in words, for lines that are off the plot and for
// anyone who cannot tell the line colours apart.
function limitsText(lines, unit) {
  if (!lines) return '';
  const parts = lines.map((l) => `${l.level} ${l.below ? '≤' : '≥'} ${fmtLimit(l.value)}`);
  return `${parts.join(' · ')}${unit ? ` ${unit}` : ''}`;
}

// y range: the data, the first alarm line (how far from alarm are we), any higher line the data
// is approaching, and for O2 both the deficiency and the enrichment line.
function yRange(lines, oxygen) {
  return (u, dmin, dmax) => {
    let lo = dmin;
    let hi = dmax;
    const take = (v) => {
      if (lo === null || v < lo) lo = v;
      if (hi === null || v > hi) hi = v;
    };
    if (lines) {
      lines.forEach((l, i) => {
        if (oxygen || i === 0 || (dmax !== null && dmax >= l.value * NEAR_FRACTION)) take(l.value);
      });
    }
    if (lo === null || hi === null) return [0, 1];
    if (!oxygen && lo > 0) lo = 0; // concentrations: keep zero in view
    const span = hi - lo || Math.max(Math.abs(hi), 1) * 0.1;
    return [lo === 0 ? 0 : lo - span * 0.08, hi + span * 0.1];
  };
}

const LABEL_GUTTER = 50; // CSS px right of the plot for the threshold labels

// Dashed threshold lines (under the data) and their level labels, in a gutter right of the plot so
// they never hide the newest readings; labels of close lines are pushed apart vertically.
function drawLines(u, lines, withLabels) {
  if (!lines) return;
  const ctx = u.ctx;
  const { left, top, width, height } = u.bbox;
  const dpr = uPlot.pxRatio;
  const sc = u.scales.y;
  const visible = [];
  for (const l of lines) {
    if (sc.min === null || l.value < sc.min || l.value > sc.max) continue;
    const y = Math.round(u.valToPos(l.value, 'y', true)) + 0.5;
    if (y >= top - 1 && y <= top + height + 1) visible.push({ l, y });
  }
  ctx.save();
  if (!withLabels) {
    ctx.lineWidth = 1.5 * dpr;
    ctx.setLineDash([6 * dpr, 4 * dpr]);
    for (const { l, y } of visible) {
      ctx.strokeStyle = levelColour(l.level);
      ctx.beginPath();
      ctx.moveTo(left, y);
      ctx.lineTo(left + width, y);
      ctx.stroke();
    }
    ctx.restore();
    return;
  }
  const h = 13 * dpr;
  ctx.font = `700 ${Math.round(11.5 * dpr)}px system-ui, "Segoe UI", Roboto, "DejaVu Sans", sans-serif`;
  ctx.textAlign = 'left';
  ctx.textBaseline = 'middle';
  // Bottom-up (higher values are higher up, smaller y); each label at least h above the last.
  visible.sort((p, q) => q.y - p.y);
  let floor = u.ctx.canvas.height - h / 2;
  for (const { l, y } of visible) {
    const ly = Math.max(h / 2, Math.min(y, floor));
    floor = ly - h;
    ctx.fillStyle = levelColour(l.level);
    ctx.fillText(l.below ? `${l.level} low` : l.level, left + width + 4 * dpr, ly);
  }
  ctx.restore();
}

export class GasChart {
  constructor(container, placeholderEl) {
    this.container = container;
    this.placeholderEl = placeholderEl;
    this.key = null;
    this.multiples = []; // { name, root, plotBox, plot, value, tag, stale, limits, lines }
    this.range = [0, GAS_WINDOW_S];
    this._ro = new ResizeObserver((entries) => {
      for (const e of entries) {
        const m = this.multiples.find((x) => x.plotBox === e.target);
        if (m && m.plot) m.plot.setSize(this._size(m.plotBox));
      }
    });
  }

  // gas: the store's { newest, series } for the robot, or undefined; thresholds: Map(gas → …);
  // nowMs: browser time, only compared with the series' browser receive times.
  show(robotId, gas, thresholds, nowMs) {
    const series = gas ? gas.series : new Map();
    const names = [...series.keys()].sort();
    const key = `${robotId}\u0000${names.map((n) => `${n}|${series.get(n).unit}`).join('\u0000')}`;
    if (key !== this.key) this._rebuild(key, names, series, thresholds);

    const empty = names.length === 0;
    this.placeholderEl.hidden = !empty;
    this.placeholderEl.textContent = robotId ? `No gas readings from ${robotId} yet` : 'Select a robot';

    const end = gas && Number.isFinite(gas.newest) ? gas.newest : nowMs / 1000;
    this.range = [end - GAS_WINDOW_S, end];
    for (const m of this.multiples) {
      const s = series.get(m.name);
      m.plot.setData([s.t, s.v]);
      const latest = Number.isFinite(s.latest) ? s.latest : null;
      setText(m.value, latest === null ? DASH : fmtGas(latest, s.unit));
      const level = levelOf(thresholds.get(m.name), latest, s.unit);
      m.tag.hidden = level === null;
      if (level !== null) {
        setText(m.tag, level);
        m.tag.dataset.level = level;
      }
      m.root.dataset.level = level || '';
      // Stalled sensor: judged by arrival time when known, else by lag behind the robot's other
      // gases (a snapshot-seeded value has no arrival time).
      let staleS = 0;
      if (s.recvMs > 0) staleS = (nowMs - s.recvMs) / 1000;
      else if (s.t.length && Number.isFinite(gas.newest)) staleS = gas.newest - s.t[s.t.length - 1];
      const stale = staleS > STALE_S;
      m.stale.hidden = !stale;
      if (stale) setText(m.stale, `no new reading for ${Math.floor(staleS)} s`);
    }
  }

  _size(box) {
    const r = box.getBoundingClientRect();
    return { width: Math.max(100, Math.floor(r.width)), height: Math.max(50, Math.floor(r.height)) };
  }

  _rebuild(key, names, series, thresholds) {
    this.key = key;
    for (const m of this.multiples) {
      this._ro.unobserve(m.plotBox);
      m.plot.destroy();
    }
    this.multiples = [];
    this.container.replaceChildren();

    names.forEach((name, i) => {
      const unit = series.get(name).unit || '';
      const th = thresholds.get(name);
      const lines = thresholdLines(th, unit);
      const last = i === names.length - 1;

      const root = el('div', 'gas-multiple');
      root.dataset.gas = name;
      const head = el('div', 'gm-head');
      const sw = el('span', 'swatch');
      sw.style.background = gasColour(name, i);
      const value = el('span', 'gm-value num');
      const tag = el('span', 'tag');
      tag.hidden = true;
      const stale = el('span', 'gm-stale');
      stale.hidden = true;
      const limits = el('span', 'gm-limits num', lines ? limitsText(lines, unit)
        : th ? limitsText(thresholdLines(th, th.unit), th.unit) : 'no alarm thresholds');
      head.append(sw, el('span', 'gas-name', name), value, tag, stale, limits);
      const plotBox = el('div', 'gm-plot');
      root.append(head, plotBox);
      this.container.append(root);

      const xAxis = {
        stroke: AXIS_STROKE, font: AXIS_FONT, space: 70, gap: 3,
        size: last ? 24 : 2,
        values: last ? (u, splits) => splits.map(clockLabel) : (u, splits) => splits.map(() => ''),
        grid: { stroke: GRID_STROKE, width: 1 },
        ticks: { show: last, stroke: GRID_STROKE, width: 1, size: 4 },
      };
      const plot = new uPlot({
        ...this._size(plotBox),
        scales: {
          x: { time: true, range: () => this.range },
          y: { range: yRange(lines, th ? th.oxygen : false) },
        },
        axes: [xAxis, {
          stroke: AXIS_STROKE, font: AXIS_FONT, size: 46, space: 18, gap: 3,
          grid: { stroke: GRID_STROKE, width: 1 },
          ticks: { stroke: GRID_STROKE, width: 1, size: 4 },
        }],
        series: [{}, {
          label: name,
          stroke: gasColour(name, i),
          width: 2,
          spanGaps: true,
          points: { show: false },
        }],
        legend: { show: false },
        cursor: { show: false },
        padding: [6, LABEL_GUTTER, last ? 0 : 2, 0],
        hooks: {
          // Lines under the data, labels over it.
          drawAxes: [(u) => drawLines(u, lines, false)],
          draw: [(u) => drawLines(u, lines, true)],
        },
      }, [[], []], plotBox);
      this._ro.observe(plotBox);
      this.multiples.push({ name, root, plotBox, plot, value, tag, stale, limits, lines });
    });
  }
}
