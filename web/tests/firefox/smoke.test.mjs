// The dashboard in Firefox: Debian's firefox-esr, headless, driven over WebDriver BiDi (./bidi.mjs;
// playwright-core cannot drive a stock Firefox, docs/dashboard.md "Firefox") against the real
// server on 127.0.0.1 with a temporary database. A bounded smoke flow: sign in with a token, the
// cage list, open rc1 (its 30 bars in the table and the 3D view), the event stream live over
// WebSocket, the 3D canvas not blank, a bar selected from the table, and no console error or
// uncaught exception. Saves build/test-artifacts/firefox-rc1.png.
import test from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { cli, startServer, api, ARTIFACTS } from '../server.mjs';
import { launchFirefox, evaluate, waitFor } from './bidi.mjs';

let server, ff;

test.before(async () => {
  server = await startServer({ workers: 1 });
  ff = await launchFirefox();
});

test.after(async () => {
  await ff?.close();
  await server?.stop();
});

test('firefox-esr: sign in, open rc1, 3D view drawn, stream live, no console errors', { timeout: 180000 }, async () => {
  const up = await api(server, 'POST', '/api/v1/cages?name=rc1', { body: cli('cage', 'generate', 'rc1') });
  assert.equal(up.status, 201, up.text);
  await ff.send('session.subscribe', { events: ['log.entryAdded'] });
  const { context } = await ff.send('browsingContext.create', { type: 'tab' });
  await ff.send('browsingContext.setViewport', { context, viewport: { width: 1280, height: 800 } });
  // The token goes into sessionStorage before the page's scripts run, as the sign-in dialog does.
  await ff.send('script.addPreloadScript', {
    functionDeclaration: `() => { if (location.protocol === 'http:' && !sessionStorage.getItem('rebarcell.token')) sessionStorage.setItem('rebarcell.token', ${JSON.stringify(server.engineer)}); }`,
    contexts: [context],
  });
  await ff.send('browsingContext.navigate', { context, url: `${server.base}/`, wait: 'complete' });
  assert.equal(await waitFor(ff, context, 'document.body.dataset.ready', 'the dashboard to start'), 'signed-in');
  assert.equal(await evaluate(ff, context, "document.getElementById('role').textContent"), 'engineer');
  await waitFor(ff, context, "document.getElementById('stream-status').textContent === 'live'", 'the event stream');
  // The first cage opens by itself: rc1, its bars in the table and the view.
  await waitFor(ff, context, "window.rebarcell.state.cage?.name === 'rc1'", 'rc1 to open');
  assert.equal(await evaluate(ff, context, "document.getElementById('cage-title').textContent"), 'rc1 — 30 bars');
  assert.equal(await evaluate(ff, context, "document.querySelectorAll('#bar-table tbody tr').length"), 30);
  assert.equal(await evaluate(ff, context, 'window.rebarcell.view.bars.size'), 30);
  assert.equal(await evaluate(ff, context, "[...document.querySelectorAll('#cage-list tbody tr')].map((tr) => tr.cells[0].textContent).join()"), 'rc1');
  // Table -> view: select bar 3 from its row.
  await evaluate(ff, context, "document.querySelector('#bar-table tbody tr[data-bar=\"3\"]').click()");
  assert.equal(await evaluate(ff, context, 'window.rebarcell.view.selected'), 3);
  // WebGL draws: a frame rendered after the cage was set, then the canvas differs from the
  // background (the same probe as the chromium flows).
  const frames = await evaluate(ff, context, 'window.rebarcell.view.frames ?? 0');
  await evaluate(ff, context, 'window.rebarcell.view.invalidate()');
  await waitFor(ff, context, `(window.rebarcell.view.frames ?? 0) > ${frames}`, 'a new frame of the 3D view');
  const lit = await evaluate(ff, context, `(() => {
    const c = document.getElementById('view3d');
    const probe = document.createElement('canvas');
    probe.width = c.width; probe.height = c.height;
    const g = probe.getContext('2d');
    g.drawImage(c, 0, 0);
    const { data } = g.getImageData(0, 0, probe.width, probe.height);
    let differing = 0;
    for (let i = 0; i < data.length; i += 4 * 16) {
      if (Math.abs(data[i] - 0x1b) + Math.abs(data[i + 1] - 0x1f) + Math.abs(data[i + 2] - 0x27) > 30) differing++;
    }
    return differing;
  })()`);
  const shot = await ff.send('browsingContext.captureScreenshot', { context });
  mkdirSync(ARTIFACTS, { recursive: true });
  writeFileSync(path.join(ARTIFACTS, 'firefox-rc1.png'), Buffer.from(shot.data, 'base64'));
  assert.ok(lit > 100, `the 3D canvas looks blank in ${ff.version} (${lit} sampled pixels differ from the background)`);
  // The Plan tab shows the planning controls to an engineer.
  await evaluate(ff, context, "document.querySelector('#tabs button[data-tab=\"plan\"]').click()");
  assert.equal(await evaluate(ff, context, "!document.getElementById('plan-start').hidden && document.getElementById('plan-start').offsetParent !== null"), true);
  // Console errors and uncaught exceptions (BiDi log entries of level error).
  const errors = ff.events.filter((e) => e.method === 'log.entryAdded' && e.params.level === 'error')
    .map((e) => `${e.params.type}: ${e.params.text}`);
  assert.deepEqual(errors, [], `console errors in ${ff.version}`);
});
