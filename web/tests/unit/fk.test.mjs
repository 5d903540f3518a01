// The dashboard's forward kinematics (web/js/fk.js) against the C++ CellModel on shared test
// vectors: seeded random cell states within the joint limits, every frame of every robot.
import test from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { prepareCell, cellFrames, FRAMES, homeState } from '../../js/fk.js';

const ROOT = path.resolve(new URL('../../..', import.meta.url).pathname);
const BUILD = process.env.REBARCELL_BINARY_DIR || path.join(ROOT, 'build');
const CLI = path.join(BUILD, 'bin', 'rebarcell');
const CELL_PATH = path.join(ROOT, 'cells', 'default.json');
const cell = JSON.parse(readFileSync(CELL_PATH, 'utf8'));
const prepared = prepareCell(cell);

// Deterministic uniforms in [0, 1) (a 32-bit LCG): the vectors are the same on every run.
function lcg(seed) {
  let s = seed >>> 0;
  return () => { s = (Math.imul(s, 1664525) + 1013904223) >>> 0; return s / 4294967296; };
}

function randomState(rand) {
  const q = [];
  const t = cell.gantry.travel;
  for (const r of cell.robots) {
    q.push(t.x_m[0] + rand() * (t.x_m[1] - t.x_m[0]), t.y_m[0] + rand() * (t.y_m[1] - t.y_m[0]),
      t.z_m[0] + rand() * (t.z_m[1] - t.z_m[0]));
    for (const j of cell.arms[r.arm].joints) {
      q.push((j.lower_deg + rand() * (j.upper_deg - j.lower_deg)) * Math.PI / 180);
    }
  }
  return q;
}

function cppFrames(q) {
  const out = execFileSync(CLI, ['kin', 'frames', '--cell', CELL_PATH, '--q27', q.map((v) => v.toPrecision(17)).join(',')],
    { encoding: 'utf8' });
  return JSON.parse(out).robots;
}

test('JS forward kinematics matches the C++ CellModel on every frame', () => {
  const rand = lcg(20261213);
  const states = [homeState(cell)];
  for (let k = 0; k < 24; k++) states.push(randomState(rand));
  for (const [k, q] of states.entries()) {
    const expected = cppFrames(q);
    const actual = cellFrames(prepared, q);
    for (let r = 0; r < 3; r++) {
      for (const f of FRAMES) {
        const a = actual[r][f], e = expected[r][f];
        for (let i = 0; i < 16; i++) {
          assert.ok(Math.abs(a[i] - e[i]) <= 1e-9,
            `state ${k} robot ${r + 1} frame ${f} entry ${i}: js ${a[i]} vs c++ ${e[i]} (q = ${JSON.stringify(q)})`);
        }
      }
    }
  }
});
