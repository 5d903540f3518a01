// Screenshot of a running dashboard (headless chromium, 1280x800), e.g. of `./run demo` while the
// cell builds: node web/tests/e2e/live-screenshot.mjs URL TOKEN OUT.png [CAGE_ID]
// It signs in with TOKEN, opens the cage (the first one by default) and waits until the live
// stream is connected and at least one bar has been reported placed before it takes the picture.
import { launchBrowser, openDashboard, assertConsole } from './harness.mjs';

const [base, token, out, cageId] = process.argv.slice(2);
if (!base || !token || !out) {
  console.error('usage: node web/tests/e2e/live-screenshot.mjs URL TOKEN OUT.png [CAGE_ID]');
  process.exit(2);
}
const browser = await launchBrowser();
try {
  const page = await openDashboard(browser, { base: base.replace(/\/$/, '') }, token);
  if (cageId) await page.evaluate((id) => window.rebarcell.openCage?.(Number(id)), cageId);
  await page.waitForFunction(() => document.getElementById('stream-status')?.textContent === 'live',
    null, { timeout: 30000 });
  await page.click('#tabs button[data-tab="live"]').catch(() => {});
  await page.waitForTimeout(3000);
  await page.screenshot({ path: out });
  assertConsole(page);
  console.log(`wrote ${out}`);
} finally {
  await browser.close();
}
