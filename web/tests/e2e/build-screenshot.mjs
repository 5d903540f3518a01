// docs/screenshot.png: the live build of a running demo (`./run demo`, rc1 on its beam jig) at a
// moment that shows a cage being built: at least MIN_TIED bars tied (default 12) and the next bar
// in work (in the fixture, carried, placed or being tied). Headless chromium at 1280x800; the
// page's console must be clean.
//   node web/tests/e2e/build-screenshot.mjs URL TOKEN [OUT.png]   (env MIN_TIED)
// Not a test: it asserts nothing about the build and is not registered in ctest.
import path from 'node:path';
import { launchBrowser, openDashboard, assertConsole, ROOT } from './harness.mjs';

const [base, token, out = path.join(ROOT, 'docs', 'screenshot.png')] = process.argv.slice(2);
if (!base || !token) {
  console.error('usage: node web/tests/e2e/build-screenshot.mjs URL TOKEN [OUT.png]');
  process.exit(2);
}
const minTied = Number(process.env.MIN_TIED ?? 12);
const browser = await launchBrowser();
try {
  const page = await openDashboard(browser, { base: base.replace(/\/$/, '') }, token);
  // A cage being built opens in the Live build tab.
  await page.waitForFunction((n) => {
    const { state, view, live } = window.rebarcell;
    const bars = state.twin?.bars || [];
    const tied = bars.filter((b) => b.state === 'tied').length;
    const inWork = bars.some((b) => ['requested', 'picked', 'placed', 'tying'].includes(b.state));
    return state.tab === 'live' && live.shown && tied >= n && inWork;
  }, minTied, { timeout: 600000, polling: 100 });
  await page.screenshot({ path: out });
  const what = await page.evaluate(() => [document.getElementById('build-text').textContent, document.getElementById('live-follow').textContent]);
  assertConsole(page);
  console.log(`wrote ${out}: ${what.join(' | ')}`);
} finally {
  await browser.close();
}
