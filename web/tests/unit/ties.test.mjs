// Ties in the playback (web/js/playback.js + the dashboard's forward kinematics, web/js/fk.js) on
// the plan the real planner makes for the generated cage `mini` (7 bars, 11 ties; it plans and
// verifies completely): every tie of the cage appears once, when its dwell ends, and where the
// JS FK puts the tying robot's TCP at the dwell, which is the tie's place in the cell
// (X_CellCage · X_CageTie from the cage file and the server's placement).
import test from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, writeFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { buildTimeline } from '../../js/playback.js';
import { prepareCell, robotFrames, DOF_PER_ROBOT } from '../../js/fk.js';
import { startServer, placementOf, cli, CELL_PATH } from '../server.mjs';

const prepared = prepareCell(JSON.parse(readFileSync(CELL_PATH, 'utf8')));

function rotate(q, v) {  // unit quaternion [w, x, y, z] applied to v
  const [w, x, y, z] = q;
  const t = [2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])];
  return [v[0] + w * t[0] + (y * t[2] - z * t[1]), v[1] + w * t[1] + (z * t[0] - x * t[2]), v[2] + w * t[2] + (x * t[1] - y * t[0])];
}

const dir = mkdtempSync(path.join(tmpdir(), 'rebarcell-ties-'));
const text = cli('cage', 'generate', 'mini');
const cage = JSON.parse(text);
let placement;
{
  const server = await startServer({ workers: 0 });
  try { ({ placement } = await placementOf(server, text, 'mini')); } finally { await server.stop(); }
}
const cagePath = path.join(dir, 'mini.json');
writeFileSync(cagePath, text);
const planPath = path.join(dir, 'plan.json');
cli('plan', cagePath, '--threads', '2', '--seed', '1', '-o', planPath);
const plan = JSON.parse(readFileSync(planPath, 'utf8'));
rmSync(dir, { recursive: true, force: true });

test('mini plans and verifies completely (precondition)', () => {
  assert.equal(plan.report.verified, true);
  assert.equal(plan.report.bars_planned, cage.bars.length);
});

test('every tie appears once, when its dwell ends, where the tying TCP is: at the tie', () => {
  const tl = buildTimeline(plan);
  const ties = tl.bars.flatMap((b) => b.ties);
  const expected = cage.supplementary.ties.map((t) => t.id).sort((a, b) => a - b);
  assert.deepEqual(ties.map((t) => t.tie).sort((a, b) => a - b), expected);
  for (const b of plan.bars) {
    const entry = tl.bars.find((x) => x.bar === b.bar_id);
    for (const ev of b.tie_events) {
      const tie = entry.ties.find((x) => x.tie === ev.tie_id);
      assert.equal(tie.t, entry.start + ev.t_s + ev.dwell_s);
      const r = tie.robot - 1;
      assert.equal(prepared.robots[r].role, 'tie', `tie ${ev.tie_id} is made by robot ${tie.robot}, not the tying robot`);
      const F = robotFrames(prepared, r, tie.q.slice(r * DOF_PER_ROBOT, (r + 1) * DOF_PER_ROBOT));
      const X_CageTie = cage.supplementary.ties.find((x) => x.id === ev.tie_id).X_CageTie;
      const p = rotate(placement.quat_wxyz, X_CageTie.xyz_m).map((v, k) => v + placement.xyz_m[k]);
      const d = Math.hypot(F.tcp[3] - p[0], F.tcp[7] - p[1], F.tcp[11] - p[2]);
      assert.ok(d < 1e-4, `tie ${ev.tie_id} (${b.mark}): the tying TCP is ${d} m from the tie`);
    }
  }
});
