// End-to-end harness: the real server (../server.mjs) and Debian's chromium driven by
// playwright-core.
import { mkdirSync } from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { ARTIFACTS, api } from '../server.mjs';

export * from '../server.mjs';

// Waits for job `id` to succeed (polling every `every` ms) and returns it; throws when it ends
// otherwise.
export async function waitForJob(server, id, every = 200) {
  for (;;) {
    const j = await api(server, 'GET', `/api/v1/jobs/${id}`);
    if (j.json.state === 'succeeded') return j.json;
    if (!['queued', 'running'].includes(j.json.state)) throw new Error(`planning job ${j.json.state}: ${j.json.error}`);
    await new Promise((r) => setTimeout(r, every));
  }
}

// The plan a planning job makes (GET /plans/{id}, with its ETag), once the job has succeeded.
export async function waitForPlan(server, jobId) {
  const job = await waitForJob(server, jobId);
  const plan = await api(server, 'GET', `/api/v1/plans/${job.plan_id}`);
  return { ...plan.json, etag: plan.headers.get('etag') };
}

// Uploads the cage JSON `text` as `name`, plans it (seed 1, two threads) and approves the plan,
// which must verify; throws otherwise. The uploaded cage and the approved plan.
export async function uploadPlanAndApprove(server, text, name) {
  const up = await api(server, 'POST', `/api/v1/cages?name=${name}`, { body: text });
  if (up.status !== 201) throw new Error(`upload of ${name}: ${up.status} ${up.text}`);
  const job = await api(server, 'POST', `/api/v1/cages/${up.json.id}/plans`, { body: { seed: 1, threads: 2 } });
  if (job.status !== 202) throw new Error(`planning ${name}: ${job.status} ${job.text}`);
  const plan = await waitForPlan(server, job.json.id);
  if (plan.report?.verified !== true) throw new Error(`the plan of ${name} does not verify: ${JSON.stringify(plan.report?.failed)}`);
  const approved = await api(server, 'POST', `/api/v1/plans/${plan.id}/approve`, { headers: { 'If-Match': plan.etag } });
  if (approved.status !== 200) throw new Error(`approval of plan ${plan.id}: ${approved.status} ${approved.text}`);
  return { cage: up.json, plan };
}

export async function launchBrowser() {
  return chromium.launch({
    executablePath: '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
      '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync'],
  });
}

// Opens the dashboard, signed in with `token` (stored in sessionStorage as the sign-in dialog
// does; null: not signed in). Collects console errors and uncaught exceptions into page.errors.
export async function openDashboard(browser, server, token) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  if (token) {
    await context.addInitScript((t) => {
      if (!sessionStorage.getItem('rebarcell.token')) sessionStorage.setItem('rebarcell.token', t);
    }, token);
  }
  const page = await context.newPage();
  page.errors = [];
  page.on('console', (m) => { if (m.type() === 'error') page.errors.push(m.text()); });
  page.on('pageerror', (e) => page.errors.push(`uncaught: ${e.stack || e}`));
  page.on('requestfailed', (r) => page.errors.push(`request failed: ${r.method()} ${r.url()} ${r.failure()?.errorText}`));
  await page.goto(server.base + '/');
  await waitReady(page);
  return page;
}

// Waits until the dashboard finished (re)starting: signed in with the cages loaded and the first
// cage shown, or signed out.
export async function waitReady(page) {
  await page.waitForFunction(() => document.body.dataset.ready !== undefined, null, { timeout: 30000 });
}

// Asserts that the console shows no error except the ones a flow provokes on purpose: Chromium
// logs every HTTP error status a page receives ("Failed to load resource: the server responded
// with a status of 422"), so a flow that uploads a bad file lists /status of 422/ here. Every
// expected pattern must have been seen and every error must match one.
export function assertConsole(page, expected = []) {
  const unexpected = page.errors.filter((e) => !expected.some((re) => re.test(e)));
  if (unexpected.length) throw new Error(`console errors:\n  ${unexpected.join('\n  ')}`);
  for (const re of expected) {
    if (!page.errors.some((e) => re.test(e))) throw new Error(`the expected console error ${re} was not logged`);
  }
}

// Saves a screenshot and checks that the 3D canvas shows more than its background colour.
export async function screenshotAndCheckCanvas(page, name) {
  mkdirSync(ARTIFACTS, { recursive: true });
  await page.screenshot({ path: path.join(ARTIFACTS, `${name}.png`) });
  return page.evaluate(() => {
    const c = document.getElementById('view3d');
    const probe = document.createElement('canvas');
    probe.width = c.width; probe.height = c.height;
    const g = probe.getContext('2d');
    g.drawImage(c, 0, 0);
    const { data } = g.getImageData(0, 0, probe.width, probe.height);
    const bg = [0x1b, 0x1f, 0x27];
    let differing = 0;
    for (let i = 0; i < data.length; i += 4 * 16) {
      if (Math.abs(data[i] - bg[0]) + Math.abs(data[i + 1] - bg[1]) + Math.abs(data[i + 2] - bg[2]) > 30) differing++;
    }
    return differing;
  });
}
