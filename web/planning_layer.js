// The planner's view of the site map (GET /api/planning/map): the objects the clustering found,
// each in its own colour, the shapes fitted to their clusters (ellipses, segments, boxes) and the
// waypoint graph (the site's topological map). Off by default; fetched when switched on and again
// when the station says it built a newer map (`planning` frames), one request at a time.

import { api } from './api.js';

// Distinct on the dark map; objects cycle through them.
const PALETTE = ['#4fc3f7', '#ffb74d', '#aed581', '#f06292', '#ba68c8', '#4db6ac', '#fff176', '#ff8a65'];
// Ridge places are many (one per 0.5 m of open floor): drawn faint, so the rings round the
// shapes and the passages between them stand out.
const RETRY_MS = 5000;
const NODE_COLOUR = { ring: '#80deea', passage: '#ffcc80', ridge: 'rgba(206, 147, 216, 0.45)' };

export class PlanningLayer {
  // select: <select> with '' (off), 'objects', 'graph'; onChange(): redraw.
  // fetchMap(): the API call (tests swap it).
  constructor({ select, onChange, fetchMap = () => api('/api/planning/map') }) {
    this.select = select;
    this.onChange = onChange || (() => {});
    this.fetchMap = fetchMap;
    this.mode = '';
    this.data = null;      // the last map fetched
    this.wanted = null;    // the station's newest version
    this._inFlight = false;
    this.status = '';      // why nothing shows, for the select's title
    if (select) {
      select.addEventListener('change', () => {
        this.mode = select.value;
        this._refresh();
        this.onChange();
      });
    }
  }

  // The station built planning map 'version' (null: none yet).
  setVersion(version) {
    this.wanted = version;
    this._refresh();
  }

  async _refresh() {
    if (!this.mode || this._inFlight || this.wanted === null) return;
    // The JSON may be a little newer than the `planning` frame that announces it.
    if (this.data && this.data.version >= this.wanted) return;
    this._inFlight = true;
    let ok = false;
    try {
      const r = await this.fetchMap();
      ok = !!(r.ok && r.body && Array.isArray(r.body.objects));
      if (ok) {
        this.data = r.body;
        this.status = '';
      } else {
        this.status = r.status === 404 ? 'no planning map yet' : `planning map: ${r.status}`;
      }
    } finally {
      this._inFlight = false;
    }
    this.onChange();
    if (!ok) {
      // Offline or refused: try again in a while, not in a loop.
      clearTimeout(this._retry);
      this._retry = setTimeout(() => this._refresh(), RETRY_MS);
    } else if (this.data.version < this.wanted && this.mode) {
      this._refresh(); // a newer map came while this one was on its way
    }
  }

  get objectCount() {
    return this.data ? this.data.objects.length : 0;
  }

  // toScreen(x, y) → [sx, sy]; scale: pixels per metre.
  draw(ctx, toScreen, scale) {
    if (!this.mode || !this.data) return;
    const d = this.data;
    if (this.mode === 'graph' && Array.isArray(d.waypoints)) {
      ctx.lineWidth = 1;
      ctx.strokeStyle = 'rgba(200, 200, 200, 0.12)';
      ctx.beginPath();
      for (const e of d.edges || []) {
        const a = d.waypoints[e[0]];
        const b = d.waypoints[e[1]];
        if (!a || !b) continue;
        const [ax, ay] = toScreen(a[0], a[1]);
        const [bx, by] = toScreen(b[0], b[1]);
        ctx.moveTo(ax, ay);
        ctx.lineTo(bx, by);
      }
      ctx.stroke();
      for (let i = 0; i < d.waypoints.length; i++) {
        const p = d.waypoints[i];
        const [x, y] = toScreen(p[0], p[1]);
        const kind = (d.waypoint_kinds || [])[i];
        ctx.fillStyle = NODE_COLOUR[kind] || '#ccc';
        const size = kind === 'ridge' ? 2 : 4;
        ctx.fillRect(x - size / 2, y - size / 2, size, size);
      }
    }
    const dot = Math.max(1.5, Math.min(4, 0.05 * scale));
    d.objects.forEach((o, i) => {
      const colour = PALETTE[i % PALETTE.length];
      ctx.fillStyle = colour;
      for (const p of o.points || []) {
        const [x, y] = toScreen(p[0], p[1]);
        ctx.fillRect(x - dot / 2, y - dot / 2, dot, dot);
      }
      ctx.strokeStyle = colour;
      ctx.lineWidth = 1.5;
      for (const s of o.parts || []) drawShape(ctx, s, toScreen, scale);
      // Moved since the last map (a dynamic obstacle): its outline in red, dashed.
      if (o.change === 'moved' && o.shape) {
        ctx.strokeStyle = '#ff5252';
        ctx.lineWidth = 2.5;
        ctx.setLineDash([6, 4]);
        drawShape(ctx, o.shape, toScreen, scale);
        ctx.setLineDash([]);
      }
    });
  }
}

// An ellipse, box or segment of the planner (site frame: angle counter-clockwise from +x; the
// screen's y points down, so the rotation turns the other way).
export function drawShape(ctx, s, toScreen, scale) {
  const [cx, cy] = toScreen(s.centre_x_m, s.centre_y_m);
  const a = Math.max(s.half_length_m * scale, 1.5);
  const b = Math.max(s.half_width_m * scale, 0);
  ctx.save();
  ctx.translate(cx, cy);
  ctx.rotate(-s.angle_rad);
  ctx.beginPath();
  if (s.kind === 'ellipse') {
    ctx.ellipse(0, 0, a, Math.max(b, 1), 0, 0, Math.PI * 2);
  } else if (s.kind === 'box') {
    ctx.rect(-a, -b, 2 * a, 2 * b);
  } else if (s.kind === 'segment') {
    ctx.moveTo(-a, 0);
    ctx.lineTo(a, 0);
  } else {
    ctx.arc(0, 0, Math.max(a, 3), 0, Math.PI * 2);
  }
  ctx.stroke();
  ctx.restore();
}
