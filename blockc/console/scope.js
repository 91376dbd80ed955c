// blockc's operator console: the scope. A strip chart of the watched signals against time, or
// a cycle-resolved view (each signal against a crank angle, cycle over cycle, the newest
// darkest, as the paper's pressure traces are drawn); hold, and zoom by dragging across it.
"use strict";

const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
  "#17becf"];
const KEPT = 40000; // samples kept per signal (the page's memory of the run)
const CYCLES = 8; // cycles drawn in the cycle-resolved view

class Scope {
  constructor(canvas) {
    this.canvas = canvas;
    this.signals = []; // the scope's signal names, in the order of the server's rows
    this.units = {};
    this.frames = []; // sampled frames
    this.values = []; // a row per sampled frame, one value per signal (null: not finite)
    this.frameTime = 0; // s
    this.view = "time";
    this.angle = ""; // the crank angle's signal, for the cycle view
    this.span = 2; // s shown by the strip chart
    this.held = null; // the frame the display stopped at, or null: it follows the run
    this.zoom = null; // [x0, x1] in the view's x unit, or null: the whole span
    // a drag's two ends read on the axis shown when it began (a strip chart moves meanwhile)
    let from = null, axis = null;
    canvas.addEventListener("mousedown", (e) => {
      axis = this.lastX ? this.lastX.slice() : null;
      from = this.xAt(e.offsetX, axis);
    });
    canvas.addEventListener("mouseup", (e) => {
      const to = this.xAt(e.offsetX, axis);
      if (from !== null && to !== null && Math.abs(to - from) > 0) {
        this.setZoom(Math.min(from, to), Math.max(from, to));
      }
      from = axis = null;
    });
    canvas.addEventListener("dblclick", () => this.unzoom());
  }

  watch(signals, units) {
    this.signals = signals;
    this.units = units;
    this.frames = [];
    this.values = [];
    this.draw();
  }

  add(frames, rows) {
    for (let i = 0; i < frames.length; i++) {
      this.frames.push(frames[i]);
      this.values.push(rows[i]);
    }
    if (this.frames.length > KEPT) {
      this.frames.splice(0, this.frames.length - KEPT);
      this.values.splice(0, this.values.length - KEPT);
    }
    this.draw();
  }

  hold(on) {
    this.held = on ? (this.frames.length ? this.frames[this.frames.length - 1] : 0) : null;
    if (!on) this.zoom = null;
    if (this.onHold) this.onHold(on);
    this.draw();
  }

  setZoom(x0, x1) {
    if (this.view === "time" && this.held === null) this.hold(true); // (a zoom holds)
    this.zoom = [x0, x1];
    this.draw();
  }

  unzoom() {
    this.zoom = null;
    this.draw();
  }

  // ---- what is drawn: a list of curves, each [signal index, [[x, y], ...], alpha]
  curves() {
    return this.view === "cycle" ? this.cycleCurves() : this.timeCurves();
  }

  window() {
    // the time view's x range, s
    const last = this.held !== null ? this.held :
      (this.frames.length ? this.frames[this.frames.length - 1] : 0);
    const t1 = last * this.frameTime;
    return this.zoom || [t1 - this.span, t1];
  }

  timeCurves() {
    const [t0, t1] = this.window();
    const out = [];
    this.signals.forEach((_, j) => {
      const points = [];
      this.frames.forEach((f, i) => {
        const t = f * this.frameTime;
        if (t >= t0 && t <= t1 && this.values[i][j] !== null) points.push([t, this.values[i][j]]);
      });
      out.push([j, points, 1.0]);
    });
    return out;
  }

  cycleCurves() {
    const a = this.signals.indexOf(this.angle);
    if (a < 0) return [];
    const last = this.held;
    let lo = Infinity, hi = -Infinity;
    for (const row of this.values) {
      if (row[a] !== null) { lo = Math.min(lo, row[a]); hi = Math.max(hi, row[a]); }
    }
    // split the samples into cycles where the angle wraps (falls by more than half its range)
    const cycles = [[]];
    let previous = null;
    this.frames.forEach((f, i) => {
      if (last !== null && f > last) return;
      const x = this.values[i][a];
      if (x === null) return;
      if (previous !== null && x < previous - 0.5 * (hi - lo)) cycles.push([]);
      cycles[cycles.length - 1].push(i);
      previous = x;
    });
    const shown = cycles.slice(-CYCLES);
    const out = [];
    shown.forEach((rows, c) => {
      const alpha = 0.15 + 0.85 * (c + 1) / shown.length;
      this.signals.forEach((_, j) => {
        if (j === a) return;
        out.push([j, rows.filter((i) => this.values[i][j] !== null)
          .map((i) => [this.values[i][a], this.values[i][j]]), alpha]);
      });
    });
    return out;
  }

  // ---- the picture
  frameBox() {
    return { left: 60, right: this.canvas.width - 10, top: 10, bottom: this.canvas.height - 30 };
  }

  xRange(curves) {
    if (this.zoom) return this.zoom;
    if (this.view === "time") return this.window();
    let lo = Infinity, hi = -Infinity;
    for (const [, points] of curves) for (const [x] of points) {
      lo = Math.min(lo, x); hi = Math.max(hi, x);
    }
    return hi > lo ? [lo, hi] : [0, 720];
  }

  xAt(px, axis) {
    const b = this.frameBox();
    if (!axis || px < b.left || px > b.right) return null;
    const [x0, x1] = axis;
    return x0 + (px - b.left) / (b.right - b.left) * (x1 - x0);
  }

  draw() {
    const g = this.canvas.getContext("2d");
    const b = this.frameBox();
    g.clearRect(0, 0, this.canvas.width, this.canvas.height);
    const curves = this.curves();
    const [x0, x1] = this.xRange(curves);
    let lo = Infinity, hi = -Infinity;
    for (const [, points] of curves) for (const [x, y] of points) {
      if (x >= x0 && x <= x1) { lo = Math.min(lo, y); hi = Math.max(hi, y); }
    }
    if (!(hi > lo)) { hi = (isFinite(lo) ? lo : 0) + 1; lo = hi - 2; }
    const least = 1e-9 * Math.max(Math.abs(lo), Math.abs(hi));
    if (hi - lo < least) { const mid = (lo + hi) / 2; lo = mid - least; hi = mid + least; }
    const pad = 0.05 * (hi - lo);
    lo -= pad; hi += pad;
    this.lastX = [x0, x1];
    const px = (x) => b.left + (x - x0) / (x1 - x0) * (b.right - b.left);
    const py = (y) => b.bottom - (y - lo) / (hi - lo) * (b.bottom - b.top);
    this.axes(g, b, [x0, x1], [lo, hi]);
    g.save();
    g.beginPath();
    g.rect(b.left, b.top, b.right - b.left, b.bottom - b.top);
    g.clip();
    for (const [j, points, alpha] of curves) {
      if (!points.length) continue;
      g.globalAlpha = alpha;
      g.strokeStyle = COLOURS[j % COLOURS.length];
      g.beginPath();
      points.forEach(([x, y], i) => (i ? g.lineTo(px(x), py(y)) : g.moveTo(px(x), py(y))));
      g.stroke();
    }
    g.restore();
    g.globalAlpha = 1;
    let row = 0;
    this.signals.forEach((n, j) => {
      if (this.view === "cycle" && n === this.angle) return;
      g.fillStyle = COLOURS[j % COLOURS.length];
      g.fillText(`${n} (${this.units[n] || "-"})`, b.left + 6, b.top + 12 + 12 * row++);
    });
  }

  axes(g, b, [x0, x1], [y0, y1]) {
    g.strokeStyle = "#888";
    g.fillStyle = "#444";
    g.strokeRect(b.left, b.top, b.right - b.left, b.bottom - b.top);
    g.font = "11px sans-serif";
    g.textAlign = "center";
    for (const x of ticks(x0, x1)) {
      const px = b.left + (x - x0) / (x1 - x0) * (b.right - b.left);
      g.fillText(label(x), px, b.bottom + 14);
    }
    g.textAlign = "right";
    for (const y of ticks(y0, y1)) {
      const py = b.bottom - (y - y0) / (y1 - y0) * (b.bottom - b.top);
      g.fillText(label(y), b.left - 4, py + 4);
    }
    g.textAlign = "center";
    const unit = this.view === "cycle" ? `${this.angle} (${this.units[this.angle] || "-"})` :
      "t (s)";
    g.fillText(unit, (b.left + b.right) / 2, b.bottom + 27);
    g.textAlign = "left";
  }
}

function ticks(lo, hi) {
  // round values, 1, 2 or 5 times a power of ten apart, about six of them across [lo, hi]
  // (counted by an index: a step below the values' float spacing would not move a sum)
  const raw = (hi - lo) / 6;
  if (!(raw > 0) || !isFinite(raw)) return [lo];
  const power = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * power).find((s) => s >= raw);
  const first = Math.ceil(lo / step);
  const out = [];
  for (let i = 0; i < 12; i++) {
    const v = (first + i) * step;
    if (v > hi + 1e-9 * step) break;
    out.push(Math.abs(v) < 1e-9 * step ? 0 : v);
  }
  return out;
}

function label(v) {
  return String(Number(v.toPrecision(6)));
}

window.Scope = Scope;
