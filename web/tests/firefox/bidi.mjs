// A small WebDriver BiDi client (W3C, https://w3c.github.io/webdriver-bidi/) that drives Debian's
// firefox-esr directly: headless, on 127.0.0.1, with a temporary profile.
//
// Why not playwright-core: its Firefox mode for a stock Firefox (channel "moz-firefox", WebDriver
// BiDi; stock Firefox has no Juggler) launches firefox-esr, then fails at every new browser context
// with "Protocol error (emulation.setMediaFeaturesOverride): unknown command" (docs/dashboard.md,
// "Firefox"). The commands used here are ones firefox-esr implements.
import { spawn } from 'node:child_process';
import { mkdtempSync, writeFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';

// The WebSocket client playwright-core bundles (the `ws` package); Node 20 has no WebSocket
// without a flag.
const WsClient = globalThis.WebSocket ?? createRequire(import.meta.url)('playwright-core/lib/utilsBundle').ws;

export const FIREFOX = process.env.REBARCELL_FIREFOX || '/usr/bin/firefox-esr';

// Preferences of the temporary profile: no first-run pages, updates, telemetry or network
// services (the tests talk to 127.0.0.1 only).
const PREFS = {
  'browser.shell.checkDefaultBrowser': false,
  'browser.startup.homepage_override.mstone': 'ignore',
  'browser.aboutwelcome.enabled': false,
  'datareporting.policy.dataSubmissionEnabled': false,
  'toolkit.telemetry.enabled': false,
  'app.update.disabledForTesting': true,
  'network.captive-portal-service.enabled': false,
  'network.connectivity-service.enabled': false,
  'browser.safebrowsing.malware.enabled': false,
  'browser.safebrowsing.phishing.enabled': false,
  'extensions.update.enabled': false,
  'browser.newtabpage.enabled': false,
  'browser.topsites.contile.enabled': false,
  'remote.active-protocols': 1,  // WebDriver BiDi only
  // No GPU here: Firefox's blocklist refuses WebGL ("AllowWebgl2:false restricts context creation
  // on this system"); force it on, rendered in software by Mesa (llvmpipe).
  'webgl.force-enabled': true,
};

// Launches firefox-esr and opens a BiDi session. Returns {send(method, params), events (every
// event received, in order), on(fn) (called with each event), version, close()}.
export async function launchFirefox({ timeoutMs = 60000 } = {}) {
  const profile = mkdtempSync(path.join(tmpdir(), 'rebarcell-firefox-'));
  writeFileSync(path.join(profile, 'user.js'),
    Object.entries(PREFS).map(([k, v]) => `user_pref(${JSON.stringify(k)}, ${JSON.stringify(v)});\n`).join(''));
  const proc = spawn(FIREFOX, ['--headless', '--no-remote', '--remote-debugging-port=0', '--profile', profile],
    { stdio: ['ignore', 'pipe', 'pipe'], env: {
      ...process.env,
      MOZ_CRASHREPORTER_DISABLE: '1',
      // WebGL in headless mode without a display: EGL on Mesa's surfaceless platform (else
      // "tryNativeGL: Exhausted GL driver options").
      MOZ_WEBGL_FORCE_EGL: '1',
      EGL_PLATFORM: 'surfaceless',
    } });
  let log = '';
  const url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`firefox did not start a WebDriver BiDi server in ${timeoutMs} ms:\n${log}`)), timeoutMs);
    const onData = (d) => {
      log += d;
      const m = log.match(/WebDriver BiDi listening on (ws:\/\/\S+)/);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    };
    proc.stdout.on('data', onData);
    proc.stderr.on('data', onData);
    proc.on('exit', (code) => { clearTimeout(timer); reject(new Error(`firefox exited (${code}):\n${log}`)); });
  });
  const ws = new WsClient(`${url}/session`);
  await new Promise((resolve, reject) => { ws.onopen = resolve; ws.onerror = (e) => reject(e.error ?? e); });
  let nextId = 0;
  const pending = new Map();
  const events = [];
  const listeners = [];
  ws.onmessage = (m) => {
    const msg = JSON.parse(String(m.data));
    if (msg.id !== undefined && pending.has(msg.id)) {
      const { resolve, reject, method } = pending.get(msg.id);
      pending.delete(msg.id);
      if (msg.type === 'error') reject(new Error(`${method}: ${msg.error}: ${msg.message}`));
      else resolve(msg.result);
    } else if (msg.type === 'event') {
      events.push(msg);
      for (const fn of listeners) fn(msg);
    }
  };
  const send = (method, params = {}) => new Promise((resolve, reject) => {
    const id = ++nextId;
    pending.set(id, { resolve, reject, method });
    ws.send(JSON.stringify({ id, method, params }));
  });
  const session = await send('session.new', { capabilities: {} });
  return {
    send,
    events,
    on: (fn) => listeners.push(fn),
    version: `${session.capabilities.browserName} ${session.capabilities.browserVersion}`,
    log: () => log,
    async close() {
      try { await Promise.race([send('browser.close', {}), new Promise((r) => setTimeout(r, 5000))]); } catch { /* gone */ }
      ws.close();
      if (proc.exitCode === null) {
        proc.kill('SIGTERM');
        await new Promise((r) => { if (proc.exitCode !== null) r(); else proc.on('exit', r); });
      }
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

// Evaluates `expression` (a function body's value: an expression string) in browsing context
// `context` and returns its value (JSON-serializable values only).
export async function evaluate(ff, context, expression) {
  const r = await ff.send('script.evaluate', {
    expression: `JSON.stringify((() => (${expression}))() ?? null)`, target: { context }, awaitPromise: false,
  });
  if (r.type === 'exception') throw new Error(`${expression}: ${r.exceptionDetails?.text}`);
  return JSON.parse(r.result.value);
}

// Polls `expression` until it is truthy; returns its value. Throws with `what` after timeoutMs.
export async function waitFor(ff, context, expression, what, timeoutMs = 30000) {
  const deadline = Date.now() + timeoutMs;
  for (;;) {
    const v = await evaluate(ff, context, expression);
    if (v) return v;
    if (Date.now() > deadline) throw new Error(`timed out waiting for ${what} (${expression})`);
    await new Promise((r) => setTimeout(r, 100));
  }
}
