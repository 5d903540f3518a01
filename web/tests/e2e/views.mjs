// Screenshots of each view of the dashboard at 1280x800 in headless chromium, against the real
// server and planner (temporary database), for a person to look at: the cage list with rc6 open,
// planning rc1 in progress (failures listed as they happen), the plan review with playback of
// mini, and the live build of mini (a simulated cell posts events; a fault pauses it).
// Run it after a build: node web/tests/e2e/views.mjs [OUT_DIR] (default build/test-artifacts/views).
// Not a test: it asserts nothing and is not registered in ctest.
import path from 'node:path';
import { mkdirSync } from 'node:fs';
import { cli, startServer, launchBrowser, openDashboard, api, ARTIFACTS, waitForJob } from './harness.mjs';

const out = process.argv[2] || path.join(ARTIFACTS, 'views');
mkdirSync(out, { recursive: true });
const server = await startServer({ workers: 1 });
const browser = await launchBrowser();
const shot = async (page, name) => {
  await page.waitForTimeout(400);
  await page.screenshot({ path: path.join(out, `${name}.png`) });
  console.log(`wrote ${path.join(out, `${name}.png`)}`);
};
const upload = async (name) => {
  const up = await api(server, 'POST', `/api/v1/cages?name=${name}`, { body: cli('cage', 'generate', name) });
  if (up.status !== 201) throw new Error(up.text);
  return up.json;
};
const openCage = async (page, name) => {
  await page.locator('#cage-list tbody tr', { has: page.locator('td:first-child', { hasText: new RegExp(`^${name}$`) }) }).click();
  await page.waitForFunction((n) => window.rebarcell.state.cage?.name === n, name);
};
try {
  const mini = await upload('mini');
  await upload('rc1');
  await upload('rc6');
  const job = await api(server, 'POST', `/api/v1/cages/${mini.id}/plans`, { body: { seed: 1, threads: 2 } });
  const done = await waitForJob(server, job.json.id, 300);
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => document.getElementById('stream-status').textContent === 'live');
  // 1. The cage list and rc6 in the cage view.
  await openCage(page, 'rc6');
  await page.locator('#bar-table tbody tr').nth(40).click();
  await shot(page, '1-cages-rc6');
  // 2. Planning rc1, in progress.
  await openCage(page, 'rc1');
  await page.click('#tabs button[data-tab="plan"]');
  await page.click('#plan-start');
  // Once a failure is listed (or, against a server whose progress events name no finished bars,
  // at 40 %).
  await page.waitForFunction(() => {
    const j = window.rebarcell.state.job?.job;
    return j?.state === 'running' && (document.querySelectorAll('#job-failures li').length > 0 ||
      (j.progress?.total && j.progress.done / j.progress.total >= 0.4));
  }, null, { timeout: 600000 });
  await shot(page, '2-planning-rc1');
  await page.click('#tabs button[data-tab="bars"]');
  await shot(page, '2b-planning-rc1-bars');
  await page.waitForFunction(() => window.rebarcell.state.plan, null, { timeout: 600000 });
  await page.click('#tabs button[data-tab="plan"]');
  await shot(page, '2c-planned-rc1');
  // 3. Playback of mini's plan, while its last bar is tied.
  await openCage(page, 'mini');
  await page.click('#tabs button[data-tab="plan"]');
  await page.waitForFunction((id) => window.rebarcell.state.plan?.id === id, done.plan_id);
  const t = await page.evaluate(() => {
    const tl = window.rebarcell.state.timeline;
    const b = tl.bars[tl.bars.length - 1];
    return b.ties.length > 1 ? b.ties[1].t + 0.5 : b.start + 1;
  });
  await page.evaluate((x) => window.rebarcell.playback.seek(x), t);
  await shot(page, '3-playback-mini');
  // 4. Live build of mini: approve, the cell pulls the program and posts events.
  const plan = await api(server, 'GET', `/api/v1/plans/${done.plan_id}`);
  await page.click('#approve');
  await page.waitForFunction(() => document.getElementById('approval').classList.contains('approved'));
  const next = await api(server, 'GET', `/api/v1/cells/${server.cellName}/next-program?wait=10&format=json`, { token: server.cell });
  const ex = await api(server, 'POST', '/api/v1/executions', { token: server.cell, body: { program_id: next.json.program_id } });
  const order = plan.json.document.bars.map((b) => ({ id: b.bar_id, ties: b.tie_events.map((e) => e.tie_id) }));
  let seq = 0;
  const events = [{ cell_seq: ++seq, kind: 'program_accepted' }];
  for (const b of order.slice(0, 3)) {
    events.push({ cell_seq: ++seq, kind: 'bar_requested', bar: b.id }, { cell_seq: ++seq, kind: 'bar_picked', bar: b.id },
      { cell_seq: ++seq, kind: 'bar_placed', bar: b.id });
    for (const tie of b.ties) events.push({ cell_seq: ++seq, kind: 'tie_made', bar: b.id, tie });
    if (!b.ties.length) events.push({ cell_seq: ++seq, kind: 'bar_done', bar: b.id });
  }
  const b3 = order[3];
  events.push({ cell_seq: ++seq, kind: 'bar_requested', bar: b3.id }, { cell_seq: ++seq, kind: 'bar_picked', bar: b3.id });
  await page.click('#tabs button[data-tab="live"]');
  await api(server, 'POST', `/api/v1/executions/${ex.json.id}/events`, { token: server.cell, body: { events } });
  await page.waitForFunction((id) => window.rebarcell.view.movingBar()?.bar === id, b3.id);  // carried
  await shot(page, '4-live-build-mini');
  await api(server, 'POST', `/api/v1/executions/${ex.json.id}/events`, { token: server.cell,
    body: { events: [{ cell_seq: ++seq, kind: 'bar_placed', bar: b3.id }, { cell_seq: ++seq, kind: 'fault', bar: b3.id, message: 'bar displaced by 14 mm' }] } });
  await page.waitForFunction(() => !document.getElementById('fault-banner').hidden);
  await shot(page, '4b-live-fault-mini');
} finally {
  await browser.close();
  await server.stop();
}
