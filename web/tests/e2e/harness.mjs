// End-to-end harness: starts the real rebarcell-server on 127.0.0.1 with a free port and a
// temporary database, creates tokens, and drives Debian's chromium with playwright-core.
import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, existsSync, mkdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

export const ROOT = path.resolve(new URL('../../..', import.meta.url).pathname);
export const BUILD = process.env.REBARCELL_BINARY_DIR || path.join(ROOT, 'build');
export const ARTIFACTS = path.join(BUILD, 'test-artifacts');
const SERVER = path.join(BUILD, 'bin', 'rebarcell-server');
const CLI = path.join(BUILD, 'bin', 'rebarcell');

export function cli(...args) {
  return execFileSync(CLI, args, { encoding: 'utf8', maxBuffer: 64 << 20 });
}

export function createToken(db, role, cell) {
  const args = ['token', 'create', '--db', db, '--role', role];
  if (cell) args.push('--cell', cell);
  const out = execFileSync(SERVER, args, { encoding: 'utf8' }).trim().split('\n');
  return out[out.length - 1].trim();
}

export async function startServer({ workers = 1 } = {}) {
  const dir = mkdtempSync(path.join(tmpdir(), 'rebarcell-e2e-'));
  const db = path.join(dir, 'test.db');
  const portFile = path.join(dir, 'port');
  // Tokens are created before the server starts (the CLI opens the same database).
  const engineer = createToken(db, 'engineer');
  const viewer = createToken(db, 'viewer');
  const proc = spawn(SERVER, ['--db', db, '--port', '0', '--port-file', portFile,
    '--web', path.join(ROOT, 'web'), '--cell', path.join(ROOT, 'cells', 'default.json'),
    '--workers', String(workers), '--access-log', path.join(dir, 'access.log')], { stdio: ['ignore', 'pipe', 'pipe'] });
  let log = '';
  proc.stdout.on('data', (d) => { log += d; });
  proc.stderr.on('data', (d) => { log += d; });
  const deadline = Date.now() + 20000;
  while (!existsSync(portFile)) {
    if (Date.now() > deadline || proc.exitCode !== null) throw new Error(`server did not start:\n${log}`);
    await new Promise((r) => setTimeout(r, 50));
  }
  const port = Number(readFileSync(portFile, 'utf8').trim());
  const base = `http://127.0.0.1:${port}`;
  return {
    base, db, dir, engineer, viewer, proc, log: () => log,
    async stop() {
      proc.kill('SIGTERM');
      await new Promise((r) => { if (proc.exitCode !== null) r(); else proc.on('exit', r); });
      rmSync(dir, { recursive: true, force: true });
    },
  };
}

export async function api(server, method, p, { token = server.engineer, body, type = 'application/json', headers = {} } = {}) {
  const res = await fetch(server.base + p, {
    method,
    headers: { Authorization: `Bearer ${token}`, ...(body !== undefined ? { 'Content-Type': type } : {}), ...headers },
    body: body === undefined ? undefined : (typeof body === 'string' || body instanceof Uint8Array ? body : JSON.stringify(body)),
  });
  const text = await res.text();
  let json = null;
  try { json = JSON.parse(text); } catch { /* not JSON */ }
  return { status: res.status, json, text, headers: res.headers };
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
