// Occupancy grid as tiles, each decoded once into its own small canvas: a changed tile costs one
// putImageData, a map frame costs one drawImage per visible tile.

import { MAP_FREE, MAP_OCCUPIED } from './theme.js';

// Byte → RGBA. 0…100 is occupancy in percent, blended from free to occupied; 255 (unknown) stays
// transparent so the background shows through, as would 101…254, which the station never sends.
function buildLut() {
  const lut = new Uint8ClampedArray(256 * 4);
  for (let p = 0; p <= 100; p++) {
    const t = p / 100;
    lut[p * 4] = MAP_FREE[0] + (MAP_OCCUPIED[0] - MAP_FREE[0]) * t;
    lut[p * 4 + 1] = MAP_FREE[1] + (MAP_OCCUPIED[1] - MAP_FREE[1]) * t;
    lut[p * 4 + 2] = MAP_FREE[2] + (MAP_OCCUPIED[2] - MAP_FREE[2]) * t;
    lut[p * 4 + 3] = 255;
  }
  return lut;
}
const LUT = buildLut();

export class TileLayer {
  constructor() {
    this.tiles = new Map(); // "tx,ty" → { tx, ty, canvas }
    this.resolution = 0;
    this.cells = 0;
    this.updates = 0;       // tile payloads applied since the last reset
    this.rejected = 0;      // malformed tile payloads
    this._scratch = null;
    this._box = null;       // tile index bounds
  }

  get count() {
    return this.tiles.size;
  }

  get ready() {
    return this.cells > 0;
  }

  reset(resolution, cells) {
    this.tiles.clear();
    this.resolution = resolution || 0;
    this.cells = cells || 0;
    this.updates = 0;
    this.rejected = 0;
    this._box = null;
    this._scratch = null;
    if (this.cells > 0 && typeof ImageData !== 'undefined') {
      this._scratch = new ImageData(this.cells, this.cells);
    }
  }

  // Applies one {tx, ty, data} entry. Returns false (and changes nothing) if it is malformed.
  apply(tile) {
    if (!this.ready || !tile || !Number.isInteger(tile.tx) || !Number.isInteger(tile.ty)
        || typeof tile.data !== 'string') {
      this.rejected++;
      return false;
    }
    const T = this.cells;
    let bin;
    try {
      bin = atob(tile.data);
    } catch {
      this.rejected++;
      return false;
    }
    if (bin.length !== T * T) {
      this.rejected++;
      return false;
    }

    // Row 0 of the payload is the lowest y, canvas row 0 is the top: flip while decoding.
    const px = this._scratch.data;
    for (let row = 0; row < T; row++) {
      const src = row * T;
      let dst = (T - 1 - row) * T * 4;
      for (let col = 0; col < T; col++, dst += 4) {
        const l = bin.charCodeAt(src + col) * 4;
        px[dst] = LUT[l];
        px[dst + 1] = LUT[l + 1];
        px[dst + 2] = LUT[l + 2];
        px[dst + 3] = LUT[l + 3];
      }
    }

    const key = `${tile.tx},${tile.ty}`;
    let t = this.tiles.get(key);
    if (!t) {
      const canvas = document.createElement('canvas');
      canvas.width = T;
      canvas.height = T;
      t = { tx: tile.tx, ty: tile.ty, canvas, ctx: canvas.getContext('2d') };
      this.tiles.set(key, t);
      this._grow(tile.tx, tile.ty);
    }
    t.ctx.putImageData(this._scratch, 0, 0);
    this.updates++;
    return true;
  }

  // World bounds (metres) of all known tiles, or null.
  bounds() {
    if (!this._box) return null;
    const size = this.cells * this.resolution;
    return {
      minX: this._box.minTx * size,
      minY: this._box.minTy * size,
      maxX: (this._box.maxTx + 1) * size,
      maxY: (this._box.maxTy + 1) * size,
    };
  }

  // Draws in device pixels with integer tile edges, so neighbouring tiles meet without seams.
  // view: { cx, cy, scale (CSS px per metre), width, height (CSS px) }.
  draw(ctx, view, dpr) {
    if (!this.ready || this.tiles.size === 0) return;
    const size = this.cells * this.resolution;
    const s = view.scale * dpr;
    const ox = (view.width / 2) * dpr - view.cx * s;
    const oy = (view.height / 2) * dpr + view.cy * s;
    const W = view.width * dpr;
    const H = view.height * dpr;
    // Crisp cells when magnified. When a cell is smaller than a device pixel, nearest-neighbour
    // sampling would drop one-cell walls entirely, so let the browser average instead.
    ctx.imageSmoothingEnabled = this.resolution * s < 1;
    for (const t of this.tiles.values()) {
      const x0 = Math.round(ox + t.tx * size * s);
      const x1 = Math.round(ox + (t.tx + 1) * size * s);
      const y0 = Math.round(oy - (t.ty + 1) * size * s);
      const y1 = Math.round(oy - t.ty * size * s);
      if (x1 < 0 || y1 < 0 || x0 > W || y0 > H) continue;
      ctx.drawImage(t.canvas, x0, y0, Math.max(1, x1 - x0), Math.max(1, y1 - y0));
    }
    ctx.imageSmoothingEnabled = false;
  }

  _grow(tx, ty) {
    const b = this._box;
    if (!b) {
      this._box = { minTx: tx, maxTx: tx, minTy: ty, maxTy: ty };
      return;
    }
    if (tx < b.minTx) b.minTx = tx;
    if (tx > b.maxTx) b.maxTx = tx;
    if (ty < b.minTy) b.minTy = ty;
    if (ty > b.maxTy) b.maxTy = ty;
  }
}
