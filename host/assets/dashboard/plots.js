// Scrolling line plots on a 2D canvas: a time window, autoscaled values, a legend,
// gaps where a value is missing (null).
const COLORS = ['#4fc3f7', '#f0a030', '#81c784', '#e57373', '#ba68c8', '#fff176', '#4db6ac', '#f48fb1'];
const KEEP_S = 65; // seconds of history, a little over the widest window

export class Plot {
  constructor(parent, title, unit) {
    this.title = title;
    this.unit = unit;
    this.names = [];
    this.t = [];
    this.rows = [];
    const box = document.createElement('div');
    box.className = 'plot';
    this.canvas = document.createElement('canvas');
    box.appendChild(this.canvas);
    parent.appendChild(box);
    this.box = box;
  }

  setNames(names) {
    this.names = names;
    this.t = [];
    this.rows = [];
  }

  push(t, values) {
    this.t.push(t);
    this.rows.push(values);
    // Drop what no window shows (and restart after a device reboot's clock reset).
    if (t < this.t[0]) { this.t = [t]; this.rows = [values]; }
    let drop = 0;
    while (drop < this.t.length && this.t[drop] < t - KEEP_S) drop++;
    if (drop > 0) { this.t.splice(0, drop); this.rows.splice(0, drop); }
  }

  // What an empty plot says instead (e.g. the pose error outside a pose move).
  setEmptyNote(text) {
    this.emptyNote = text;
  }

  draw(windowS) {
    const c = this.canvas, dpr = window.devicePixelRatio || 1;
    const w = this.box.clientWidth, h = this.box.clientHeight;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
    }
    const g = c.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const left = 52, right = 8, bottom = 16, line = 13;
    g.font = '11px system-ui, sans-serif';
    // Title, then the legend after it, wrapping onto more lines above the plot area
    // when it does not fit: no entry is drawn over another, or over the curves.
    const title = this.unit ? `${this.title} (${this.unit})` : this.title;
    g.fillStyle = '#8a96a3';
    g.fillText(title, left, 12);
    const boxes = [];
    let lx = left + g.measureText(title).width + 14, ly = 12;
    this.names.forEach((name, k) => {
      const wItem = 16 + g.measureText(name).width;
      if (lx + wItem > w - right && lx > left) { lx = left; ly += line; }
      boxes.push({ x: lx, y: ly - 10, w: wItem, h: 12, k, name });
      lx += wItem + 10;
    });
    for (const b of boxes) {
      g.fillStyle = COLORS[b.k % COLORS.length];
      g.fillRect(b.x, b.y + 5, 12, 2);
      g.fillText(b.name, b.x + 16, b.y + 10);
    }
    const top = ly + 6;
    this.legendBoxes = boxes;
    this.plotTop = top;
    const pw = w - left - right, ph = h - top - bottom;
    if (pw <= 0 || ph <= 0) return;
    const tEnd = this.t.length ? this.t[this.t.length - 1] : 0, tStart = tEnd - windowS;
    let i0 = 0;
    while (i0 < this.t.length && this.t[i0] < tStart) i0++;
    let lo = Infinity, hi = -Infinity;
    for (let i = i0; i < this.t.length; i++) {
      for (const v of this.rows[i]) {
        if (v === null || v === undefined || !isFinite(v)) continue;
        lo = Math.min(lo, v); hi = Math.max(hi, v);
      }
    }
    g.strokeStyle = '#2c333d';
    g.strokeRect(left, top, pw, ph);
    if (!isFinite(lo)) {
      // Nothing to show in this window: say so rather than draw empty axes.
      this.note = this.t.length === 0 ? 'no data yet' : (this.emptyNote || `no data in the last ${windowS} s`);
      g.fillStyle = '#8a96a3';
      g.textAlign = 'center';
      g.fillText(this.note, left + pw / 2, top + ph / 2 + 4);
      g.textAlign = 'start';
      return;
    }
    this.note = null;
    if (hi - lo < 1e-9) { const m = Math.max(Math.abs(hi) * 0.05, 1e-6); lo -= m; hi += m; }
    const pad = (hi - lo) * 0.08; lo -= pad; hi += pad;
    const x = t => left + (t - tStart) / windowS * pw;
    const y = v => top + (hi - v) / (hi - lo) * ph;
    g.fillStyle = '#8a96a3';
    g.fillText(fmt(hi), 2, top + 8);
    g.fillText(fmt(lo), 2, top + ph);
    g.fillText(`-${windowS} s`, left, h - 3);
    g.fillText('now', left + pw - 20, h - 3);
    if (lo < 0 && hi > 0) {
      g.strokeStyle = '#232a33';
      g.beginPath(); g.moveTo(left, y(0)); g.lineTo(left + pw, y(0)); g.stroke();
    }
    const n = this.names.length;
    // About one sample per pixel column is all a line can show.
    const stride = Math.max(1, Math.floor((this.t.length - i0) / pw));
    for (let k = 0; k < n; k++) {
      g.strokeStyle = COLORS[k % COLORS.length];
      g.lineWidth = 1.5;
      g.beginPath();
      let pen = false;
      for (let i = i0; i < this.t.length; i += stride) {
        const v = this.rows[i][k];
        if (v === null || v === undefined || !isFinite(v)) { pen = false; continue; }
        if (pen) g.lineTo(x(this.t[i]), y(v)); else g.moveTo(x(this.t[i]), y(v));
        pen = true;
      }
      g.stroke();
    }
  }
}

function fmt(v) {
  const a = Math.abs(v);
  return a !== 0 && (a < 1e-3 || a >= 1e4) ? v.toExponential(1) : v.toFixed(3);
}
