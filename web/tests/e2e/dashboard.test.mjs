// End-to-end flows of the dashboard in Debian's chromium against the real server (127.0.0.1,
// free port, temporary database). Each flow saves a screenshot under build/test-artifacts/ and
// checks that the 3D canvas shows the cage (pixels that differ from the background).
import test from 'node:test';
import assert from 'node:assert/strict';
import { cli, startServer, launchBrowser, openDashboard, screenshotAndCheckCanvas, api } from './harness.mjs';

let server, browser;

test.before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});

test.after(async () => {
  await browser?.close();
  await server?.stop();
});

test('upload a cage JSON: bar count, bar table and 3D view', async () => {
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => document.getElementById('role').textContent.includes('engineer'));
  const rc1 = cli('cage', 'generate', 'rc1');
  await page.setInputFiles('#file-input', { name: 'rc1.json', mimeType: 'application/json', buffer: Buffer.from(rc1) });
  await page.waitForFunction(() => document.getElementById('cage-title').textContent.includes('30 bars'), null, { timeout: 30000 });
  assert.equal(await page.locator('#bar-table tbody tr').count(), 30);
  await page.locator('#bar-table tbody tr').nth(3).click();
  assert.equal(await page.evaluate(() => window.rebarcell.view.selected), 3);
  const lit = await screenshotAndCheckCanvas(page, 'e2e-upload-cage-json');
  assert.ok(lit > 100, `the 3D canvas looks blank (${lit} sampled pixels differ from the background)`);
  assert.deepEqual(page.errors, []);
  await page.context().close();
});

test('upload a malformed IFC: the error names the line', async () => {
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => document.getElementById('role').textContent.includes('engineer'));
  const broken = "ISO-10303-21;\nHEADER;\nFILE_SCHEMA(('IFC4'));\nENDSEC;\nDATA;\n#1=IFCREINFORCINGBAR('x',$,$,$,$,#99,#98,$,$,12.,$,$,$,$);\n#2=IFCCARTESIANPOINT((0.,0.,\n";
  await page.setInputFiles('#file-input', { name: 'broken.ifc', mimeType: 'application/octet-stream', buffer: Buffer.from(broken) });
  await page.waitForFunction(() => /rejected/.test(document.getElementById('upload-result').textContent), null, { timeout: 30000 });
  const text = await page.locator('#upload-result').textContent();
  assert.match(text, /line \d+/, `the error should name a line: ${text}`);
  await screenshotAndCheckCanvas(page, 'e2e-malformed-ifc');
  await page.context().close();
});

test('the WebSocket drops and the view catches up from the last sequence number', async () => {
  const page = await openDashboard(browser, server, server.engineer);
  await page.waitForFunction(() => document.getElementById('stream-status').textContent === 'live', null, { timeout: 30000 });
  const before = await page.evaluate(() => window.rebarcell.state.stream.lastSeq);
  // Drop the connection, then make events happen while the client is away.
  await page.evaluate(() => window.rebarcell.state.stream.drop());
  const rc6 = cli('cage', 'generate', 'rc6');
  const up = await api(server, 'POST', '/api/v1/cages?name=rc6-while-away', { body: rc6 });
  assert.equal(up.status, 201, up.text);
  await page.waitForFunction((seq) => window.rebarcell.state.stream.lastSeq > seq, before, { timeout: 30000 });
  await page.waitForFunction(() => [...document.querySelectorAll('#cage-list td')].some((td) => td.textContent === 'rc6-while-away'), null, { timeout: 30000 });
  const seqs = await page.evaluate(() => [...document.querySelectorAll('#event-log li')].map((li) => li.value));
  assert.equal(new Set(seqs).size, seqs.length, 'an event was shown twice');
  await screenshotAndCheckCanvas(page, 'e2e-stream-resume');
  await page.context().close();
});
