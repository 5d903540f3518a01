// End-to-end flows of planning, plan review, approval and the live build, in Debian's chromium
// against the real server and the real planner (127.0.0.1, free port, temporary database). Each
// flow saves a screenshot under build/test-artifacts/, checks that the 3D canvas is not blank and
// fails on any console error it did not provoke on purpose.
//
// Approval and the live build need a plan that verifies. No reference cage plans completely (rc1
// will not today: helpers' STATUS.md), so the live build uses the generated 7-bar mat `mini`
// (plans and verifies completely, 11 ties) and approval uses subsets of rc1 (tests/fixtures.mjs:
// stirrups the real planner plans and verifies, pinned where they stand in the whole rc1).
import test from 'node:test';
import assert from 'node:assert/strict';
import {
  cli, startServer, launchBrowser, openDashboard, screenshotAndCheckCanvas, api, assertConsole, placementOf,
  waitForPlan, uploadPlanAndApprove,
} from './harness.mjs';
import { subsetCage, idsOf } from '../fixtures.mjs';

let server, browser, rc1Text, rc1, placement;

test.before(async () => {
  server = await startServer({ workers: 1 });
  browser = await launchBrowser();
  rc1Text = cli('cage', 'generate', 'rc1');
  rc1 = JSON.parse(rc1Text);
  ({ placement } = await placementOf(server, rc1Text, 'rc1'));
});

test.after(async () => {
  await browser?.close();
  await server?.stop();
});

// A subset of rc1 (bars by mark) pinned where those bars stand in the whole rc1, uploaded.
async function uploadSubset(marks, name) {
  const cage = subsetCage(rc1, idsOf(rc1, marks), name);
  cage.X_CellCage = placement;
  const up = await api(server, 'POST', `/api/v1/cages?name=${name}`, { body: cage });
  assert.equal(up.status, 201, up.text);
  return up.json;
}

// Plans a cage through the API (one thread) and waits for the job.
async function planThroughApi(cageId, seed = 1) {
  const job = await api(server, 'POST', `/api/v1/cages/${cageId}/plans`, { body: { seed, threads: 1 } });
  assert.equal(job.status, 202, job.text);
  return waitForPlan(server, job.json.id);
}

async function openCage(page, name) {
  await page.waitForFunction((n) => [...document.querySelectorAll('#cage-list tbody tr td:first-child')].some((td) => td.textContent === n), name, { timeout: 30000 });
  await page.locator('#cage-list tbody tr', { has: page.locator('td:first-child', { hasText: new RegExp(`^${name}$`) }) }).click();
  await page.waitForFunction((n) => window.rebarcell.state.cage?.name === n, name, { timeout: 30000 });
}

test('plan rc1: live progress to 100 %, ETA, failures with their reasons as they happen (before the plan is stored); playback; not approvable', { timeout: 480000 }, async () => {
  const page = await openDashboard(browser, server, server.engineer);
  await openCage(page, 'rc1');
  await page.click('#tabs button[data-tab="plan"]');
  await page.fill('#plan-seed', '1');
  await page.fill('#plan-threads', '2');
  // Record what the progress bar and its text show while the job runs (from the event stream).
  await page.evaluate(() => {
    window.seen = { values: [], texts: [] };
    const watch = () => {
      const v = document.getElementById('job-progress').value;
      const t = document.getElementById('job-text').textContent;
      if (window.seen.values[window.seen.values.length - 1] !== v) window.seen.values.push(v);
      if (window.seen.texts[window.seen.texts.length - 1] !== t) window.seen.texts.push(t);
    };
    new MutationObserver(watch).observe(document.getElementById('job-box'), { subtree: true, childList: true, characterData: true, attributes: true });
    setInterval(watch, 50);
    // The first failure the page lists, and what the page shows at that moment: the job's state,
    // whether a plan is open, the bar's colour in the 3D view and its row in the bar table.
    window.firstFailure = null;
    new MutationObserver(() => {
      const li = document.querySelector('#job-failures li');
      if (!li || window.firstFailure) return;
      const { state, view } = window.rebarcell;
      const bar = Number(li.dataset.bar);
      const row = document.querySelector(`#bar-table tbody tr[data-bar="${bar}"]`);
      window.firstFailure = {
        bar, seq: Number(li.dataset.seq), text: li.textContent, jobState: state.job?.job.state, planOpen: !!state.plan,
        viewStatus: view.bars.get(bar)?.status, tableStatus: row?.cells[7].textContent,
        pending: [...view.bars.values()].filter((b) => b.status === 'pending').length,
        counts: document.getElementById('job-text').textContent,
      };
    }).observe(document.getElementById('job-failures'), { childList: true, subtree: true });
  });
  await page.click('#plan-start');
  await page.waitForFunction(() => /running/.test(document.getElementById('job-text').textContent), null, { timeout: 60000 });
  await page.waitForFunction(() => [...document.querySelectorAll('#cage-list tbody tr')].some((tr) => tr.cells[0].textContent === 'rc1' && /^planning/.test(tr.cells[2].textContent)));
  // rc1 plans in 10-25 s on an idle 2-core machine; the longest bar (a threaded longitudinal bar
  // exhausting its budget) bounds it, and a loaded machine takes several times longer.
  await page.waitForFunction(() => document.getElementById('job-progress').value === 1 && !document.getElementById('plan-box').hidden, null, { timeout: 400000 });
  const seen = await page.evaluate(() => window.seen);
  const first = await page.evaluate(() => window.firstFailure);
  assert.ok(seen.values.some((v) => v > 0 && v < 1), `the progress bar never showed a partial value: ${seen.values}`);
  assert.ok(seen.texts.some((t) => /\d+ of 30 bars done \(\d+ %\)/.test(t)), `no "N of 30 bars" text: ${seen.texts.join(' | ')}`);
  assert.ok(seen.texts.some((t) => /seed 1, 2 threads/.test(t)), 'the seed and threads are not shown');
  assert.ok(seen.texts.some((t) => /about \d+ (s|min) left/.test(t)), `no estimate of the time left: ${seen.texts.join(' | ')}`);
  assert.ok(seen.texts.some((t) => /\d+ of 30 bars done \(\d+ %\): \d+ planned, [1-9]\d* failed/.test(t) && /running/.test(t)),
    `no running count of planned / failed bars: ${seen.texts.join(' | ')}`);
  // The results are what the server stored, failures included, each with its reason.
  const planId = await page.evaluate(() => window.rebarcell.state.plan.id);
  const { json: plan } = await api(server, 'GET', `/api/v1/plans/${planId}`);
  const r = plan.report;
  assert.equal(r.bars_total, 30);
  await page.waitForFunction(() => [...document.querySelectorAll('#cage-list tbody tr')].some((tr) => tr.cells[0].textContent === 'rc1' && tr.cells[2].textContent === 'planned'));
  assert.match(await page.locator('#job-text').textContent(), new RegExp(`30 of 30 bars done \\(100 %\\): ${r.bars_planned} planned, ${r.bars_failed} failed`));
  const summary = await page.locator('#plan-summary').textContent();
  assert.match(summary, new RegExp(`Success rate${Math.round((100 * r.bars_planned) / 30)} %`));
  assert.match(summary, new RegExp(`Bars planned${r.bars_planned} / 30`));
  assert.match(summary, /Cycle time\d/);
  assert.match(summary, /Ties per hour\d/);
  assert.equal(await page.locator('#plan-bars tbody tr').count(), 30);
  const failedRows = await page.locator('#plan-bars tbody tr.failed').evaluateAll((rows) =>
    rows.map((tr) => ({ bar: Number(tr.dataset.bar), reason: tr.cells[5].textContent })));
  assert.equal(failedRows.length, r.bars_failed);
  for (const f of r.failed) {
    const row = failedRows.find((x) => x.bar === f.bar);
    assert.ok(row, `failed bar ${f.mark} is not listed`);
    assert.equal(row.reason, f.reason);
    assert.ok(row.reason.length > 20, `the reason for ${f.mark} says little: ${row.reason}`);
  }
  // Failures as they happened: the first one was listed, with its reason, while the job was still
  // running and before the plan existed: the progress event that carried it comes before the
  // plan.created event in the stream (database order), and the page showed the bar red in the 3D
  // view and failed in the bar table.
  assert.ok(first, 'no failure was listed while planning');
  assert.equal(first.jobState, 'running', `the first failure was listed when the job was ${first.jobState}`);
  assert.equal(first.planOpen, false, 'the first failure was listed after the plan was open');
  const stored = r.failed.find((f) => f.bar === first.bar);
  assert.ok(stored, `the live failure of bar ${first.bar} is not a failure in the stored plan`);
  assert.ok(first.text.startsWith(`${stored.mark} — `), first.text);
  assert.ok(first.text.endsWith(stored.reason), `live: ${first.text}; stored: ${stored.reason}`);
  assert.equal(first.viewStatus, 'failed');
  assert.match(first.tableStatus, /^failed: /);
  assert.match(first.counts, /running — \d+ of 30 bars done \(\d+ %\): \d+ planned, [1-9]\d* failed/);
  const planCreatedSeq = await page.evaluate((id) => Number(document.querySelector(
    `#event-log li[data-type="plan.created"][data-plan="${id}"]`)?.dataset.seq), planId);
  assert.ok(planCreatedSeq > 0, 'the plan.created event is not in the event log');
  assert.ok(first.seq < planCreatedSeq, `the failure came with event ${first.seq}, the plan with ${planCreatedSeq}`);
  // Every bar was reported finished exactly once, and the live list is the stored one.
  const track = await page.evaluate((id) => {
    const t = [...window.rebarcell.tracks.values()].find((x) => x.job.plan_id === id);
    return t && { reported: t.reported, bars: [...t.bars.values()] };
  }, planId);
  assert.equal(track.reported, 30, 'bars_finished did not name each bar once');
  assert.equal(track.bars.length, 30);
  assert.deepEqual(track.bars.filter((b) => b.status !== 'success').map((b) => b.bar).sort((a, b) => a - b),
    r.failed.map((f) => f.bar).sort((a, b) => a - b));
  assert.equal(await page.locator('#job-failures li').count(), r.bars_failed);
  // Not verified: approval refused up front, with the reason; the server says the same (409).
  if (!r.verified) {
    assert.equal(await page.locator('#approve').isDisabled(), true);
    assert.match(await page.locator('#approval').textContent(), /Cannot be approved: not verified — \d+ of 30 bars did not plan \(first: /);
    const etag = (await api(server, 'GET', `/api/v1/plans/${planId}`)).headers.get('etag');
    const again = await api(server, 'POST', `/api/v1/plans/${planId}/approve`, { headers: { 'If-Match': etag } });
    assert.equal(again.status, 409, again.text);
    assert.match(again.json.type, /not-verified/);
  }
  // Playback: play, the cell moves; jump to a bar; scrub.
  const firstPlanned = await page.evaluate(() => window.rebarcell.state.timeline.bars.findIndex((b) => b.planned));
  assert.ok(firstPlanned >= 0, 'no bar of rc1 planned');
  await page.selectOption('#play-speed', '64');
  await page.click('#play');
  await page.waitForFunction(() => window.rebarcell.playback.t > 5, null, { timeout: 30000 });
  await page.click('#play');  // pause
  assert.equal(await page.evaluate(() => window.rebarcell.playback.playing), false);
  const lastPlanned = await page.evaluate(() => { const b = window.rebarcell.state.timeline.bars; let k = -1; b.forEach((x, i) => { if (x.planned) k = i; }); return k; });
  await page.selectOption('#play-bar', String(lastPlanned));
  assert.equal(await page.evaluate(() => window.rebarcell.playback.current), lastPlanned);
  assert.equal(await page.locator('#plan-bars tbody tr.current').getAttribute('data-index'), String(lastPlanned));
  // Bars installed before it are in place, the ones after it not yet.
  const vis = await page.evaluate((k) => {
    const { view, state } = window.rebarcell;
    return state.timeline.bars.map((b, i) => ({ i, planned: b.planned, hidden: !!view.bars.get(b.bar).hidden, status: view.bars.get(b.bar).status }));
  }, lastPlanned);
  for (const v of vis) {
    if (!v.planned) assert.equal(v.status, 'failed');
    else if (v.i < lastPlanned) assert.equal(v.hidden, false, `bar ${v.i} should be in place`);
    else if (v.i > lastPlanned) assert.equal(v.hidden, true, `bar ${v.i} should not be there yet`);
  }
  // Scrub into the carry of that bar: the bar moves with the grippers.
  const tCarry = await page.evaluate((k) => {
    const tl = window.rebarcell.state.timeline;
    for (let i = 0; i < tl.t.length; i++) if (tl.barIndex[i] === k && tl.phase[i] === 'held') return tl.t[i + 5] ?? tl.t[i];
    return null;
  }, lastPlanned);
  await page.evaluate((t) => window.rebarcell.playback.seek(t), tCarry);
  const moving = await page.evaluate(() => window.rebarcell.view.movingBar());
  const barId = await page.evaluate((k) => window.rebarcell.state.timeline.bars[k].bar, lastPlanned);
  assert.deepEqual(moving, { bar: barId, phase: 'held' });
  await page.waitForTimeout(200);
  const lit = await screenshotAndCheckCanvas(page, 'e2e-plan-rc1');
  assert.ok(lit > 100, `the 3D canvas looks blank (${lit})`);
  assertConsole(page);
  await page.context().close();
});

// Posts cell events for an execution with the cell token (what rebarcell-cell does).
async function postEvents(execution, events) {
  const res = await api(server, 'POST', `/api/v1/executions/${execution}/events`, { token: server.cell, body: { events } });
  assert.equal(res.status, 200, res.text);
  return res.json;
}

const barColour = (page, id) => page.evaluate((bar) => {
  const b = window.rebarcell.view.bars.get(bar);
  const c = b.mesh.geometry.attributes.color;
  return { status: b.status, rgb: [c.getX(b.start), c.getY(b.start), c.getZ(b.start)].map((v) => Math.round(v * 255)) };
}, id);

test('live build on mini: a simulated cell posts events, the bar is carried, then placed/tied in the cage (not built: ghosts), a fault pauses it, the stream catches up, replan the rest', async () => {
  // mini: the generated 7-bar mat that plans and verifies completely (helpers' STATUS.md).
  const text = cli('cage', 'generate', 'mini');
  const mini = JSON.parse(text);
  const { plan } = await uploadPlanAndApprove(server, text, 'mini');
  // The cell PC: pull the approved program (the server made it at approval), start an execution.
  const program = await api(server, 'GET', `/api/v1/plans/${plan.id}/program?format=json`);
  assert.equal(program.status, 200, `no program after approval: ${program.text}`);
  const next = await api(server, 'GET', `/api/v1/cells/${server.cellName}/next-program?wait=10&format=json`, { token: server.cell });
  assert.equal(next.status, 200, `no program for the cell after approval: ${next.status} ${next.text}`);
  assert.equal(next.json.plan_id, plan.id);
  const ex = await api(server, 'POST', '/api/v1/executions', { token: server.cell, body: { program_id: next.json.program_id } });
  assert.equal(ex.status, 201, ex.text);
  const execution = ex.json.id;
  // The bars in installation order, with the ties each one gets (from the plan).
  const order = plan.document.bars.map((b) => ({ id: b.bar_id, mark: b.mark, ties: b.tie_events.map((e) => e.tie_id) }));
  const first = order[0];
  const tied = order.find((b) => b.ties.length > 0);
  const rest = order.filter((b) => b !== first && b !== tied);

  const page = await openDashboard(browser, server, server.engineer);
  await openCage(page, 'mini');
  await page.click('#tabs button[data-tab="live"]');
  await page.waitForFunction(() => document.getElementById('stream-status').textContent === 'live');
  // Nothing built yet: every bar is a ghost, none stands in the cage.
  await page.waitForFunction(() => window.rebarcell.view.ghostsShown());
  assert.equal(await page.evaluate(() => [...window.rebarcell.view.bars.values()].filter((b) => !b.hidden).length), 0);
  let seq = 0;
  const ev = (kind, extra = {}) => ({ cell_seq: ++seq, kind, ...extra });
  const statusOf = (id, st) => page.waitForFunction(([i, s]) => window.rebarcell.view.bars.get(i).status === s, [id, st], { timeout: 15000 });
  await postEvents(execution, [ev('program_accepted'), ev('bar_requested', { bar: first.id }), ev('bar_picked', { bar: first.id })]);
  // Picked: carried by the robots (where the plan has it when its first gripper closes), not in the cage yet.
  await page.waitForFunction((id) => window.rebarcell.view.movingBar()?.bar === id, first.id, { timeout: 15000 });
  assert.deepEqual(await page.evaluate(() => window.rebarcell.view.movingBar()), { bar: first.id, phase: 'held' });
  assert.equal(await page.evaluate((id) => window.rebarcell.view.bars.get(id).hidden, first.id), true);
  await page.waitForFunction(() => [...document.querySelectorAll('#cage-list tbody tr')].some((tr) => tr.cells[0].textContent === 'mini' && tr.cells[2].textContent === 'building'));
  assert.match(await page.locator(`#bar-table tbody tr[data-bar="${first.id}"]`).textContent(), /picked/);
  assert.match(await page.locator('#build-text').textContent(), new RegExp(`now: ${first.mark} picked`));
  await screenshotAndCheckCanvas(page, 'e2e-live-picked');
  await postEvents(execution, [ev('bar_placed', { bar: first.id })]);
  await statusOf(first.id, 'placed');
  const placed = await barColour(page, first.id);
  assert.equal(await page.evaluate((id) => window.rebarcell.view.bars.get(id).hidden, first.id), false, 'a placed bar is not in the cage');
  await page.waitForFunction(() => window.rebarcell.view.movingBar() === null);
  await postEvents(execution, [ev('bar_done', { bar: first.id })]);
  await statusOf(first.id, 'tied');
  assert.notDeepEqual((await barColour(page, first.id)).rgb, placed.rgb, 'a tied bar looks like a placed one');
  // A bar with ties: tying while they are made, tied with the last one.
  await postEvents(execution, [ev('bar_requested', { bar: tied.id }), ev('bar_picked', { bar: tied.id }), ev('bar_placed', { bar: tied.id }),
    ev('tie_made', { bar: tied.id, tie: tied.ties[0] })]);
  await statusOf(tied.id, 'tying');
  assert.notDeepEqual((await barColour(page, tied.id)).rgb, placed.rgb, 'a bar being tied looks like a placed one');
  await postEvents(execution, tied.ties.slice(1).map((tie) => ev('tie_made', { bar: tied.id, tie })));
  await statusOf(tied.id, 'tied');
  const tiesTotal = order.reduce((n, b) => n + b.ties.length, 0);
  assert.match(await page.locator('#build-text').textContent(), new RegExp(`2 of ${order.length} bars tied, ${tied.ties.length} of ${tiesTotal} ties`));
  assert.equal(await page.locator('#build-progress').evaluate((p) => p.value), 2 / order.length);
  // The stream drops; the cell goes on meanwhile; the view catches up from the last seq.
  const next1 = rest[0];
  await page.evaluate(() => window.rebarcell.state.stream.drop());
  await page.waitForFunction(() => document.getElementById('stream-status').textContent !== 'live');
  const whileAway = await postEvents(execution, [ev('bar_requested', { bar: next1.id }), ev('bar_picked', { bar: next1.id }), ev('bar_placed', { bar: next1.id })]);
  await page.waitForFunction((x) => window.rebarcell.state.stream.lastSeq >= x, whileAway.last_event_seq, { timeout: 30000 });
  await statusOf(next1.id, 'placed');
  const logged = await page.evaluate(() => [...document.querySelectorAll('#event-log li')].map((li) => Number(li.dataset.seq)));
  assert.equal(new Set(logged).size, logged.length, 'an event was shown twice');
  // A fault: the bar is found displaced; the execution pauses; the banner says what and where.
  await postEvents(execution, [ev('fault', { bar: next1.id, message: 'bar displaced by 14 mm' })]);
  // One fault changes two topics (the bar on 'twin', the execution on 'execution', docs/api.md):
  // the banner shows the bar's failure first and the pause once the second event is in.
  await page.waitForFunction(() => {
    const b = document.getElementById('fault-banner');
    return !b.hidden && b.textContent.includes('paused');
  }, null, { timeout: 15000 });
  const banner = await page.locator('#fault-banner').textContent();
  assert.match(banner, /FAULT/);
  assert.match(banner, new RegExp(`paused: fault at bar ${next1.mark}: bar displaced by 14 mm`));
  await statusOf(next1.id, 'failed');
  assert.ok(await page.locator('#event-log li.fault').count() >= 1, 'the fault is not marked in the event log');
  const lit = await screenshotAndCheckCanvas(page, 'e2e-live-fault');
  assert.ok(lit > 100, `the 3D canvas looks blank (${lit})`);
  // Replan the rest: a new plan for the bars not tied, the displaced one flagged for a person.
  assert.equal(await page.locator('#replan').isVisible(), true);
  await page.click('#replan');
  await page.waitForFunction(() => /Replanning the rest of execution/.test(document.getElementById('replan-result').textContent), null, { timeout: 15000 });
  await page.click('#tabs button[data-tab="plan"]');
  await page.waitForFunction((id) => window.rebarcell.state.plan && window.rebarcell.state.plan.id !== id, plan.id, { timeout: 240000 });
  const replan = await page.evaluate(() => window.rebarcell.state.plan);
  const remaining = order.filter((b) => b !== first && b !== tied).map((b) => b.id);
  assert.deepEqual(replan.document.bars.map((b) => b.bar_id), remaining);
  assert.match(await page.locator('#plan-title').textContent(), new RegExp(`Flagged for a person before approving: ${next1.mark} \\(failed\\) — fault: bar displaced by 14 mm`));
  const shot = await screenshotAndCheckCanvas(page, 'e2e-live-replan');
  assert.ok(shot > 100, `the 3D canvas looks blank (${shot})`);
  assertConsole(page);
  await page.context().close();
  assert.equal(order.length, mini.bars.length);
});

test('approve: a stale ETag fails and says who approved it meanwhile; the current one succeeds; approved is immutable', async () => {
  // Two small cages the real planner plans and verifies (rc1's stirrups D-2 and D-3).
  const a = await uploadSubset(['D-2'], 'rc1-D-2');
  const b = await uploadSubset(['D-3'], 'rc1-D-3');
  const planA = await planThroughApi(a.id);
  const planB = await planThroughApi(b.id);
  const planB2 = await planThroughApi(b.id, 2);  // a second plan of cage B, for the cage's plan list
  assert.equal(planA.report.verified, true, JSON.stringify(planA.report.failed));
  assert.equal(planB.report.verified, true, JSON.stringify(planB.report.failed));
  const page = await openDashboard(browser, server, server.engineer);
  await page.click('#tabs button[data-tab="plan"]');
  // Cage A: the page holds plan A's ETag; meanwhile another engineer (Erika) approves plan A.
  await openCage(page, 'rc1-D-2');
  await page.waitForFunction((id) => window.rebarcell.state.plan?.id === id, planA.id);
  assert.equal(await page.evaluate(() => window.rebarcell.state.planEtag), planA.etag);
  assert.equal(await page.locator('#approve').isEnabled(), true);
  assert.match(await page.locator('#plan-title').textContent(), /verified/);
  // The page would hear of Erika's approval from the stream at once and disable its button; the
  // race is that she approves between this page's last event and the click: hold the stream back.
  await page.evaluate(() => window.rebarcell.state.stream.close());
  const byErika = await api(server, 'POST', `/api/v1/plans/${planA.id}/approve`, { token: server.engineer2, headers: { 'If-Match': planA.etag } });
  assert.equal(byErika.status, 200, byErika.text);
  await page.click('#approve');
  await page.waitForFunction(() => document.getElementById('approval').classList.contains('refused'));
  const refusal = await page.locator('#approval').textContent();
  assert.match(refusal, /Not approved by you: token\/\d+ \(Erika\) approved this plan at \d{4}-\d\d-\d\dT/);
  assert.match(refusal, new RegExp(`your ETag ${planA.etag.replace(/[.*+?^${}()|[\]\\]/g, '\\$&')}, now "`));
  // The page reloaded the plan: approved, immutable, no approve button to press.
  await page.waitForFunction(() => window.rebarcell.state.plan?.approval);
  assert.match(await page.locator('#plan-title').textContent(), /approved · immutable/);
  assert.equal(await page.locator('#approve').isDisabled(), true);
  await screenshotAndCheckCanvas(page, 'e2e-approve-stale');
  // Cage B: its two plans in the sidebar, newest first; the first plan is picked there to review.
  await openCage(page, 'rc1-D-3');
  const planRows = () => page.evaluate(() => [...document.querySelectorAll('#plan-list tbody tr')].map((tr) =>
    ({ id: Number(tr.dataset.plan), text: tr.textContent, selected: tr.classList.contains('selected') })));
  await page.waitForFunction((n) => document.querySelectorAll('#plan-list tbody tr').length === n, 2);
  assert.deepEqual((await planRows()).map((r) => r.id), [planB2.id, planB.id]);
  assert.match(await page.locator('#plans-title').textContent(), /^Plans of rc1-D-3$/);
  await page.click(`#plan-list tbody tr[data-plan="${planB.id}"]`);
  await page.waitForFunction((id) => window.rebarcell.state.plan?.id === id, planB.id);
  assert.equal(await page.evaluate(() => window.rebarcell.state.tab), 'plan');
  assert.match(await page.locator('#plan-title').textContent(), new RegExp(`^Plan ${planB.id} of rc1-D-3 `));
  assert.deepEqual((await planRows()).map((r) => r.selected), [false, true]);
  for (const r of await planRows()) assert.match(r.text, /1\/1verified$/, `plan ${r.id} in the list: ${r.text}`);
  // With the current ETag: approved.
  await page.click('#approve');
  await page.waitForFunction(() => document.getElementById('approval').classList.contains('approved'), null, { timeout: 30000 });
  assert.match(await page.locator('#approval').textContent(), /Approved by token\/\d+ at .* immutable/);
  assert.match(await page.locator('#plan-title').textContent(), /approved · immutable/);
  assert.equal(await page.locator('#approve').isDisabled(), true);
  const stored = await api(server, 'GET', `/api/v1/plans/${planB.id}`);
  assert.ok(stored.json.approval, 'the server has no approval');
  assert.notEqual(stored.headers.get('etag'), planB.etag, 'the ETag did not change with the approval');
  // The bars of the approved plan are approved in the twin; the cage list says so.
  await page.waitForFunction(() => (window.rebarcell.state.twin?.bars || []).every((x) => x.state === 'approved'));
  await page.waitForFunction(() => ['rc1-D-2', 'rc1-D-3'].every((n) => [...document.querySelectorAll('#cage-list tbody tr')].some((tr) => tr.cells[0].textContent === n && tr.cells[2].textContent === 'approved')));
  // The list marks the approved plan immutable, and only that one.
  await page.waitForFunction((id) => /approved · immutable/.test(document.querySelector(`#plan-list tbody tr[data-plan="${id}"]`)?.textContent), planB.id);
  const after = await planRows();
  assert.match(after.find((r) => r.id === planB.id).text, /approved · immutable$/);
  assert.doesNotMatch(after.find((r) => r.id === planB2.id).text, /approved/);
  const lit = await screenshotAndCheckCanvas(page, 'e2e-approve-current');
  assert.ok(lit > 100, `the 3D canvas looks blank (${lit})`);
  // The programs the server made at approval download byte for byte.
  const expected = [/status of 412/];  // Chromium logs the 412 of the stale approval
  assert.equal(await page.locator('#dl-json').isEnabled(), true);
  for (const [fmt, ext] of [['json', 'json'], ['rapid', 'mod'], ['bvbs', 'abs']]) {
    const want = await api(server, 'GET', `/api/v1/plans/${planB.id}/program?format=${fmt}`);
    assert.equal(want.status, 200, `${fmt}: ${want.text}`);
    const [download] = await Promise.all([page.waitForEvent('download'), page.click(`#dl-${fmt}`)]);
    assert.equal(download.suggestedFilename(), `plan-${planB.id}.${ext}`);
    const chunks = [];
    for await (const c of await download.createReadStream()) chunks.push(c);
    assert.equal(Buffer.concat(chunks).toString('utf8'), want.text, `the downloaded ${fmt} program is not the server's`);
  }
  assertConsole(page, expected);
  await page.context().close();
});
