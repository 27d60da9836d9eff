// The alarm history with filters (GET /api/alarms): gas, level, state, robot and a time range,
// newest first, the first 200 matches in a table like the live list; the same filters go to the
// export buttons, so what is exported is what is shown (and everything past the first page).
import { api } from './api.js';
import { cleanAlarm } from './store.js';

const PAGE = 200;

export class AlarmHistory {
  // form: the filter <form>; list: an AlarmList for the rows; countEl: "N match";
  // exportLinks: the <a> export buttons; exportWhat: their label; gases(): the known gas names.
  constructor({ details, form, list, countEl, exportLinks, exportWhat, gases }) {
    this.details = details;
    this.form = form;
    this.list = list;
    this.countEl = countEl;
    this.exportLinks = exportLinks;
    this.exportWhat = exportWhat;
    this.gases = gases;
    this._seq = 0;
    form.addEventListener('change', () => this.refresh());
    form.addEventListener('submit', (e) => {
      e.preventDefault();
      this.refresh();
    });
    details.addEventListener('toggle', () => {
      if (details.open) {
        this._fillGases();
        this.refresh();
      }
    });
  }

  // The query string of the filters (ISO 8601 UTC times, as the station wants).
  query() {
    const f = new FormData(this.form);
    const q = new URLSearchParams();
    for (const key of ['gas', 'level', 'state', 'robot']) {
      const v = String(f.get(key) || '').trim();
      if (v) q.set(key, v);
    }
    for (const key of ['from', 'to']) {
      const v = String(f.get(key) || '');
      if (!v) continue;
      const t = new Date(v);  // datetime-local is the operator's local time
      if (!Number.isNaN(t.getTime())) q.set(key, t.toISOString().replace(/\.\d{3}Z$/, 'Z'));
    }
    return q;
  }

  _fillGases() {
    const select = this.form.elements.gas;
    const have = new Set([...select.options].map((o) => o.value));
    for (const g of this.gases()) {
      if (have.has(g)) continue;
      const o = document.createElement('option');
      o.value = g;
      o.textContent = g;
      select.append(o);
    }
  }

  async refresh() {
    const q = this.query();
    const filtered = [...q.keys()].length > 0;
    for (const a of this.exportLinks) {
      const url = new URL(a.getAttribute('href'), window.location.origin);
      const format = url.searchParams.get('format');
      const e = new URLSearchParams(q);
      e.set('format', format);
      a.setAttribute('href', `/api/alarms/export?${e}`);
    }
    this.exportWhat.textContent = filtered ? 'Export these:' : 'Export all:';
    if (!this.details.open) return;
    const seq = ++this._seq;
    q.set('limit', String(PAGE));
    const r = await api(`/api/alarms?${q}`);
    if (seq !== this._seq) return;  // A newer filter answered first.
    if (!r.ok || !r.body || !Array.isArray(r.body.alarms)) {
      this.countEl.textContent = (r.body && r.body.message) || `Could not load the history (${r.status})`;
      return;
    }
    const rows = r.body.alarms.map(cleanAlarm).filter(Boolean);
    this.list.reset(rows);
    this.list.flush();
    const total = Number(r.body.total);
    this.countEl.textContent = total > rows.length
      ? `${total} alarms match; the newest ${rows.length} are shown, the export has all`
      : `${total} alarm${total === 1 ? '' : 's'} match`;
    this.countEl.dataset.total = String(total);
  }
}
