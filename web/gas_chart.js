// Gas time series of the selected robot (last GAS_WINDOW_S seconds), one uPlot series per gas and
// one y scale per unit, since %vol CH4 and ppm H2S differ by orders of magnitude.

import uPlot from './vendor/uPlot.esm.js';
import { GAS_WINDOW_S } from './store.js';
import { DASH, fmtGas } from './format.js';
import { gasColour } from './theme.js';

const AXIS_FONT = '13px system-ui, "Segoe UI", Roboto, "DejaVu Sans", sans-serif';
const AXIS_STROKE = '#c4ccd4';
const GRID_STROKE = 'rgba(255, 255, 255, 0.08)';

// uPlot wants one shared x array; readings of different gases arrive at different times, so
// merge their timestamps and leave nulls where a gas has no sample (spanGaps joins them).
function align(names, perGas) {
  const xs = [];
  for (const n of names) for (const t of perGas.get(n).t) xs.push(t);
  xs.sort((a, b) => a - b);
  let w = 0;
  for (let i = 0; i < xs.length; i++) if (i === 0 || xs[i] !== xs[w - 1]) xs[w++] = xs[i];
  xs.length = w;
  const data = [xs];
  for (const n of names) {
    const s = perGas.get(n);
    const ys = new Array(xs.length).fill(null);
    let j = 0;
    for (let i = 0; i < s.t.length; i++) {
      while (xs[j] < s.t[i]) j++;
      ys[j] = s.v[i];
    }
    data.push(ys);
  }
  return data;
}

// One-line local time ticks; uPlot's default adds a date line that a small chart cannot fit.
function clockLabel(sec) {
  const d = new Date(sec * 1000);
  const p = (n) => String(n).padStart(2, '0');
  const hm = `${p(d.getHours())}:${p(d.getMinutes())}`;
  return d.getSeconds() === 0 ? hm : `${hm}:${p(d.getSeconds())}`;
}

export class GasChart {
  constructor(container, legendEl, placeholderEl) {
    this.container = container;
    this.legendEl = legendEl;
    this.placeholderEl = placeholderEl;
    this.plot = null;
    this.key = null;
    this.nowS = Date.now() / 1000;
    this._legend = new Map(); // gas → value span
    new ResizeObserver(() => {
      if (this.plot) this.plot.setSize(this._size());
    }).observe(container);
  }

  // perGas: Map(gas → { unit, t, v }) or undefined; nowS: browser time in seconds.
  show(robotId, perGas, nowS) {
    this.nowS = nowS;
    const names = perGas ? [...perGas.keys()].sort() : [];
    const key = `${robotId}\u0000${names.map((n) => `${n}|${perGas.get(n).unit}`).join('\u0000')}`;
    if (key !== this.key) this._rebuild(key, names, perGas);

    const empty = names.length === 0;
    this.placeholderEl.hidden = !empty;
    this.placeholderEl.textContent = robotId ? `No gas readings from ${robotId} yet` : 'Select a robot';
    this.plot.setData(empty ? [[]] : align(names, perGas));

    for (const n of names) {
      const s = perGas.get(n);
      const span = this._legend.get(n);
      const text = s.v.length ? fmtGas(s.v[s.v.length - 1], s.unit) : DASH;
      if (span.textContent !== text) span.textContent = text;
    }
  }

  _size() {
    const r = this.container.getBoundingClientRect();
    return { width: Math.max(100, Math.floor(r.width)), height: Math.max(60, Math.floor(r.height)) };
  }

  _rebuild(key, names, perGas) {
    this.key = key;
    if (this.plot) this.plot.destroy();

    const units = [];
    for (const n of names) {
      const u = perGas.get(n).unit || '';
      if (!units.includes(u)) units.push(u);
    }
    const scales = {
      // Wall-clock window ending now: the line visibly stops if readings stop.
      x: { time: true, range: () => [this.nowS - GAS_WINDOW_S, this.nowS] },
    };
    const axes = [{
      stroke: AXIS_STROKE, font: AXIS_FONT, size: 30, space: 70,
      values: (u, splits) => splits.map(clockLabel),
      grid: { stroke: GRID_STROKE, width: 1 }, ticks: { stroke: GRID_STROKE, width: 1 },
    }];
    units.forEach((u, i) => {
      scales[`u:${u}`] = { auto: true };
      axes.push({
        scale: `u:${u}`,
        side: i % 2 === 0 ? 3 : 1, // alternate left/right
        label: u || 'value',
        labelFont: AXIS_FONT,
        labelSize: 18,
        stroke: AXIS_STROKE,
        font: AXIS_FONT,
        size: 52,
        grid: { show: i === 0, stroke: GRID_STROKE, width: 1 },
        ticks: { stroke: GRID_STROKE, width: 1 },
      });
    });
    const series = [{}];
    names.forEach((n, i) => {
      series.push({
        label: n,
        scale: `u:${perGas.get(n).unit || ''}`,
        stroke: gasColour(n, i),
        width: 2,
        spanGaps: true,
        points: { show: false },
      });
    });

    this.plot = new uPlot({
      ...this._size(),
      scales,
      axes,
      series,
      legend: { show: false }, // own legend below: fixed height, shows the latest value
      cursor: { show: false },
      padding: [8, 8, 0, 0],
    }, [[]], this.container);

    this._legend.clear();
    this.legendEl.replaceChildren();
    names.forEach((n, i) => {
      const item = document.createElement('span');
      item.className = 'legend-item';
      item.dataset.gas = n;
      const sw = document.createElement('span');
      sw.className = 'swatch';
      sw.style.background = gasColour(n, i);
      const name = document.createElement('span');
      name.className = 'gas-name';
      name.textContent = n;
      const val = document.createElement('span');
      val.className = 'num';
      item.append(sw, name, val);
      this.legendEl.append(item);
      this._legend.set(n, val);
    });
  }
}
