// End-to-end flows of the dashboard in Debian's chromium against the real server (127.0.0.1,
// free port, temporary database). Each flow saves a screenshot under build/test-artifacts/,
// checks that the 3D canvas shows something (pixels that differ from the background), and fails
// on any console error it did not provoke on purpose.
// Planning, playback, approval and the live build are in plan.test.mjs.
import test from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import path from 'node:path';
import {
  cli, startServer, launchBrowser, openDashboard, screenshotAndCheckCanvas, api, assertConsole, waitReady, ARTIFACTS,
} from './harness.mjs';

let server, browser;
const rc6 = cli('cage', 'generate', 'rc6');

test.before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});

test.after(async () => {
  await browser?.close();
  await server?.stop();
});

const cageRows = (page) => page.evaluate(() =>
  [...document.querySelectorAll('#cage-list tbody tr')].map((tr) => tr.cells[0].textContent));

test('upload a cage JSON: bar count, bar table and 3D view, selection linked both ways', async () => {
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => document.getElementById('role').textContent === 'engineer');
  const rc1 = cli('cage', 'generate', 'rc1');
  await page.setInputFiles('#file-input', { name: 'rc1.json', mimeType: 'application/json', buffer: Buffer.from(rc1) });
  await page.waitForFunction(() => document.getElementById('cage-title').textContent.includes('30 bars'), null, { timeout: 30000 });
  assert.match(await page.locator('#upload-result').textContent(), /Imported "rc1": 30 bars/);
  assert.equal(await page.locator('#bar-table tbody tr').count(), 30);
  assert.ok((await cageRows(page)).includes('rc1'));
  // Table -> view.
  await page.locator('#bar-table tbody tr').nth(3).click();
  assert.equal(await page.evaluate(() => window.rebarcell.view.selected), 3);
  assert.equal(await page.locator('#bar-table tbody tr.selected').getAttribute('data-bar'), '3');
  // View -> table: click bar 7 where it is drawn.
  const at = await page.evaluate(() => window.rebarcell.view.pixelOnBar(7));
  assert.ok(at, 'bar 7 is not visible in the 3D view');
  await page.locator('#view3d').click({ position: at });
  await page.waitForFunction(() => window.rebarcell.view.selected === 7);
  assert.equal(await page.locator('#bar-table tbody tr.selected').getAttribute('data-bar'), '7');
  const lit = await screenshotAndCheckCanvas(page, 'e2e-upload-cage-json');
  assert.ok(lit > 100, `the 3D canvas looks blank (${lit} sampled pixels differ from the background)`);
  assertConsole(page);
  await page.context().close();
});

test('upload a malformed IFC: rejected, the error names the line, nothing stored', async () => {
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => document.getElementById('role').textContent === 'engineer');
  const before = await cageRows(page);
  const broken = "ISO-10303-21;\nHEADER;\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n#1=IFCREINFORCINGBAR('x',$,$,$,$,#99,#98,$,$,12.,$,$,$,$);\n#2=IFCCARTESIANPOINT((0.,0.,\n";
  await page.setInputFiles('#file-input', { name: 'broken.ifc', mimeType: 'application/octet-stream', buffer: Buffer.from(broken) });
  await page.waitForFunction(() => /rejected/.test(document.getElementById('upload-result').textContent), null, { timeout: 30000 });
  const text = await page.locator('#upload-result').textContent();
  assert.match(text, /broken\.ifc was rejected/);
  assert.match(text, /line 7, #2 IFCCARTESIANPOINT/, `the error should name the line and entity: ${text}`);
  assert.deepEqual(await cageRows(page), before, 'a rejected upload must not add a cage');
  const lit = await screenshotAndCheckCanvas(page, 'e2e-malformed-ifc');
  assert.ok(lit > 100, `the 3D canvas looks blank (${lit})`);
  assertConsole(page, [/status of 422/]);
  await page.context().close();
});

test('the WebSocket drops and the view catches up from the last sequence number', async () => {
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => document.getElementById('stream-status').textContent === 'live', null, { timeout: 30000 });
  const before = await page.evaluate(() => window.rebarcell.state.stream.lastSeq);
  // Drop the connection, then make events happen while the client is away.
  await page.evaluate(() => window.rebarcell.state.stream.drop());
  await page.waitForFunction(() => document.getElementById('stream-status').textContent !== 'live');
  const up = await api(server, 'POST', '/api/v1/cages?name=rc6-while-away', { body: rc6 });
  assert.equal(up.status, 201, up.text);
  await page.waitForFunction((seq) => window.rebarcell.state.stream.lastSeq > seq, before, { timeout: 30000 });
  await page.waitForFunction(() => document.getElementById('stream-status').textContent === 'live');
  await page.waitForFunction(() => [...document.querySelectorAll('#cage-list td')].some((td) => td.textContent === 'rc6-while-away'), null, { timeout: 30000 });
  const seqs = await page.evaluate(() => [...document.querySelectorAll('#event-log li')].map((li) => li.value));
  assert.ok(seqs.length >= 1, 'the event made while away is not in the log');
  assert.equal(new Set(seqs).size, seqs.length, 'an event was shown twice');
  // Every seq between the first one logged and the last one is there (no gap).
  const sorted = [...seqs].sort((a, b) => a - b);
  assert.equal(sorted[sorted.length - 1] - sorted[0] + 1, sorted.length, `a gap in ${sorted}`);
  const lit = await screenshotAndCheckCanvas(page, 'e2e-stream-resume');
  assert.ok(lit > 100, `the 3D canvas looks blank (${lit})`);
  assertConsole(page);
  await page.context().close();
});

test('sign in with a token: role shown, engineer-only actions hidden for a viewer, sign out', async () => {
  const page = await openDashboard(browser, server, null);
  // Not signed in: the dialog asks for a token and nothing is loaded.
  await page.waitForSelector('#login-dialog[open]');
  assert.equal(await page.locator('#role').textContent(), 'not signed in');
  assert.equal((await cageRows(page)).length, 0);
  assert.equal(await page.locator('#upload').isVisible(), false);
  // A bad token is refused with a message.
  await page.fill('#token-input', 'not-a-token');
  await page.press('#token-input', 'Enter');
  await page.waitForFunction(() => /not accepted/.test(document.getElementById('login-error').textContent));
  assert.equal(await page.evaluate(() => sessionStorage.getItem('rebarcell.token')), null);
  // A viewer: sees cages and bars; no upload, plan or approve controls.
  await page.waitForSelector('#login-dialog[open]');
  await page.fill('#token-input', server.viewer);
  await page.press('#token-input', 'Enter');
  await page.waitForFunction(() => document.getElementById('role').textContent === 'viewer');
  await page.waitForFunction(() => document.querySelectorAll('#cage-list tbody tr').length > 0);
  await page.waitForFunction(() => document.querySelectorAll('#bar-table tbody tr').length > 0);
  assert.equal(await page.evaluate(() => sessionStorage.getItem('rebarcell.token')), server.viewer);
  assert.equal(await page.locator('#upload').isVisible(), false);
  await page.click('#tabs button[data-tab="plan"]');
  assert.equal(await page.locator('#plan-start').isVisible(), false);
  assert.equal(await page.locator('#approve').isVisible(), false);
  assert.match(await page.locator('#plan-empty').textContent(), /no plan yet\. An engineer can plan it\./);
  // The token survives a reload of the tab (sessionStorage).
  await page.reload();
  await waitReady(page);
  assert.equal(await page.locator('#role').textContent(), 'viewer');
  assert.equal(await page.locator('#login-dialog').getAttribute('open'), null);
  await page.waitForFunction(() => document.getElementById('stream-status').textContent === 'live');
  await screenshotAndCheckCanvas(page, 'e2e-viewer');
  // Sign out: token gone, nothing shown, the dialog asks again.
  await page.click('#login-button');
  await page.waitForSelector('#login-dialog[open]');
  assert.equal(await page.locator('#role').textContent(), 'not signed in');
  assert.equal(await page.evaluate(() => sessionStorage.getItem('rebarcell.token')), null);
  assert.equal((await cageRows(page)).length, 0);
  // An engineer sees the upload and planning controls.
  await page.fill('#token-input', server.engineer);
  await page.press('#token-input', 'Enter');
  await page.waitForFunction(() => document.getElementById('role').textContent === 'engineer');
  assert.equal(await page.locator('#upload').isVisible(), true);
  await page.click('#tabs button[data-tab="plan"]');
  assert.equal(await page.locator('#plan-start').isVisible(), true);
  assertConsole(page, [/status of 401/]);
  await page.context().close();
});

test('rc6 in the dashboard: 224 bars drawn, cell around it', async () => {
  const up = await api(server, 'POST', '/api/v1/cages?name=rc6', { body: rc6 });
  assert.equal(up.status, 201, up.text);
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => document.querySelectorAll('#cage-list tbody tr').length > 0);
  await page.locator('#cage-list tbody tr', { hasText: /^rc6224/ }).click();
  await page.waitForFunction(() => document.getElementById('cage-title').textContent === 'rc6 — 224 bars', null, { timeout: 30000 });
  assert.equal(await page.locator('#bar-table tbody tr').count(), 224);
  assert.equal(await page.evaluate(() => window.rebarcell.view.bars.size), 224);
  // Ties per bar come from the cage's tie instructions.
  const ties = await page.evaluate(() => window.rebarcell.state.geometry.bars.reduce((n, b) => n + (b.ties ?? 0), 0));
  assert.ok(ties > 0, 'no ties in the geometry');
  await page.waitForTimeout(300);  // one more frame after the fit
  const lit = await screenshotAndCheckCanvas(page, 'e2e-rc6');
  assert.ok(lit > 1000, `the 3D canvas looks blank (${lit})`);
  assertConsole(page);
  await page.context().close();
});

test('without WebGL the dashboard still works and says the 3D view is not available', async () => {
  const up = await api(server, 'POST', '/api/v1/cages?name=no-webgl', { body: cli('cage', 'generate', 'rc1') });
  assert.equal(up.status, 201, up.text);
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  // A browser that refuses WebGL (Firefox blocklists it on a machine without a GPU).
  await context.addInitScript((t) => {
    const getContext = HTMLCanvasElement.prototype.getContext;
    HTMLCanvasElement.prototype.getContext = function (kind, ...rest) {
      return /webgl/.test(kind) ? null : getContext.call(this, kind, ...rest);
    };
    if (!sessionStorage.getItem('rebarcell.token')) sessionStorage.setItem('rebarcell.token', t);
  }, server.engineer);
  const page = await context.newPage();
  page.errors = [];
  page.on('console', (m) => { if (m.type() === 'error') page.errors.push(m.text()); });
  page.on('pageerror', (e) => page.errors.push(`uncaught: ${e.stack || e}`));
  await page.goto(server.base + '/');
  await waitReady(page);
  assert.equal(await page.evaluate(() => document.body.dataset.ready), 'signed-in');
  assert.equal(await page.locator('#view-error').isVisible(), true);
  assert.match(await page.locator('#view-error').textContent(), /The 3D view is not available in this browser \(.+\)\. Everything else works/);
  // The cages, the bar table and the tabs work.
  await page.locator('#cage-list tbody tr', { has: page.locator('td:first-child', { hasText: /^no-webgl$/ }) }).click();
  await page.waitForFunction(() => document.getElementById('cage-title').textContent === 'no-webgl — 30 bars');
  assert.equal(await page.locator('#bar-table tbody tr').count(), 30);
  await page.click('#tabs button[data-tab="plan"]');
  assert.equal(await page.locator('#plan-start').isVisible(), true);
  mkdirSync(ARTIFACTS, { recursive: true });
  await page.screenshot({ path: path.join(ARTIFACTS, 'e2e-no-webgl.png') });
  // three.js logs why it has no context; nothing else may fail.
  assertConsole(page, [/THREE.WebGLRenderer: .*WebGL context/]);
  await context.close();
});
