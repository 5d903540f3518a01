// Writes docs/screenshot.png: the dashboard with rc6 loaded (headless chromium, 1280x800),
// against a real server with a temporary database. Run after a build: node web/tests/e2e/screenshot.mjs
import path from 'node:path';
import { cli, startServer, launchBrowser, openDashboard, api, assertConsole, ROOT } from './harness.mjs';

const out = process.argv[2] || path.join(ROOT, 'docs', 'screenshot.png');
const server = await startServer();
const browser = await launchBrowser();
try {
  const up = await api(server, 'POST', '/api/v1/cages?name=rc6', { body: cli('cage', 'generate', 'rc6') });
  if (up.status !== 201) throw new Error(up.text);
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => document.getElementById('cage-title').textContent === 'rc6 — 224 bars', null, { timeout: 30000 });
  await page.waitForFunction(() => document.getElementById('stream-status').textContent === 'live');
  const bar = Number(process.env.BAR ?? 120);
  await page.locator('#bar-table tbody tr').nth(bar).click();
  await page.locator('#bar-table tbody tr').nth(bar).scrollIntoViewIfNeeded();
  await page.waitForTimeout(500);
  await page.screenshot({ path: out });
  assertConsole(page);
  console.log(`wrote ${out}`);
} finally {
  await browser.close();
  await server.stop();
}
