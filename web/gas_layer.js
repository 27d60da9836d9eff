// The gas distribution map of one gas over the site map (GET /api/gasmaps/GAS): its mean,
// variance or confidence as a heat layer, faded where the map has little confidence (the
// kernels reached few readings), with the suspected sources marked and a legend in the gas's
// unit with its alarm levels. Fetched every few seconds while a gas is chosen.
import { api } from './api.js';
import { fmtGas, fmtMgrs } from './format.js';

// Colour stops from low to high (a perceptually even ramp, dark blue to yellow), then the
// alarm colours above A1 so a hazard never looks like the background.
const RAMP = [[13, 8, 135], [84, 2, 163], [139, 10, 165], [185, 50, 137], [219, 92, 104],
  [244, 136, 73], [254, 188, 43], [240, 249, 33]];
const REFRESH_MS = 4000;

function rampColour(t) {
  const x = Math.min(1, Math.max(0, t)) * (RAMP.length - 1);
  const i = Math.min(RAMP.length - 2, Math.floor(x));
  const f = x - i;
  return RAMP[i].map((c, k) => Math.round(c + (RAMP[i + 1][k] - c) * f));
}

export class GasLayer {
  // select: <select> of gases; fieldSelect: <select> of mean|variance|confidence;
  // legend: the element the legend goes in; onChange(): redraw the map.
  constructor({ select, fieldSelect, legend, onChange }) {
    this.select = select;
    this.fieldSelect = fieldSelect;
    this.legend = legend;
    this.onChange = onChange || (() => {});
    this.gas = '';
    this.field = 'mean';
    this.data = null;
    this.image = null;
    this.range = [0, 1];
    this._timer = 0;
    select.addEventListener('change', () => this.setGas(select.value));
    fieldSelect.addEventListener('change', () => {
      this.field = fieldSelect.value;
      this._build();
      this.onChange();
    });
    this.refreshList();
    setInterval(() => this.refreshList(), 10000);
  }

  // The gases the station has mapped, as options (keeping the choice).
  async refreshList() {
    const r = await api('/api/gasmaps');
    if (!r.ok || !r.body || !Array.isArray(r.body.gases)) return;
    const have = new Set([...this.select.options].map((o) => o.value));
    for (const g of r.body.gases) {
      if (typeof g.gas !== 'string' || have.has(g.gas)) continue;
      const o = document.createElement('option');
      o.value = g.gas;
      o.textContent = `${g.gas} (${g.unit})`;
      this.select.append(o);
    }
    this.select.dataset.gases = String(r.body.gases.length);
  }

  async setGas(gas) {
    this.gas = gas;
    this.data = null;
    this.image = null;
    clearTimeout(this._timer);
    this.fieldSelect.hidden = !gas;
    this._renderLegend();
    this.onChange();
    if (gas) await this.refresh();
  }

  async refresh() {
    clearTimeout(this._timer);
    const gas = this.gas;
    if (!gas) return;
    const r = await api(`/api/gasmaps/${encodeURIComponent(gas)}`);
    if (gas !== this.gas) return;  // Changed while waiting.
    if (r.ok && r.body && (!this.data || r.body.version !== this.data.version)) {
      this.data = r.body;
      this._build();
      this.onChange();
    }
    this._timer = setTimeout(() => this.refresh(), REFRESH_MS);
  }

  // The chosen field as an image, one pixel per cell, top row = highest y.
  _build() {
    const d = this.data;
    if (!d || !(d.width > 0) || !(d.height > 0)) {
      this.image = null;
      return;
    }
    const values = d[this.field] || d.mean;
    let hi = 0;
    for (const v of values) if (v > hi) hi = v;
    let lo = this.field === 'confidence' ? 0 : Math.min(d.background_mean ?? 0, hi);
    if (this.field === 'mean' && d.thresholds && d.thresholds.direction === 'rising') {
      hi = Math.max(hi, d.thresholds.a2);  // The A2 level always fits on the scale.
      lo = 0;
    }
    if (this.field === 'variance') lo = 0;
    if (this.field === 'confidence') hi = 1;
    this.range = [lo, hi > lo ? hi : lo + 1];
    const c = document.createElement('canvas');
    c.width = d.width;
    c.height = d.height;
    const ctx = c.getContext('2d');
    const img = ctx.createImageData(d.width, d.height);
    const span = this.range[1] - this.range[0];
    for (let row = 0; row < d.height; row++) {
      for (let col = 0; col < d.width; col++) {
        const k = row * d.width + col;
        const [r, g, b] = rampColour((values[k] - this.range[0]) / span);
        const o = ((d.height - 1 - row) * d.width + col) * 4;
        img.data[o] = r;
        img.data[o + 1] = g;
        img.data[o + 2] = b;
        // Faded where the kernels reached few readings: the map is guessing there.
        const conf = this.field === 'confidence' ? 1 : d.confidence[k];
        img.data[o + 3] = Math.round(200 * conf);
      }
    }
    ctx.putImageData(img, 0, 0);
    this.image = c;
    this._renderLegend();
  }

  // Draws under the vector layers; worldToScreen(x, y) -> [sx, sy] in CSS pixels.
  draw(ctx, worldToScreen) {
    const d = this.data;
    if (!this.gas || !d || !this.image) return;
    const [x0, y0] = worldToScreen(d.origin_x_m, d.origin_y_m + d.height * d.cell_size_m);
    const [x1, y1] = worldToScreen(d.origin_x_m + d.width * d.cell_size_m, d.origin_y_m);
    ctx.save();
    ctx.imageSmoothingEnabled = true;
    ctx.drawImage(this.image, x0, y0, x1 - x0, y1 - y0);
    ctx.restore();
    const sources = (d.suspected_sources && d.suspected_sources.mean) || [];
    // A white crosshair with a dark halo: not an alarm colour, visible on any heat.
    ctx.save();
    sources.forEach((s, i) => {
      const [sx, sy] = worldToScreen(s.x_m, s.y_m);
      const path = () => {
        ctx.beginPath();
        ctx.arc(sx, sy, 10, 0, 2 * Math.PI);
        ctx.moveTo(sx - 15, sy);
        ctx.lineTo(sx + 15, sy);
        ctx.moveTo(sx, sy - 15);
        ctx.lineTo(sx, sy + 15);
      };
      ctx.strokeStyle = 'rgba(0, 0, 0, 0.8)';
      ctx.lineWidth = 5;
      path();
      ctx.stroke();
      ctx.strokeStyle = '#ffffff';
      ctx.lineWidth = 2;
      path();
      ctx.stroke();
      ctx.font = '600 12px system-ui, sans-serif';
      ctx.lineWidth = 3;
      ctx.strokeStyle = 'rgba(0, 0, 0, 0.8)';
      const label = i === 0 ? 'suspected source' : `source ${i + 1}`;
      ctx.strokeText(label, sx + 14, sy - 11);
      ctx.fillStyle = '#ffffff';
      ctx.fillText(label, sx + 14, sy - 11);
    });
    ctx.restore();
  }

  _renderLegend() {
    const el = this.legend;
    el.replaceChildren();
    el.hidden = !this.gas || !this.data;
    const d = this.data;
    if (el.hidden) return;
    const title = document.createElement('div');
    title.className = 'gl-title';
    const what = { mean: 'mean', variance: 'variance', confidence: 'confidence' }[this.field];
    title.textContent = `${d.gas} ${what} · Kernel DM+V σ ${d.kernel_width_m} m · ${d.readings} readings`;
    const bar = document.createElement('div');
    bar.className = 'gl-bar';
    bar.style.background = `linear-gradient(to right, ${RAMP.map((c) => `rgb(${c.join(',')})`).join(',')})`;
    const [lo, hi] = this.range;
    const unit = this.field === 'variance' ? `(${d.unit})²` : this.field === 'confidence' ? '' : d.unit;
    const ticks = document.createElement('div');
    ticks.className = 'gl-ticks';
    const tick = (v, label, cls = '') => {
      if (!(v >= lo && v <= hi)) return;
      const t = document.createElement('span');
      t.className = `gl-tick ${cls}`;
      t.style.left = `${(100 * (v - lo)) / (hi - lo)}%`;
      t.textContent = label;
      ticks.append(t);
    };
    tick(lo, fmtGas(lo, unit));
    tick(hi, fmtGas(hi, unit));
    if (this.field === 'mean' && d.thresholds && d.thresholds.direction === 'rising') {
      tick(d.thresholds.a1, 'A1', 'lvl-a1');
      tick(d.thresholds.a2, 'A2', 'lvl-a2');
    }
    el.append(title, bar, ticks);
    // Flagged sensors' readings are in the map like any other (hiding them could hide gas);
    // the operator is told how much of it rests on them.
    const flagged = d.flagged_readings || 0;
    if (flagged > 0) {
      const warn = document.createElement('div');
      warn.className = 'gl-flagged';
      warn.dataset.flaggedReadings = String(flagged);
      const pct = d.readings > 0 ? (100 * flagged) / d.readings : 0;
      warn.textContent = `⚠ ${flagged} of ${d.readings} readings (${pct < 1 ? pct.toFixed(1) : Math.round(pct)} %) `
        + 'from flagged sensors: see the Sensors tab';
      el.append(warn);
    }
    const sources = (d.suspected_sources && d.suspected_sources.mean) || [];
    const src = document.createElement('div');
    src.className = 'gl-sources';
    src.dataset.sources = String(sources.length);
    src.textContent = sources.length
      ? `Suspected source: ${fmtGas(sources[0].value, d.unit)} at ${sources[0].x_m.toFixed(1)}, `
        + `${sources[0].y_m.toFixed(1)} m, MGRS ${fmtMgrs(sources[0].mgrs)}`
        + (sources.length > 1 ? ` (+${sources.length - 1} more)` : '')
      : 'No suspected source (no peak at half the A1 level)';
    el.append(src);
  }
}
