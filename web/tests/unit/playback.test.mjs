// Plan playback (web/js/playback.js) on a plan the real planner makes (`rebarcell plan` on a
// one-bar subset of rc1, planned at test time): the timeline follows the document, the cell's
// state at a waypoint's time is that waypoint, the bar's phases come in the order the cell
// works, and, checked with the dashboard's forward kinematics (web/js/fk.js), the bar moves
// rigidly with every gripper that holds it, as the planner's bar poses say.
import test from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, writeFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { buildTimeline, segmentWaypoints, stateAt, waypointAt } from '../../js/playback.js';
import { prepareCell, robotFrames, multiply, DOF_PER_ROBOT } from '../../js/fk.js';
import { subsetCage, idsOf } from '../fixtures.mjs';
import { startServer, placementOf, cli, CELL_PATH } from '../server.mjs';

const cell = JSON.parse(readFileSync(CELL_PATH, 'utf8'));
const prepared = prepareCell(cell);

// The plan of rc1's stirrup D-2 alone (seed 1), made by the planner now. The subset is pinned
// where the whole rc1 stands in the cell (the server's default placement of rc1).
async function planOneBar() {
  const dir = mkdtempSync(path.join(tmpdir(), 'rebarcell-playback-'));
  const server = await startServer({ workers: 0 });
  try {
    const text = cli('cage', 'generate', 'rc1');
    const { placement } = await placementOf(server, text, 'rc1');
    const rc1 = JSON.parse(text);
    const cage = subsetCage(rc1, idsOf(rc1, ['D-2']), 'rc1-D-2');
    cage.X_CellCage = placement;
    const cagePath = path.join(dir, 'cage.json');
    writeFileSync(cagePath, JSON.stringify(cage));
    const planPath = path.join(dir, 'plan.json');
    cli('plan', cagePath, '--threads', '1', '--seed', '1', '-o', planPath);
    return JSON.parse(readFileSync(planPath, 'utf8'));
  } finally {
    await server.stop();
    rmSync(dir, { recursive: true, force: true });
  }
}

function poseMatrix(p) {
  const [w, x, y, z] = p.quat_wxyz;
  return [
    1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y), p.xyz_m[0],
    2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x), p.xyz_m[1],
    2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y), p.xyz_m[2],
    0, 0, 0, 1,
  ];
}

function invertRigid(X) {
  const R = [X[0], X[4], X[8], X[1], X[5], X[9], X[2], X[6], X[10]];  // transpose
  const t = [X[3], X[7], X[11]];
  const ti = [0, 1, 2].map((r) => -(R[r * 3] * t[0] + R[r * 3 + 1] * t[1] + R[r * 3 + 2] * t[2]));
  return [R[0], R[1], R[2], ti[0], R[3], R[4], R[5], ti[1], R[6], R[7], R[8], ti[2], 0, 0, 0, 1];
}

const plan = await planOneBar();

test('the planner planned the one-bar cage (precondition of the checks below)', () => {
  assert.equal(plan.bars.length, 1);
  assert.equal(plan.bars[0].status, 'success', plan.bars[0].message);
  assert.equal(plan.report.verified, true);
});

test('timeline: every waypoint in order, times from the document, phases fixture → held → placed', () => {
  const tl = buildTimeline(plan);
  const wps = plan.bars[0].segments.flatMap((s) => segmentWaypoints(s));
  assert.equal(tl.t.length, wps.length);
  assert.equal(tl.bars.length, 1);
  assert.equal(tl.bars[0].planned, true);
  assert.equal(tl.bars[0].mark, 'D-2');
  for (let i = 0; i < wps.length; i++) {
    assert.equal(tl.t[i], wps[i].t_s);
    if (i) assert.ok(tl.t[i] >= tl.t[i - 1], `time goes back at waypoint ${i}`);
  }
  assert.equal(tl.duration, wps[wps.length - 1].t_s);
  // Phases never go back: the bar lies in the fixture, is carried, then stays in place.
  const order = { fixture: 0, held: 1, placed: 2 };
  for (let i = 1; i < tl.phase.length; i++) assert.ok(order[tl.phase[i]] >= order[tl.phase[i - 1]], `phase ${tl.phase[i - 1]} -> ${tl.phase[i]} at ${i}`);
  assert.deepEqual([...new Set(tl.phase)], ['fixture', 'held', 'placed']);
  // The placed pose is the pose of the bar in the first bar_in_place segment.
  const firstPlaced = segmentWaypoints(plan.bars[0].segments.find((s) => s.bar_in_place))[0].bar;
  assert.deepEqual(tl.bars[0].X_placed, firstPlaced);
});

test('stateAt a waypoint time is that waypoint; between two it is on the joint-space line', () => {
  const tl = buildTimeline(plan);
  for (let i = 0; i < tl.t.length; i += 37) {
    const k = waypointAt(tl, tl.t[i]);
    assert.equal(tl.t[k], tl.t[i]);
    const s = stateAt(tl, tl.t[i]);
    assert.deepEqual(s.q, tl.q[k]);
    if (k + 1 < tl.t.length && tl.t[k + 1] > tl.t[k]) {
      const mid = stateAt(tl, (tl.t[k] + tl.t[k + 1]) / 2);
      for (let j = 0; j < 27; j++) assert.ok(Math.abs(mid.q[j] - (tl.q[k][j] + tl.q[k + 1][j]) / 2) < 1e-12);
    }
  }
});

test('JS forward kinematics: while the bar is carried it moves rigidly with every gripper holding it', () => {
  let checked = 0;
  for (const seg of plan.bars[0].segments.filter((x) => x.motion === 'bar_carry')) {
    for (const robot of seg.gripping) {
      const r = robot - 1;
      let X_TcpBar0 = null;
      for (const wp of segmentWaypoints(seg)) {
        const F = robotFrames(prepared, r, wp.q.slice(r * DOF_PER_ROBOT, (r + 1) * DOF_PER_ROBOT));
        const X_TcpBar = multiply(invertRigid(F.tcp), poseMatrix(wp.bar));
        if (!X_TcpBar0) { X_TcpBar0 = X_TcpBar; continue; }
        for (const i of [3, 7, 11]) {
          assert.ok(Math.abs(X_TcpBar[i] - X_TcpBar0[i]) < 2e-4,
            `${seg.kind}: robot ${robot}'s grip on the bar slips by ${X_TcpBar[i] - X_TcpBar0[i]} m`);
        }
        for (const i of [0, 1, 2, 4, 5, 6, 8, 9, 10]) assert.ok(Math.abs(X_TcpBar[i] - X_TcpBar0[i]) < 1e-3);
        checked++;
      }
    }
  }
  assert.ok(checked > 100, `only ${checked} gripping waypoints checked`);
});

test('a failed bar has no motion: it is listed, not planned, and takes no time', () => {
  const doc = structuredClone(plan);
  const failed = { ...doc.bars[0], bar_id: 99, mark: 'X-1', status: 'no_place_configuration', message: 'why', segments: [], tie_events: [] };
  doc.bars = [failed, doc.bars[0]];
  const tl = buildTimeline(doc);
  assert.equal(tl.bars.length, 2);
  assert.equal(tl.bars[0].planned, false);
  assert.equal(tl.bars[0].message, 'why');
  assert.equal(tl.bars[0].start, tl.bars[1].start);
  assert.equal(tl.barIndex[0], 1);
});
