// The real rebarcell-server for the dashboard's tests: started on 127.0.0.1 with a free port and
// a temporary database, tokens made with `rebarcell-server token create`; the CLI for test data.
// No browser here (the unit tests use it too); tests/e2e/harness.mjs adds the browser.
import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, existsSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';

export const ROOT = path.resolve(new URL('../..', import.meta.url).pathname);
export const BUILD = process.env.REBARCELL_BINARY_DIR || path.join(ROOT, 'build');
export const ARTIFACTS = process.env.REBARCELL_ARTIFACT_DIR || path.join(BUILD, 'test-artifacts');
export const CELL_PATH = path.join(ROOT, 'cells', 'default.json');
const SERVER = path.join(BUILD, 'bin', 'rebarcell-server');
const CLI = path.join(BUILD, 'bin', 'rebarcell');

export function cli(...args) {
  return execFileSync(CLI, args, { encoding: 'utf8', maxBuffer: 64 << 20 });
}

export function createToken(db, role, cell, label) {
  const args = ['token', 'create', '--db', db, '--role', role];
  if (cell) args.push('--cell', cell);
  if (label) args.push('--label', label);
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
  const engineer2 = createToken(db, 'engineer', null, 'Erika');  // a second engineer
  const cell = createToken(db, 'cell', 'cell-1');                 // the cell PC of cell-1
  const proc = spawn(SERVER, ['--db', db, '--port', '0', '--port-file', portFile,
    '--web', path.join(ROOT, 'web'), '--cell', CELL_PATH,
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
    base, db, dir, engineer, viewer, engineer2, cell, cellName: 'cell-1', proc, log: () => log,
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

// The placement the server gives a cage (X_CellCage, {xyz_m, quat_wxyz}): uploads it and reads
// its geometry. A subset of a reference cage is pinned to the whole cage's placement with it, so
// that its bars stand in the cell where they stand in the whole cage.
export async function placementOf(server, cageText, name) {
  const up = await api(server, 'POST', `/api/v1/cages?name=${encodeURIComponent(name)}`, { body: cageText });
  if (up.status !== 201) throw new Error(`upload of ${name}: ${up.status} ${up.text}`);
  const geo = await api(server, 'GET', `/api/v1/cages/${up.json.id}/geometry`);
  if (geo.status !== 200) throw new Error(`geometry of ${name}: ${geo.status} ${geo.text}`);
  return { id: up.json.id, placement: geo.json.placement };
}
