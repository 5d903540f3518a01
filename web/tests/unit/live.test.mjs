// The live build (web/js/live.js) on a plan the real planner makes (`rebarcell plan mini`, the
// 7-bar mat with 11 ties, planned at test time) and its program (`rebarcell export --format
// program`, what the cell PC executes): each cell event maps to the plan time at which the
// program makes it happen, the events expected next walk the program's order, a dashboard
// opened in the middle of an execution starts at the bar in work, and the follower never runs
// the robots past the next event it expects.
import test from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { buildTimeline, stateAt } from '../../js/playback.js';
import { eventPlanTime, nextExpected, eventFromTwin, estimateRate, LiveFollower, DEFAULT_RATE } from '../../js/live.js';
import { cli, CELL_PATH } from '../server.mjs';

function planMini() {
  const dir = mkdtempSync(path.join(tmpdir(), 'rebarcell-live-'));
  try {
    const planPath = path.join(dir, 'plan.json');
    cli('plan', 'mini', '--cell', CELL_PATH, '--threads', '2', '--seed', '1', '-o', planPath);
    cli('export', planPath, '--format', 'program', '--cell', CELL_PATH, '-o', path.join(dir, 'program'));
    return {
      plan: JSON.parse(readFileSync(planPath, 'utf8')),
      program: JSON.parse(readFileSync(path.join(dir, 'program', 'program.json'), 'utf8')),
    };
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
}

const { plan, program } = planMini();
const tl = buildTimeline(plan);

// The events the cell makes for a bar of the program and when, in the bar's own plan time (the
// rules of docs/cell-simulator.md, "Execute", and tools/rebarcell-cell/timeline.cc, without the
// delivery and gripper time the plan does not have): bar_picked when its first gripper closes,
// bar_placed after the first step that leaves it in place, tie_made after each tie step,
// bar_done after its last step.
function programEvents(bar) {
  const out = [{ kind: 'bar_requested', bar: bar.bar_id, t: 0 }];
  let picked = false, placed = false, end = 0;
  for (const st of bar.steps) {
    end = Math.max(end, st.t_end_s);
    if (st.kind === 'close_gripper' && !picked) { picked = true; out.push({ kind: 'bar_picked', bar: bar.bar_id, t: st.t_start_s }); }
    if (st.kind === 'tie') out.push({ kind: 'tie_made', bar: bar.bar_id, tie: st.tie_id, t: st.t_end_s });
    if (!placed && st.after.phase === 'in_place') { placed = true; out.push({ kind: 'bar_placed', bar: bar.bar_id, t: st.t_end_s }); }
  }
  out.push({ kind: 'bar_done', bar: bar.bar_id, t: end });
  return out;
}

test('the planner planned mini completely (precondition of the checks below)', () => {
  assert.equal(plan.report.verified, true, JSON.stringify(plan.report.failed));
  assert.equal(tl.bars.length, 7);
  assert.equal(program.bars.length, 7);
  assert.equal(tl.bars.reduce((n, b) => n + b.ties.length, 0), 11);
});

test('each cell event maps to the plan time at which the program makes it happen', () => {
  let checked = 0;
  program.bars.forEach((pb, i) => {
    const b = tl.bars[i];
    assert.equal(b.bar, pb.bar_id);
    for (const ev of programEvents(pb)) {
      const t = eventPlanTime(tl, ev);
      assert.ok(Math.abs(t - (b.start + ev.t)) < 1e-9, `bar ${b.mark} ${ev.kind}${ev.tie !== undefined ? ` ${ev.tie}` : ''}: ${t - b.start} s, the program ${ev.t} s`);
      checked++;
    }
  });
  assert.equal(checked, 7 * 4 + 11);
  assert.equal(eventPlanTime(tl, { kind: 'program_accepted' }), 0);
  assert.equal(eventPlanTime(tl, { kind: 'program_complete' }), tl.duration);
  // The older names mean the same.
  const b = tl.bars.find((x) => x.ties.length);
  assert.equal(eventPlanTime(tl, { kind: 'tie_done', bar: b.bar, tie: b.ties[0].tie }), b.ties[0].t);
  assert.equal(eventPlanTime(tl, { kind: 'bar_tied', bar: b.bar }), b.end);
  // A bar this plan does not have, a tie it does not have, or an event that is no place on the plan.
  assert.equal(eventPlanTime(tl, { kind: 'bar_picked', bar: 999 }), null);
  assert.equal(eventPlanTime(tl, { kind: 'tie_made', bar: b.bar, tie: 9999 }), null);
  assert.equal(eventPlanTime(tl, { kind: 'estop' }), null);
});

test('the event expected next walks the program: every bar requested, picked, placed, tied tie by tie, done; then complete', () => {
  const expected = [{ kind: 'program_accepted' }, ...program.bars.flatMap(programEvents)
    .map(({ kind, bar, tie }) => (tie === undefined ? { kind, bar } : { kind, bar, tie })), { kind: 'program_complete' }];
  let ev = expected[0];
  const walked = [ev];
  let t = eventPlanTime(tl, ev);
  for (let n = nextExpected(tl, ev); n; n = nextExpected(tl, ev)) {
    assert.ok(n.t >= t - 1e-9, `${n.kind} at ${n.t} s comes before the previous event (${t} s)`);
    assert.equal(n.t, eventPlanTime(tl, n));
    t = n.t;
    ev = n.tie === undefined ? (n.bar === undefined ? { kind: n.kind } : { kind: n.kind, bar: n.bar }) : { kind: n.kind, bar: n.bar, tie: n.tie };
    walked.push(ev);
  }
  assert.deepEqual(walked, expected);
});

test('opened in the middle of an execution: the view starts at the bar in work, where the twin says it is', () => {
  const ids = tl.bars.map((b) => b.bar);
  const twin = (states) => ids.map((bar, i) => ({ bar, state: states[i] ?? 'approved', ties_done: 0, ties_total: tl.bars[i].ties.length, updated_at: '2026-12-14T04:00:00.000Z' }));
  const ex = { id: 3, state: 'running', accepted_at: '2026-12-14T03:59:00.000Z', pause: null };
  assert.deepEqual(eventFromTwin(tl, twin([]), ex), { kind: 'program_accepted', at: ex.accepted_at });
  assert.equal(eventFromTwin(tl, twin(['tied', 'requested']), ex).kind, 'bar_requested');
  assert.equal(eventFromTwin(tl, twin(['tied', 'requested']), ex).bar, ids[1]);
  assert.equal(eventFromTwin(tl, twin(['tied', 'tied', 'picked']), ex).kind, 'bar_picked');
  assert.equal(eventFromTwin(tl, twin(['placed']), ex).kind, 'bar_placed');
  assert.deepEqual(eventFromTwin(tl, twin(['tied', 'tied']), ex), { kind: 'bar_done', bar: ids[1], at: '2026-12-14T04:00:00.000Z' });
  const k = tl.bars.findIndex((b) => b.ties.length >= 2);
  const tying = twin(ids.map((_, i) => (i < k ? 'tied' : i === k ? 'tying' : 'approved')));
  tying[k].ties_done = 2;
  assert.deepEqual(eventFromTwin(tl, tying, ex), { kind: 'tie_made', bar: ids[k], tie: tl.bars[k].ties[1].tie, at: tying[k].updated_at });
  // A tie failed: the execution's pause names it.
  tying[k].state = 'failed';
  const paused = { ...ex, state: 'paused', pause: { kind: 'tie_failed', bar: ids[k], tie: tl.bars[k].ties[2]?.tie ?? tl.bars[k].ties[1].tie, message: 'x' } };
  assert.deepEqual(eventFromTwin(tl, tying, paused), { kind: 'tie_failed', bar: ids[k], tie: paused.pause.tie, at: tying[k].updated_at });
  assert.equal(eventFromTwin(tl, twin(ids.map(() => 'tied')), { ...ex, state: 'succeeded' }).kind, 'program_complete');
});

test('the rate: plan seconds per wall second over the last 20 s of events, once they span half a second', () => {
  assert.equal(estimateRate([]), null);
  assert.equal(estimateRate([{ planT: 0, wallMs: 0 }, { planT: 4, wallMs: 200 }]), null);  // too short
  assert.equal(estimateRate([{ planT: 0, wallMs: 0 }, { planT: 40, wallMs: 2000 }]), 20);
  // Only the last 20 s count (an earlier, slower stretch is forgotten).
  assert.equal(estimateRate([{ planT: 0, wallMs: 0 }, { planT: 10, wallMs: 10000 }, { planT: 210, wallMs: 20000 }, { planT: 410, wallMs: 30000 }]), 20);
});

// A view that records what the follower did, and a clock the test moves.
function harness() {
  const calls = { state: [], moving: [] };
  const view = {
    setState: (q) => calls.state.push(q), setMovingBar: (bar, pose, X, phase) => calls.moving.push(bar === null ? null : { bar, phase }),
    setTieMarkers: (ties) => { calls.ties = ties; }, showTiesUntil: (t) => { calls.tiesUntil = t; },
  };
  const clock = { ms: 1000 };
  const frames = [];
  const twin = new Map();
  const f = new LiveFollower(view, {
    barState: (id) => twin.get(id) ?? null, clock: () => clock.ms, now: () => 1_800_000_000_000 + clock.ms,
    schedule: (fn) => frames.push(fn),
  });
  // One frame (the clock stands still within it: a follower that still moves asks for another).
  const run = () => { for (const fn of frames.splice(0)) fn(); };
  const advance = (ms) => { clock.ms += ms; run(); };
  return { f, view, calls, clock, run, advance, twin, serverMs: () => 1_800_000_000_000 + clock.ms };
}

test('the follower jumps to each event, plays on at the estimated rate and never passes the next expected event', () => {
  const h = harness();
  const b0 = tl.bars[0];
  h.f.begin(tl, 1, { kind: 'program_accepted', at: null });
  h.run();
  assert.equal(h.f.time(), 0);
  assert.equal(h.f.hold, b0.start);  // waits for the first bar to be requested
  assert.equal(h.calls.ties.length, 11);
  h.twin.set(b0.bar, 'requested');
  h.f.event({ kind: 'bar_requested', bar: b0.bar }, h.serverMs());
  assert.equal(h.f.hold, b0.picked);
  assert.equal(h.f.rate, DEFAULT_RATE);
  h.advance(1000);
  assert.ok(Math.abs(h.f.time() - Math.min(b0.picked, b0.start + DEFAULT_RATE)) < 1e-9);
  assert.deepEqual(h.calls.moving.at(-1), { bar: b0.bar, phase: 'requested' });  // lies in the fixture
  // Picked 1 s later (wall): the rate is now measured from the two events.
  h.twin.set(b0.bar, 'picked');
  h.f.event({ kind: 'bar_picked', bar: b0.bar }, h.serverMs());
  assert.equal(h.f.time(), b0.picked);
  assert.ok(Math.abs(h.f.rate - (b0.picked - b0.start)) < 1e-9, `rate ${h.f.rate}`);
  h.advance(50);  // the next frame (at most ~30 a second)
  assert.deepEqual(h.calls.moving.at(-1), { bar: b0.bar, phase: 'held' });
  // Long after the place segment should have ended, the view waits at its end for bar_placed.
  const qsBefore = h.calls.state.length;
  h.advance(100);
  assert.ok(h.calls.state.length > qsBefore, 'no frame while the execution runs');
  assert.ok(h.f.time() > b0.picked && h.f.time() < b0.placed, 'the robots do not move on between events');
  h.advance(1e7);
  assert.equal(h.f.time(), b0.placed);
  assert.equal(h.f.moving(), false);
  const atHold = h.calls.state.at(-1);
  assert.deepEqual(atHold, stateAt(tl, b0.placed).q);
  h.advance(5000);
  assert.equal(h.f.time(), b0.placed, 'ran past the next expected event');
  // Placed: the bar is in the cage, no longer drawn with the robots; the next hold is its first tie.
  h.twin.set(b0.bar, 'placed');
  h.f.event({ kind: 'bar_placed', bar: b0.bar }, h.serverMs());
  h.run();
  assert.equal(h.calls.moving.at(-1), null);
  assert.equal(h.f.hold, b0.ties.length ? b0.ties[0].t : b0.end);
  // The cell is ahead of the view (events in one batch): the view jumps.
  const last = tl.bars[tl.bars.length - 1];
  h.f.event({ kind: 'bar_done', bar: last.bar }, h.serverMs());
  h.run();
  assert.equal(h.f.time(), last.end);
  h.f.event({ kind: 'program_complete' }, h.serverMs());
  h.advance(1000);
  assert.equal(h.f.time(), tl.duration);
  assert.equal(h.calls.tiesUntil, tl.duration);
  assert.equal(h.f.finished, true);
});

test('paused: the motion stops where the fault was (a failed tie at that tie, a fault on a bar at the last event); resumed: it goes on', () => {
  const h = harness();
  const k = tl.bars.findIndex((b) => b.ties.length >= 2);
  const b = tl.bars[k];
  h.f.begin(tl, 1, { kind: 'bar_placed', bar: b.bar, at: null });
  h.f.event({ kind: 'tie_made', bar: b.bar, tie: b.ties[0].tie }, h.serverMs());
  h.advance(300);
  h.f.event({ kind: 'tie_failed', bar: b.bar, tie: b.ties[1].tie }, h.serverMs());
  h.run();
  assert.equal(h.f.time(), b.ties[1].t);
  h.advance(1e6);
  assert.equal(h.f.time(), b.ties[1].t, 'moved while paused');
  h.f.pause('tie_failed', { bar_id: b.bar, tie_id: b.ties[1].tie });  // the execution's event: the same place
  assert.equal(h.f.time(), b.ties[1].t);
  // Resumed: the cell makes the tie again; the view waits for it there, then goes on.
  h.f.resume();
  h.advance(400);
  assert.equal(h.f.time(), b.ties[1].t);
  h.f.event({ kind: 'tie_made', bar: b.bar, tie: b.ties[1].tie }, h.serverMs());
  h.advance(400);
  assert.ok(h.f.time() > b.ties[1].t, 'did not go on after the tie was made');
  // A bar found displaced after it was placed: the view goes back to the placed event.
  const h2 = harness();
  const b1 = tl.bars[1];
  h2.f.begin(tl, 1, { kind: 'bar_picked', bar: b1.bar, at: null });
  h2.f.event({ kind: 'bar_placed', bar: b1.bar }, h2.serverMs());
  h2.advance(2000);
  assert.ok(h2.f.time() > b1.placed);
  h2.f.event({ kind: 'fault', bar: b1.bar }, h2.serverMs());
  h2.advance(2000);
  assert.equal(h2.f.time(), b1.placed);
  // An e-stop: where the view is.
  const h3 = harness();
  h3.f.begin(tl, 1, { kind: 'bar_picked', bar: b1.bar, at: null });
  h3.advance(1500);
  const t = h3.f.time();
  h3.f.pause('estop');
  h3.advance(5000);
  assert.equal(h3.f.time(), t);
});

test('opened in the middle: the view catches up with the time elapsed since the last event, up to the next one', () => {
  const h = harness();
  const b = tl.bars[2];
  const now = h.serverMs();
  // Accepted 30 s ago; bar 3 picked 1 s ago: rate from the two, the robots 1 s further on.
  const acceptedAt = new Date(now - 30000).toISOString();
  const at = new Date(now - 1000).toISOString();
  h.f.begin(tl, 1, { kind: 'bar_picked', bar: b.bar, at }, { acceptedAt });
  const rate = (b.picked - tl.bars[0].start) / 29;
  assert.ok(Math.abs(h.f.rate - rate) < 1e-6, `${h.f.rate} vs ${rate}`);
  assert.ok(Math.abs(h.f.time() - Math.min(b.placed, b.picked + rate)) < 1e-6);
});
