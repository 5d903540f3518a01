// Plan playback: the cell building the cage, bar by bar, from the plan document's time-stamped
// 27-DOF waypoints (docs/formats/plan-json.md, versions 1 and 2). The timeline is plain data (no
// DOM, no three.js) so that it is unit-tested under node (web/tests/unit/playback.test.mjs);
// `Playback` drives a view with it (CellView: setState, setBarVisible, setBarStatus,
// setMovingBar, setTiesVisible).
//
// Per bar of the plan, in installation order: the robots follow the waypoints (linear in joint
// space between two timestamps, as the cell moves); the bar being installed lies in the fixture
// until a gripper holds it, moves with the grippers (its recorded pose X_CellBar), and is in its
// place from the first `bar_in_place` segment on; each tie appears when the tying tool's dwell at
// it ends. A failed bar has no segments: it is not installed and shown as failed.

// Gap between two bars on the shared time axis (s): every bar starts and ends at home, so none
// is needed for continuity; a small one makes the bar boundary visible on the scrub bar.
const BAR_GAP_S = 0.25;

// The pose of the installed bar at a waypoint: where it is and in which phase.
//   'fixture': lying in the fixture (no gripper holds it yet); 'held': carried; 'placed': in place.
function phaseOf(segment) {
  if (segment.bar_in_place) return 'placed';
  return (segment.gripping || []).length ? 'held' : 'fixture';
}

// The waypoints of a segment as [{t_s, q: 27 numbers, bar: pose}]: a version 2 plan writes the
// joints that stay at their first value once ("q_first", "moving", "q_moving") and a bar that
// stays put once ("bar": a pose, else one per waypoint); version 1 has "waypoints" as such.
export function segmentWaypoints(segment) {
  if (Array.isArray(segment.waypoints)) return segment.waypoints;
  const times = segment.t_s || [];
  const moving = segment.moving || [];
  const rows = segment.q_moving || [];
  const bar = segment.bar;
  return times.map((t_s, i) => {
    const q = segment.q_first.slice();
    for (let k = 0; k < moving.length; k++) q[moving[k]] = rows[i][k];
    return { t_s, q, bar: Array.isArray(bar) ? bar[i] : bar || null };
  });
}

// Builds the timeline of a plan document. Returns
//   { bars: [{bar, mark, status, message, planned, start, end, cycle_time_s, X_placed,
//             picked, placed (when its first gripper closes / it is in place; null: never),
//             ties: [{tie, t (when it is made), robot, q}]}],
//     t: Float64Array (time of each waypoint on the shared axis), q: [27-arrays], pose: [{xyz_m,
//     quat_wxyz}|null], phase: [string], barIndex: Int32Array, duration }
// Waypoints of all planned bars are concatenated; a bar's times are shifted by its start.
export function buildTimeline(doc) {
  const bars = [];
  const t = [], q = [], pose = [], phase = [], barIndex = [];
  let offset = 0;
  for (const b of doc?.bars || []) {
    const segments = b.segments || [];
    const entry = {
      bar: b.bar_id, mark: b.mark, status: b.status, message: b.message,
      planned: b.status === 'success' && segments.length > 0,
      start: offset, end: offset, cycle_time_s: b.cycle_time_s ?? 0, X_placed: null, ties: [],
      picked: null, placed: null,
    };
    const index = bars.length;
    bars.push(entry);
    if (!entry.planned) continue;
    let last = 0;
    for (const seg of segments) {
      const ph = phaseOf(seg);
      const wps = segmentWaypoints(seg);
      for (const wp of wps) {
        last = Math.max(last, wp.t_s);
        t.push(offset + wp.t_s);
        q.push(wp.q);
        pose.push(wp.bar || null);
        phase.push(ph);
        barIndex.push(index);
        if (ph === 'placed' && !entry.X_placed && wp.bar) entry.X_placed = wp.bar;
      }
      // When the cell reports the bar picked and placed (docs/formats/program-json.md, "How a
      // plan becomes a program"): its first gripper closes at the end of the first `grasp`
      // segment; it is in place at the end of the `place` segment (or of the first segment that
      // says it is in place).
      const segEnd = wps.length ? offset + wps[wps.length - 1].t_s : null;
      if (entry.picked === null && seg.kind === 'grasp') entry.picked = segEnd;
      if (entry.placed === null && (seg.kind === 'place' || seg.bar_in_place)) entry.placed = segEnd;
    }
    // Where the tying tool is at each tie: the dwell waypoint of the tie's segments (a tie is
    // a move in, the dwell, a move out: three `tie` segments with its id, one with the dwell).
    // It is made when the dwell ends (tie_events: t_s + dwell_s).
    for (const ev of b.tie_events || []) {
      const seg = segments.find((x) => x.kind === 'tie' && x.tie_id === ev.tie_id && Number.isInteger(x.dwell_waypoint));
      const dw = seg ? segmentWaypoints(seg)[seg.dwell_waypoint] : undefined;
      if (!dw) continue;
      entry.ties.push({ tie: ev.tie_id, robot: seg.robot, t: offset + ev.t_s + ev.dwell_s, q: dw.q });
    }
    entry.end = offset + last;
    offset = entry.end + BAR_GAP_S;
  }
  return {
    bars, t: Float64Array.from(t), q, pose, phase, barIndex: Int32Array.from(barIndex),
    duration: t.length ? t[t.length - 1] : 0,
  };
}

// Index of the last waypoint at or before time `time` (0 when before the first).
export function waypointAt(timeline, time) {
  const ts = timeline.t;
  let lo = 0, hi = ts.length - 1;
  if (hi < 0) return -1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (ts[mid] <= time) lo = mid; else hi = mid - 1;
  }
  return lo;
}

function lerpPose(a, b, f) {
  if (!a || !b || f <= 0) return a;
  if (f >= 1) return b;
  const xyz_m = a.xyz_m.map((v, k) => v + (b.xyz_m[k] - v) * f);
  // Normalized linear interpolation of the quaternion (shortest way): within one waypoint step
  // the rotation is small, so this is SLERP to well below a pixel.
  const dot = a.quat_wxyz.reduce((s, v, k) => s + v * b.quat_wxyz[k], 0);
  const sign = dot < 0 ? -1 : 1;
  const qv = a.quat_wxyz.map((v, k) => v + (sign * b.quat_wxyz[k] - v) * f);
  const n = Math.hypot(...qv);
  return { xyz_m, quat_wxyz: qv.map((v) => v / n) };
}

// The state of the cell at time `time`: {q (27), barIndex, phase, pose (X_CellBar of the bar
// being installed)}. Between two waypoints of one bar the cell moves linearly in joint space.
export function stateAt(timeline, time) {
  const i = waypointAt(timeline, time);
  if (i < 0) return null;
  const j = Math.min(i + 1, timeline.t.length - 1);
  const sameBar = timeline.barIndex[j] === timeline.barIndex[i];
  const dt = timeline.t[j] - timeline.t[i];
  const f = sameBar && dt > 0 ? Math.min(1, Math.max(0, (time - timeline.t[i]) / dt)) : 0;
  const a = timeline.q[i], b = timeline.q[j];
  return {
    q: f > 0 ? a.map((v, k) => v + (b[k] - v) * f) : a,
    barIndex: timeline.barIndex[i],
    phase: timeline.phase[i],
    pose: f > 0 && timeline.phase[j] === timeline.phase[i] ? lerpPose(timeline.pose[i], timeline.pose[j], f) : timeline.pose[i],
  };
}

// Drives a CellView along a timeline: play / pause / speed / seek / jump to a bar.
export class Playback {
  constructor(view, { onFrame } = {}) {
    this.view = view;
    this.onFrame = onFrame;
    this.timeline = buildTimeline(null);
    this.t = 0;
    this.speed = 4;
    this.playing = false;
  }

  get bars() { return this.timeline.bars; }
  get duration() { return this.timeline.duration; }

  // Loads a plan document; the view must hold the plan's cage. Ties are placed where the
  // tying robot's TCP is at its dwell (the view computes it by forward kinematics).
  // `doc`: a plan document, or a timeline from buildTimeline.
  load(doc) {
    this.pause();
    this.timeline = doc?.t instanceof Float64Array ? doc : buildTimeline(doc);
    this.view.setTieMarkers?.(this.timeline.bars.flatMap((b) => b.ties));
    this.t = 0;
    this.seek(0);
  }

  unload() {
    this.pause();
    this.timeline = buildTimeline(null);
    this.view.setTieMarkers?.([]);
    this.view.setMovingBar(null);
    for (const b of this.view.bars?.keys?.() ?? []) {
      this.view.setBarVisible(b, true);
      this.view.setBarStatus(b, null);
    }
    this.view.setState(null);
    this.current = -1;
  }

  toggle() { if (this.playing) this.pause(); else this.play(); }

  play() {
    if (!this.timeline.t.length) return;
    if (this.t >= this.duration) this.t = 0;
    this.playing = true;
    let last = performance.now();
    const step = (now) => {
      if (!this.playing) return;
      this.seek(this.t + ((now - last) / 1000) * this.speed);
      last = now;
      if (this.t >= this.duration) { this.playing = false; this.onFrame?.(this.t, this.duration, this.current, false); return; }
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  pause() { this.playing = false; }

  // Jumps to the start of bar `i` (index into bars); a failed bar has no motion: the view then
  // shows the cage as it stands when that bar's turn comes.
  jumpToBar(i) {
    const b = this.timeline.bars[i];
    if (b) this.seek(b.start);
  }

  seek(time) {
    this.t = Math.max(0, Math.min(time, this.duration));
    const tl = this.timeline;
    const s = stateAt(tl, this.t);
    let current = -1;
    if (s) {
      current = s.barIndex;
      this.view.setState(s.q);
    }
    // Bars installed before the current one are in place; the current one is where its phase
    // says; the ones after it are not there yet. Failed bars never arrive: shown as failed.
    tl.bars.forEach((bar, i) => {
      if (!bar.planned) {
        this.view.setBarVisible(bar.bar, true);
        this.view.setBarStatus(bar.bar, 'failed');
        return;
      }
      this.view.setBarStatus(bar.bar, null);
      const inPlace = i < current || (i === current && s.phase === 'placed');
      this.view.setBarVisible(bar.bar, current < 0 ? true : inPlace);
    });
    const cur = tl.bars[current];
    if (s && cur && s.phase !== 'placed' && s.pose && cur.X_placed) {
      this.view.setMovingBar(cur.bar, s.pose, cur.X_placed, s.phase);
    } else {
      this.view.setMovingBar(null);
    }
    this.view.showTiesUntil?.(this.t);
    this.current = current;
    this.onFrame?.(this.t, this.duration, current, this.playing);
  }
}
