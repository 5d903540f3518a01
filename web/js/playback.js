// Plan playback: the cell building the cage, bar by bar, from the plan's time-stamped 27-DOF
// waypoints (docs/formats/plan-json.md). Robots are posed by forward kinematics (js/fk.js via
// CellView.setState), the held bar follows its recorded pose, bars appear when placed.

// Accepts a plan document: {bars: [{bar, mark, status, segments: [{kind, waypoints: [{t_s, q,
// X_CellBar?}]}]}]}. Waypoint times may be per bar (starting at 0) or absolute; both work.
export class Playback {
  constructor(view, { onFrame } = {}) {
    this.view = view;
    this.onFrame = onFrame;
    this.bars = [];
    this.timeline = [];   // [{t, q, held, X, barIndex}]
    this.duration = 0;
    this.t = 0;
    this.speed = 4;
    this.playing = false;
    this.last = null;
  }

  load(plan, geometry) {
    this.pause();
    this.bars = (plan?.bars || []).filter((b) => (b.segments || []).length);
    this.timeline = [];
    let offset = 0;
    this.barStart = [];
    this.barEnd = [];
    this.bars.forEach((bar, i) => {
      this.barStart.push(offset);
      let last = offset, base = null;
      for (const seg of bar.segments) {
        for (const wp of seg.waypoints || []) {
          let t = typeof wp.t_s === 'number' ? wp.t_s : null;
          if (t === null) t = last - offset + 0.05;
          if (base === null) base = t;
          const abs = offset + (t - base);
          last = Math.max(last, abs);
          this.timeline.push({ t: last, q: wp.q, held: seg.bar_held ?? !!wp.X_CellBar, X: wp.X_CellBar, barIndex: i, bar: bar.bar });
        }
      }
      this.barEnd.push(last);
      offset = last + 0.5;
    });
    this.duration = this.timeline.length ? this.timeline[this.timeline.length - 1].t : 0;
    this.planned = new Set(this.bars.map((b) => b.bar));
    this.geometry = geometry;
    this.seek(0);
  }

  toggle() { if (this.playing) this.pause(); else this.play(); }

  play() {
    if (!this.timeline.length) return;
    if (this.t >= this.duration) this.t = 0;
    this.playing = true;
    this.last = performance.now();
    const step = (now) => {
      if (!this.playing) return;
      this.seek(this.t + ((now - this.last) / 1000) * this.speed);
      this.last = now;
      if (this.t >= this.duration) { this.playing = false; return; }
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  pause() { this.playing = false; }

  jumpToBar(i) { if (this.barStart?.[i] !== undefined) this.seek(this.barStart[i]); }

  seek(t) {
    this.t = Math.max(0, Math.min(t, this.duration));
    if (!this.timeline.length) return;
    // Binary search for the last waypoint at or before t.
    let lo = 0, hi = this.timeline.length - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (this.timeline[mid].t <= this.t) lo = mid; else hi = mid - 1;
    }
    const a = this.timeline[lo];
    const b = this.timeline[Math.min(lo + 1, this.timeline.length - 1)];
    const f = b.t > a.t ? (this.t - a.t) / (b.t - a.t) : 0;
    const q = a.q.map((v, k) => v + (b.q[k] - v) * (b.barIndex === a.barIndex ? f : 0));
    this.view.setState(q);
    // Bars before the current one are in place; the current one is held or placed.
    const current = a.barIndex;
    this.bars.forEach((bar, i) => {
      const placed = i < current || (i === current && !a.held && this.t >= this.barEnd[i] - 1e-9);
      this.view.setBarVisible(bar.bar, placed || !this.planned.has(bar.bar));
    });
    this.view.setHeldBar(a.held ? a.bar : null, a.held ? a.X : null);
    this.onFrame?.(this.t, this.duration, current);
  }
}
