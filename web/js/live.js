// The live build in the 3D view: the robots follow the approved plan's trajectory in step with
// the cell's events (docs/api.md, "Cell events"; they arrive as the stream's `bar.updated` and
// `execution.*` events). Each event moves the view to the plan's time of that event. Between
// two events the view plays the plan on at the rate the execution runs, and never past the plan
// time of the next event it expects: the robots wait there until the cell reports it.
//
// The mapping is plain data (no DOM, no three.js) and unit-tested under node
// (web/tests/unit/live.test.mjs); `LiveFollower` drives a CellView with it (setState,
// setMovingBar, setTieMarkers, showTiesUntil). Which bars stand in the cage comes from the twin
// (web/js/app.js); the follower only moves the robots and the bar in work.
import { stateAt } from './playback.js';

// Older event names the server still accepts (docs/api.md) -> the current ones.
const ALIASES = { tie_done: 'tie_made', bar_tied: 'bar_done', execution_succeeded: 'program_complete', execution_failed: 'program_failed' };
export const eventKind = (kind) => ALIASES[kind] ?? kind;

const isPlanned = (b) => b.planned;
const barIndexOf = (tl, bar) => tl.bars.findIndex((b) => b.planned && b.bar === bar);
const nextPlanned = (tl, i) => {
  for (let j = i + 1; j < tl.bars.length; j++) if (tl.bars[j].planned) return j;
  return -1;
};

// The plan time (seconds on the timeline's axis, web/js/playback.js) at which the cell reports
// event `ev` = {kind, bar, tie}, as the cell makes its events from the program
// (docs/cell-simulator.md, "Execute"): `bar_requested` at the start of the bar's segments (the
// robots at home), `bar_picked` when its first gripper closes (end of the first grasp segment),
// `bar_placed` at the end of its place segment, `tie_made` (and `tie_failed`) when the tie's
// dwell ends, `bar_done` at the end of its segments, `program_accepted` at the start and
// `program_complete` at the end. null: the event does not put the cell anywhere on this plan (a
// bar the plan does not have, a fault, an e-stop).
export function eventPlanTime(tl, ev) {
  const kind = eventKind(ev.kind);
  if (kind === 'program_accepted') return tl.bars.find(isPlanned)?.start ?? 0;
  if (kind === 'program_complete') return tl.duration;
  const i = barIndexOf(tl, ev.bar);
  if (i < 0) return null;
  const b = tl.bars[i];
  switch (kind) {
    case 'bar_requested': return b.start;
    case 'bar_picked': return b.picked ?? b.start;
    case 'bar_placed': return b.placed ?? b.picked ?? b.start;
    case 'tie_made':
    case 'tie_failed': {
      const tie = b.ties.find((x) => x.tie === ev.tie);
      return tie ? tie.t : null;
    }
    case 'bar_done': return b.end;
    default: return null;
  }
}

// The event the cell reports next after `ev` when all goes to plan: {kind, bar, tie, t (its plan
// time)}; null after the last one (or for an event that is not on the plan).
export function nextExpected(tl, ev) {
  const kind = eventKind(ev.kind);
  const nextBar = (i) => {
    const j = nextPlanned(tl, i);
    return j < 0 ? { kind: 'program_complete', t: tl.duration } : { kind: 'bar_requested', bar: tl.bars[j].bar, t: tl.bars[j].start };
  };
  if (kind === 'program_accepted') return nextBar(-1);
  if (kind === 'program_complete') return null;
  const i = barIndexOf(tl, ev.bar);
  if (i < 0) return null;
  const b = tl.bars[i];
  const tieOrDone = (k) => (k < b.ties.length
    ? { kind: 'tie_made', bar: b.bar, tie: b.ties[k].tie, t: b.ties[k].t }
    : { kind: 'bar_done', bar: b.bar, t: b.end });
  switch (kind) {
    case 'bar_requested': return { kind: 'bar_picked', bar: b.bar, t: b.picked ?? b.start };
    case 'bar_picked': return { kind: 'bar_placed', bar: b.bar, t: b.placed ?? b.picked ?? b.start };
    case 'bar_placed': return tieOrDone(0);
    case 'tie_made': {
      const k = b.ties.findIndex((x) => x.tie === ev.tie);
      return k < 0 ? null : tieOrDone(k + 1);
    }
    case 'bar_done': return nextBar(i);
    default: return null;
  }
}

// The last event the twin's per-bar states say the execution reported, for a dashboard that
// opens in the middle of it: {kind, bar, tie, at (RFC 3339 time of the bar's last change, or
// the execution's acceptance)}. The bar in work (requested, picked, placed, tying, failed) in
// the plan's order, else the last tied bar's `bar_done`, else `program_accepted`. A bar that
// failed is shown where the pause says (its tie), else after its last tie made, else placed
// (where the cell finds a displaced bar).
export function eventFromTwin(tl, twinBars, execution) {
  if (execution?.state === 'succeeded') return { kind: 'program_complete', at: execution.finished_at ?? null };
  const byBar = new Map((twinBars || []).map((b) => [b.bar, b]));
  let last = { kind: 'program_accepted', at: execution?.accepted_at ?? null };
  for (const b of tl.bars.filter(isPlanned)) {
    const t = byBar.get(b.bar);
    const at = t?.updated_at ?? null;
    const tieK = (k) => ({ kind: 'tie_made', bar: b.bar, tie: b.ties[k - 1].tie, at });
    const done = Math.min(t?.ties_done ?? 0, b.ties.length);
    switch (t?.state) {
      case 'tied': last = { kind: 'bar_done', bar: b.bar, at }; continue;
      case 'requested': return { kind: 'bar_requested', bar: b.bar, at };
      case 'picked': return { kind: 'bar_picked', bar: b.bar, at };
      case 'placed': return { kind: 'bar_placed', bar: b.bar, at };
      case 'tying': return done > 0 ? tieK(done) : { kind: 'bar_placed', bar: b.bar, at };
      case 'failed': {
        const p = execution?.pause;
        if (p && p.bar === b.bar && p.tie !== null && p.tie !== undefined && b.ties.some((x) => x.tie === p.tie)) {
          return { kind: 'tie_failed', bar: b.bar, tie: p.tie, at };
        }
        return done > 0 ? tieK(done) : { kind: 'bar_placed', bar: b.bar, at };
      }
      default: return last;  // not started yet: the ones after it neither
    }
  }
  return last;
}

// Plan seconds per wall second from the events seen, [{planT, wallMs}] in arrival order: over
// the samples of the last `windowMs` (server times), once they span `minSpanMs`; else null. The
// execution's time scale is not in its events, and the cell spends time the plan does not have
// (a bar's delivery, the grippers): this is the rate at which it goes through the plan.
export function estimateRate(samples, { windowMs = 20000, minSpanMs = 500 } = {}) {
  if (samples.length < 2) return null;
  const newest = samples[samples.length - 1];
  const oldest = samples.find((s) => newest.wallMs - s.wallMs <= windowMs);
  const span = newest.wallMs - oldest.wallMs;
  if (span < minSpanMs || newest.planT <= oldest.planT) return null;
  return ((newest.planT - oldest.planT) * 1000) / span;
}

// Until the events give the execution's own rate: real time (a real cell; the simulator's 20x
// is found from its first events within a second).
export const DEFAULT_RATE = 1;
const FRAME_MS = 33;  // at most ~30 frames a second: the machine the dashboard runs on is shared

// Drives a CellView along the execution's plan in step with its events.
export class LiveFollower {
  // `barState(barId)`: the twin's state of a bar (the bar in work is drawn in the fixture while
  // `requested`, carried while `picked`). `clock()`: ms, monotonic; `now()`: ms since the epoch
  // (server times are compared with it); `schedule(fn)`: the next frame.
  constructor(view, { barState = () => null, onFrame, clock = () => performance.now(), now = () => Date.now(),
    schedule = (fn) => requestAnimationFrame(fn) } = {}) {
    Object.assign(this, { view, barState, onFrame, clock, now, schedule });
    this.timeline = null;
    this.executionId = null;
    this.looping = false;
  }

  get active() { return this.timeline !== null; }

  // Follows execution `executionId` along `timeline` (buildTimeline of its plan), from the event
  // `ev` (eventFromTwin) at server time ev.at; `accepted`: {at} of the execution's acceptance
  // (to estimate the rate from); `paused`: the execution's pause (or null).
  begin(timeline, executionId, ev, { acceptedAt = null, pause = null, state = 'running' } = {}) {
    this.timeline = timeline;
    this.executionId = executionId;
    this.view.setTieMarkers?.(timeline.bars.flatMap((b) => b.ties));
    this.samples = [];
    this.rate = DEFAULT_RATE;
    this.paused = false;
    this.finished = false;
    const t = eventPlanTime(timeline, ev) ?? 0;
    const atMs = ev.at ? Date.parse(ev.at) : null;
    const acceptedMs = acceptedAt ? Date.parse(acceptedAt) : null;
    if (acceptedMs !== null && atMs !== null && eventKind(ev.kind) !== 'program_accepted') {
      this.samples.push({ planT: timeline.bars.find(isPlanned)?.start ?? 0, wallMs: acceptedMs });
    }
    if (atMs !== null) this.samples.push({ planT: t, wallMs: atMs });
    // The rate so far: from the acceptance to the twin's last change (a pause on the way makes it
    // low; the next events correct it).
    this.rate = estimateRate(this.samples, { windowMs: Infinity }) ?? DEFAULT_RATE;
    // The event happened `elapsed` ago: the cell has gone on since (up to the next event).
    const elapsed = atMs !== null ? Math.max(0, this.now() - atMs) : 0;
    this.anchor = { t, wall: this.clock() - elapsed };
    this.hold = nextExpected(timeline, ev)?.t ?? timeline.duration;
    this.lastEvent = { ...ev, kind: eventKind(ev.kind), t };
    const kind = eventKind(ev.kind);
    if (['succeeded', 'failed', 'cancelled'].includes(state) || kind === 'program_complete') {
      this.finish(state === 'succeeded' || kind === 'program_complete');
    } else if (pause || state === 'paused' || kind === 'tie_failed') {
      this.pause(pause?.kind ?? kind, pause ?? ev);
    }
    this.kick();
  }

  // The plan time the view shows now.
  time(clock = this.clock()) {
    if (!this.timeline) return 0;
    if (this.paused || this.finished) return this.anchor.t;
    const t = this.anchor.t + (this.rate * (clock - this.anchor.wall)) / 1000;
    return Math.max(this.anchor.t, Math.min(t, this.hold));
  }

  // An event of the followed execution ({kind, bar, tie}; `serverMs`: its server time).
  event(ev, serverMs) {
    if (!this.timeline) return;
    const kind = eventKind(ev.kind);
    if (['fault', 'estop', 'tie_failed', 'program_failed'].includes(kind)) { this.pause(kind, ev); return; }
    if (kind === 'resumed') { this.resume(); return; }
    const t = eventPlanTime(this.timeline, ev);
    if (t === null) return;
    if (Number.isFinite(serverMs)) {
      this.samples.push({ planT: t, wallMs: serverMs });
      if (this.samples.length > 400) this.samples.splice(0, this.samples.length - 200);
      this.rate = estimateRate(this.samples) ?? this.rate;
    }
    this.anchor = { t, wall: this.clock() };
    this.hold = nextExpected(this.timeline, ev)?.t ?? this.timeline.duration;
    this.lastEvent = { ...ev, kind, t };
    if (kind === 'program_complete') this.finished = true;
    this.kick();
  }

  // The execution stopped (docs/api.md, "Pausing"): the motion stops where the fault was. A tie
  // that failed: at that tie; a fault on a bar: at the cell's last event (the step after which
  // the cell found it); an e-stop or anything else: where the view is now. A second report of
  // the same pause (the bar's and the execution's event) changes nothing.
  pause(kind, where = {}) {
    if (!this.timeline) return;
    const k = eventKind(kind);
    let t = this.time();
    if (k === 'tie_failed') {
      t = eventPlanTime(this.timeline, { kind: k, bar: where.bar ?? where.bar_id, tie: where.tie ?? where.tie_id }) ?? t;
    } else if (k === 'fault' && (where.bar ?? where.bar_id) !== undefined && (where.bar ?? where.bar_id) !== null) {
      t = this.lastEvent?.t ?? t;
    }
    this.anchor = { t, wall: this.clock() };
    this.paused = true;
    this.pausedBy = k;
    this.kick();
  }

  // The execution goes on from where the view stopped.
  resume() {
    if (!this.timeline || !this.paused) return;
    this.paused = false;
    this.anchor = { t: this.anchor.t, wall: this.clock() };
    // The pause is not plan time: the rate is measured afresh from here.
    this.samples = this.samples.slice(-1).map((s) => ({ ...s, wallMs: this.now() }));
    this.kick();
  }

  // The execution ended: succeeded (the view at the plan's end) or not (where it stopped).
  finish(succeeded = true) {
    if (!this.timeline) return;
    this.anchor = { t: succeeded ? this.timeline.duration : this.time(), wall: this.clock() };
    this.finished = true;
    this.kick();
  }

  // Sets the view's tie markers again (after something else drew its own in the view).
  reattach() {
    if (!this.timeline) return;
    this.view.setTieMarkers?.(this.timeline.bars.flatMap((b) => b.ties));
    this.kick();
  }

  // Stops following (another tab, another cage): no more frames; the view is left as it is.
  stop() {
    this.timeline = null;
    this.executionId = null;
  }

  kick() {
    if (this.looping) return;
    this.looping = true;
    this.schedule(() => this.frame());
  }

  frame() {
    this.looping = false;
    if (!this.timeline) return;
    const c = this.clock();
    if (this.lastDraw !== undefined && c - this.lastDraw < FRAME_MS && this.moving(c)) {
      this.looping = true;
      this.schedule(() => this.frame());
      return;
    }
    this.lastDraw = c;
    this.draw(c);
    if (this.moving(c)) { this.looping = true; this.schedule(() => this.frame()); }
  }

  // Whether the view still moves (running and short of the next expected event).
  moving(c = this.clock()) { return !!this.timeline && !this.paused && !this.finished && this.time(c) < this.hold; }

  // Poses the robots and the bar in work at the current plan time.
  draw(c = this.clock()) {
    const tl = this.timeline;
    if (!tl) return;
    const t = this.time(c);
    const s = stateAt(tl, t);
    this.view.setState(s ? s.q : null);
    const cur = s ? tl.bars[s.barIndex] : null;
    const st = cur ? this.barState(cur.bar) : null;
    // The bar in work lies in the fixture once requested and goes with the grippers once picked
    // (the twin says which); once placed it is in the cage (drawn there by the twin's colours).
    if (cur && s.pose && cur.X_placed && (st === 'requested' || st === 'picked')) {
      this.view.setMovingBar(cur.bar, s.pose, cur.X_placed, st === 'requested' ? 'requested' : 'held');
    } else {
      this.view.setMovingBar(null);
    }
    this.view.showTiesUntil?.(t);
    this.shown = { t, barIndex: s ? s.barIndex : -1, bar: cur?.bar ?? null, hold: this.hold, rate: this.rate,
      paused: this.paused, finished: this.finished, q: s ? s.q : null };
    this.onFrame?.(this.shown);
  }
}
