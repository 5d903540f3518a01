// Writes docs/screenshot.png: the dashboard reviewing a real plan (headless chromium, 1280x800),
// made by the server's planner now, failures and all. A real server with a temporary database.
// Run it after a build: node web/tests/e2e/screenshot.mjs [OUT.png]
// env CAGE: mini (default: the 7-bar mat that plans completely; playback stopped while the last
// bar is tied, the ties made so far shown) or rc1 (playback stopped while a bar is carried);
// BAR=<mark> picks the bar; SEED, THREADS.
import path from 'node:path';
import { cli, startServer, launchBrowser, openDashboard, api, assertConsole, ROOT, waitForJob } from './harness.mjs';

const out = process.argv[2] || path.join(ROOT, 'docs', 'screenshot.png');
const server = await startServer({ workers: 1 });
const browser = await launchBrowser();
try {
  const name = process.env.CAGE ?? 'mini';
  const up = await api(server, 'POST', `/api/v1/cages?name=${name}`, { body: cli('cage', 'generate', name) });
  if (up.status !== 201) throw new Error(up.text);
  const job = await api(server, 'POST', `/api/v1/cages/${up.json.id}/plans`,
    { body: { seed: Number(process.env.SEED ?? 1), threads: Number(process.env.THREADS ?? 2) } });
  if (job.status !== 202) throw new Error(job.text);
  await waitForJob(server, job.json.id, 500);
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => window.rebarcell.state.plan, null, { timeout: 60000 });
  await page.click('#tabs button[data-tab="plan"]');
  await page.waitForFunction(() => document.getElementById('stream-status').textContent === 'live');
  const t = await page.evaluate(([mark, cage]) => {
    const tl = window.rebarcell.state.timeline;
    let k = tl.bars.findIndex((b) => b.planned && b.mark === mark);
    if (k < 0) tl.bars.forEach((b, i) => { if (b.planned) k = i; });
    if (cage === 'mini' && tl.bars[k].ties.length > 1) return tl.bars[k].ties[1].t + 0.5;  // tying
    const held = [];
    for (let i = 0; i < tl.t.length; i++) if (tl.barIndex[i] === k && tl.phase[i] === 'held') held.push(tl.t[i]);
    return held[Math.floor(held.length * 0.6)];
  }, [process.env.BAR ?? '', name]);
  await page.evaluate((x) => window.rebarcell.playback.seek(x), t);
  await page.waitForTimeout(500);
  await page.screenshot({ path: out });
  assertConsole(page);
  console.log(`wrote ${out}`);
} finally {
  await browser.close();
  await server.stop();
}
