// The live build seen in the dashboard, end to end: the real server plans the generated mat
// `mini` (7 bars, 11 ties) with the real planner, the plan is approved, and the real cell
// simulator (build/bin/rebarcell-cell, 10x) builds it while headless chromium shows the Live
// build tab. While it runs, the bars not built yet are ghosts (not drawn in the cage), the robots'
// joints change, and the view never runs ahead of the cell's next event; a second tab opened in
// the middle starts at the bar in work; at the end the view is the twin: every bar tied and in
// the cage, every tie shown, the robots where the plan ends.
import test from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import {
  cli, startServer, launchBrowser, openDashboard, screenshotAndCheckCanvas, api, assertConsole, BUILD, uploadPlanAndApprove,
} from './harness.mjs';

const CELL_BIN = path.join(BUILD, 'bin', 'rebarcell-cell');
let server, browser;

test.before(async () => {
  server = await startServer({ workers: 1 });
  browser = await launchBrowser();
});

test.after(async () => {
  await browser?.close();
  await server?.stop();
});

// What the page's live view shows now: per bar whether it stands in the cage and in which colour
// status, the twin's state, the robots' joints, the plan time, the next expected event's time.
const sample = (page) => page.evaluate(() => {
  const { view, live, state } = window.rebarcell;
  const twin = new Map((state.twin?.bars || []).map((b) => [b.bar, b.state]));
  return {
    ex: state.twin?.execution?.state ?? null,
    ghosts: view.ghostsShown(),
    bars: [...view.bars.entries()].map(([id, b]) => ({ id, hidden: !!b.hidden, status: b.status, twin: twin.get(id) ?? null })),
    moving: view.movingBar(),
    shown: live.shown ? { t: live.shown.t, hold: live.shown.hold, q: live.shown.q, barIndex: live.shown.barIndex } : null,
    active: live.active,
  };
});

test('live build of mini with the real cell simulator: ghosts until built, the robots move in step with the events, the end matches the twin', { timeout: 600000 }, async (t) => {
  if (!existsSync(CELL_BIN)) { t.skip(`${CELL_BIN} is not built`); return; }
  const { plan } = await uploadPlanAndApprove(server, cli('cage', 'generate', 'mini'), 'mini');

  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => window.rebarcell.state.cage?.name === 'mini' && window.rebarcell.state.plan);
  await page.click('#tabs button[data-tab="live"]');
  await page.waitForFunction(() => document.getElementById('stream-status').textContent === 'live');
  // Before the cell starts: nothing built, every bar a ghost, the legend says what is what.
  const before = await sample(page);
  assert.equal(before.ghosts, true);
  assert.deepEqual(before.bars.filter((b) => !b.hidden), []);
  const legend = await page.locator('#legend').textContent();
  for (const words of ['not built yet', 'in the fixture', 'carried', 'placed', 'being tied', 'tied', 'tie made']) assert.ok(legend.includes(words), `legend: ${legend}`);

  // The user looks at the plan when the cell starts: the page turns to the Live build tab.
  await page.click('#tabs button[data-tab="plan"]');
  // The cell PC simulator builds the approved program at 10x.
  const stateDir = mkdtempSync(path.join(tmpdir(), 'rebarcell-live-cell-'));
  let cellLog = '';
  const cell = spawn(CELL_BIN, ['--server', server.base, '--token', server.cell, '--cell', server.cellName,
    '--state-dir', stateDir, '--time-scale', '10', '--once', '--poll-wait-s', '5'], { stdio: ['ignore', 'pipe', 'pipe'] });
  cell.stdout.on('data', (d) => { cellLog += d; });
  cell.stderr.on('data', (d) => { cellLog += d; });
  const exited = new Promise((r) => cell.on('exit', (code) => r(code)));
  let code = null;
  exited.then((c) => { code = c; });
  const samples = [];
  let page2 = null;
  try {
    await page.waitForFunction(() => window.rebarcell.state.tab === 'live', null, { timeout: 60000 });
    while (code === null) {
      const s = await sample(page);
      samples.push(s);
      // A second tab opened in the middle of the execution (two bars tied) starts at the bar in work.
      if (!page2 && s.bars.filter((b) => b.twin === 'tied').length >= 2 && s.ex === 'running') {
        page2 = await openDashboard(browser, server, server.engineer);
        await page2.waitForFunction(() => window.rebarcell.state.tab === 'live' && window.rebarcell.live.shown, null, { timeout: 30000 });
        const first = await page2.evaluate(() => ({ ev: window.rebarcell.live.lastEvent, index: window.rebarcell.live.shown.barIndex,
          twin: window.rebarcell.state.twin.bars.map((b) => [b.bar, b.state]) }));
        page2.first = first;
      }
      await new Promise((r) => setTimeout(r, 100));
    }
  } finally {
    if (code === null) { cell.kill('SIGTERM'); await exited; }
    rmSync(stateDir, { recursive: true, force: true });
  }
  assert.equal(code, 0, `rebarcell-cell exited ${code}:\n${cellLog}`);

  // While it ran: never a bar drawn in the cage before the twin has it placed, and every bar the
  // twin has in the cage drawn there; the ghosts on; the robots moved; the view never passed the
  // next event it expected, and went only forwards.
  const running = samples.filter((s) => s.ex === 'running' && s.shown);
  assert.ok(running.length >= 20, `only ${running.length} samples while the execution ran`);
  for (const s of running) {
    assert.equal(s.ghosts, true);
    for (const b of s.bars) {
      const inCage = ['placed', 'tying', 'tied'].includes(b.twin);
      assert.equal(b.hidden, !inCage, `bar ${b.id} (${b.twin}) ${b.hidden ? 'not drawn' : 'drawn'} in the cage`);
      if (inCage) assert.equal(b.status, b.twin);
    }
    assert.ok(s.shown.t <= s.shown.hold + 1e-9, `the view at ${s.shown.t} s is past the next event (${s.shown.hold} s)`);
  }
  for (let i = 1; i < running.length; i++) assert.ok(running[i].shown.t >= running[i - 1].shown.t - 1e-9, 'the view went back in time');
  const poses = new Set(running.map((s) => s.shown.q.map((v) => v.toFixed(4)).join(',')));
  assert.ok(poses.size >= 10, `the robots took only ${poses.size} distinct poses while the execution ran`);
  assert.ok(running.some((s) => s.moving?.phase === 'held'), 'no bar was ever seen carried');
  assert.ok(running.some((s) => s.bars.some((b) => b.twin === 'tied')) && running.some((s) => s.bars.some((b) => b.hidden)),
    'never saw the cage half built');
  // The tab opened in the middle started where the cell was, not at the first bar.
  assert.ok(page2, 'the second tab was not opened while the execution ran');
  assert.notEqual(page2.first.ev.kind, 'program_accepted', JSON.stringify(page2.first));
  assert.ok(page2.first.index >= 2, `the second tab started at bar index ${page2.first.index}: ${JSON.stringify(page2.first)}`);

  // The end: the view is the twin. Every bar tied and in the cage, every tie shown, the robots
  // where the plan ends, the view at the plan's end.
  await page.waitForFunction(() => window.rebarcell.state.twin?.execution?.state === 'succeeded' && window.rebarcell.live.finished, null, { timeout: 30000 });
  await page.waitForTimeout(300);
  const end = await sample(page);
  assert.deepEqual(end.bars.filter((b) => b.twin !== 'tied' || b.hidden || b.status !== 'tied'), []);
  assert.equal(end.moving, null);
  const tl = await page.evaluate(() => {
    const l = window.rebarcell.live;
    return { duration: l.timeline.duration, lastQ: l.timeline.q[l.timeline.q.length - 1], ties: window.rebarcell.view.tieMesh?.count ?? 0,
      text: document.getElementById('live-follow').textContent, build: document.getElementById('build-text').textContent };
  });
  assert.equal(end.shown.t, tl.duration);
  assert.deepEqual(end.shown.q, tl.lastQ);
  assert.equal(tl.ties, 11);
  assert.match(tl.build, /^7 of 7 bars tied, 11 of 11 ties/);
  assert.match(tl.text, /the build is finished/);
  const lit = await screenshotAndCheckCanvas(page, 'e2e-live-cell-end');
  assert.ok(lit > 100, `the 3D canvas looks blank (${lit})`);
  assertConsole(page);
  assertConsole(page2);
  await page2.context().close();
  await page.context().close();
});
