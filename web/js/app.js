// The dashboard: cages, upload, 3D view, bar table, planning with live progress, plan playback,
// approval and the live build view. State flows one way: API/stream -> state -> render.
import * as api from './api.js';
import { EventStream } from './stream.js';
import { CellView } from './scene.js';
import { Playback } from './playback.js';

const $ = (id) => document.getElementById(id);
const el = (tag, props = {}, ...children) => {
  const e = document.createElement(tag);
  Object.assign(e, props);
  for (const c of children) e.append(c);
  return e;
};

const state = {
  role: null, cages: [], cursor: null, cage: null, geometry: null, twin: null,
  job: null, plan: null, planEtag: null, selectedBar: null, stream: null,
};

const view = new CellView($('view3d'));
const playback = new Playback(view, {
  onFrame: (t, total, barIndex) => {
    $('scrub').value = String(Math.round((t / Math.max(total, 1e-9)) * 1000));
    $('play-time').textContent = `${t.toFixed(1)} / ${total.toFixed(1)} s`;
    if (barIndex !== null) $('play-bar').value = String(barIndex);
  },
});
view.onBarClick = (id) => selectBar(id, 'view');
window.rebarcell = { state, view, playback };  // for the end-to-end tests and for debugging

// ---------- sign-in and roles ----------

// Whether the server runs with --dev-open (no token needed); from /healthz, which needs none.
let devOpen = false;

// Asks the server who the token is. Without a token (and without --dev-open) nothing is asked:
// the sign-in dialog opens instead. Returns true when signed in.
async function refreshSession() {
  state.role = null;
  $('login-error').textContent = '';
  if (api.token() || devOpen) {
    try {
      const { body } = await api.get('/api/v1/session');
      state.role = body.role;
    } catch (e) {
      if (e.status === 401 && api.token()) {
        api.setToken('');
        $('login-error').textContent = 'That token was not accepted (unknown or revoked). Paste a valid one.';
      }
    }
  }
  $('role').textContent = state.role ? (devOpen && !api.token() ? `${state.role} (dev-open)` : state.role) : 'not signed in';
  $('role').title = state.role ? `signed in as ${state.role}` : '';
  applyRole();
  $('login-button').textContent = api.token() ? 'Sign out' : 'Sign in';
  return state.role !== null;
}

// Hides what the role may not do: data-role="engineer" marks engineer-only controls.
function applyRole() {
  for (const node of document.querySelectorAll('[data-role="engineer"]')) {
    node.hidden = state.role !== 'engineer';
  }
  $('plan-cancel').hidden = $('plan-cancel').hidden || state.role !== 'engineer';
  $('signed-out').hidden = state.role !== null;
}

function openLogin() {
  $('token-input').value = '';
  $('login-dialog').returnValue = '';
  $('login-dialog').showModal();
  $('token-input').focus();
}

$('login-button').onclick = async () => {
  if (api.token()) {  // sign out
    api.setToken('');
    await start();
  } else {
    openLogin();
  }
};
$('signed-out-button').onclick = openLogin;
$('login-dialog').addEventListener('close', async () => {
  const v = $('login-dialog').returnValue;
  if (v !== 'ok' || !$('token-input').value.trim()) return;
  api.setToken($('token-input').value.trim());
  await start();
});

// Drops everything shown for the previous session.
function clearSession() {
  state.stream?.close();
  state.stream = null;
  state.cages = [];
  state.cursor = null;
  state.cage = null;
  state.geometry = null;
  state.twin = null;
  state.job = null;
  state.plan = null;
  $('cage-title').textContent = '';
  $('upload-result').replaceChildren();
  $('bar-table').tBodies[0].replaceChildren();
  $('event-log').replaceChildren();
  $('plan-box').hidden = true;
  $('job-box').hidden = true;
  $('stream-status').textContent = 'offline';
  $('stream-status').classList.remove('live');
  view.clearCage();
  renderCages();
}

// ---------- cages ----------

function cageStatus(c) { return c.status || 'imported'; }

async function loadCages(append = false) {
  try {
    const q = append && state.cursor ? `?cursor=${encodeURIComponent(state.cursor)}` : '';
    const { body } = await api.get(`/api/v1/cages${q}`);
    state.cages = append ? state.cages.concat(body.items) : body.items;
    state.cursor = body.next_cursor || null;
  } catch (e) {
    state.cages = [];
    showError($('upload-result'), e);
  }
  renderCages();
}
$('more-cages').onclick = () => loadCages(true);

function renderCages() {
  const tbody = $('cage-list').tBodies[0];
  tbody.replaceChildren(...state.cages.map((c) => {
    const tr = el('tr', {}, el('td', { textContent: c.name }),
      el('td', { textContent: String(c.latest_version?.bar_count ?? '') }),
      el('td', { textContent: cageStatus(c) }));
    tr.dataset.cage = c.id;
    if (state.cage?.id === c.id) tr.classList.add('selected');
    tr.onclick = () => openCage(c.id);
    return tr;
  }));
  $('more-cages').hidden = !state.cursor;
}

async function openCage(id) {
  const [{ body: cage }, { body: geometry }] = await Promise.all([
    api.get(`/api/v1/cages/${id}`), api.get(`/api/v1/cages/${id}/geometry`)]);
  state.cage = cage;
  state.geometry = geometry;
  state.plan = null;
  $('cage-title').textContent = `${cage.name} — ${geometry.bars.length} bars`;
  if (geometry.cell) view.setCell(geometry.cell);
  view.setCage(geometry);
  view.fitToView();
  renderCages();
  renderBars();
  await loadTwin();
  await loadLatestPlan();
}

// ---------- upload ----------

const drop = $('drop-zone');
drop.addEventListener('dragover', (e) => { e.preventDefault(); drop.classList.add('over'); });
drop.addEventListener('dragleave', () => drop.classList.remove('over'));
drop.addEventListener('drop', (e) => {
  e.preventDefault();
  drop.classList.remove('over');
  if (e.dataTransfer.files[0]) uploadFile(e.dataTransfer.files[0]);
});
$('file-input').onchange = (e) => { if (e.target.files[0]) uploadFile(e.target.files[0]); };

async function uploadFile(file) {
  const bar = $('upload-progress');
  const out = $('upload-result');
  bar.hidden = false;
  bar.value = 0;
  out.replaceChildren(el('div', { textContent: `Uploading ${file.name}…` }));
  try {
    const name = file.name.replace(/\.(ifc|json)$/i, '');
    const { body } = await api.upload(`/api/v1/cages?name=${encodeURIComponent(name)}`, file,
      api.mediaTypeFor(file.name), (f) => { bar.value = f; });
    bar.value = 1;
    out.replaceChildren(renderReport(body));
    await loadCages();
    await openCage(body.id);
  } catch (e) {
    showError(out, e, `${file.name} was rejected`);
  } finally {
    setTimeout(() => { bar.hidden = true; }, 600);
  }
}

function renderReport(cage) {
  const r = cage.import_report || {};
  const box = el('div', { className: 'report' });
  box.append(el('div', { textContent: `Imported "${cage.name}": ${cage.latest_version?.bar_count ?? '?'} bars` }));
  if (r.schema || r.exporter) box.append(el('div', { textContent: [r.schema, r.exporter].filter(Boolean).join(' · ') }));
  const problems = r.problems || r.warnings || [];
  if (problems.length) {
    box.append(el('ul', { className: 'problems' }, ...problems.map((p) =>
      el('li', { className: p.severity || 'warning', textContent: `${p.where ? p.where + ': ' : ''}${p.message}` }))));
  }
  if (r.bars_skipped?.length) {
    box.append(el('div', { textContent: `${r.bars_skipped.length} bars skipped` }));
  }
  return box;
}

function showError(node, e, heading) {
  const p = e.problem || {};
  const items = (p.errors || []).map((x) =>
    el('li', { className: x.severity || 'error', textContent: `${x.pointer || x.where || ''}${(x.pointer || x.where) ? ': ' : ''}${x.detail || x.message}` }));
  node.replaceChildren(el('div', { className: 'status-failed', textContent: `${heading ? heading + ': ' : ''}${p.title || 'Error'} — ${p.detail || e.message}` }),
    el('ul', { className: 'problems' }, ...items));
}

// ---------- bars ----------

function renderBars() {
  const tbody = $('bar-table').tBodies[0];
  const twinBars = new Map((state.twin?.bars || []).map((b) => [b.bar, b]));
  tbody.replaceChildren(...state.geometry.bars.map((b) => {
    const t = twinBars.get(b.id);
    const status = t ? (t.state === 'tying' ? `tying ${t.ties_done}/${t.ties_total}` : t.state) : 'not planned';
    const tr = el('tr', {},
      el('td', { textContent: String(b.id) }), el('td', { textContent: b.mark }),
      el('td', { textContent: b.group }), el('td', { textContent: b.shape }),
      el('td', { textContent: (b.diameter_m * 1000).toFixed(0) }),
      el('td', { textContent: b.length_m?.toFixed(3) ?? '' }),
      el('td', { textContent: String(b.ties ?? '') }),
      el('td', { textContent: status, className: `status-${t?.state ?? 'none'}` }));
    tr.dataset.bar = b.id;
    tr.onclick = () => selectBar(b.id, 'table');
    return tr;
  }));
}

function selectBar(id, from) {
  state.selectedBar = id;
  if (from !== 'view') view.select(id);
  for (const tr of $('bar-table').tBodies[0].rows) tr.classList.toggle('selected', Number(tr.dataset.bar) === id);
  const row = [...$('bar-table').tBodies[0].rows].find((r) => Number(r.dataset.bar) === id);
  if (from === 'view' && row) { showTab('bars'); row.scrollIntoView({ block: 'nearest' }); }
}

// ---------- twin (live build) ----------

async function loadTwin() {
  if (!state.cage) return;
  try {
    const { body } = await api.get(`/api/v1/cages/${state.cage.id}/twin`);
    state.twin = body;
  } catch { state.twin = null; }
  applyTwin();
}

function applyTwin() {
  const bars = state.twin?.bars || [];
  for (const b of bars) view.setBarStatus(b.bar, b.state);
  const done = bars.filter((b) => b.state === 'tied').length;
  $('build-progress').value = bars.length ? done / bars.length : 0;
  $('build-text').textContent = bars.length ? `${done} of ${bars.length} bars tied` : '';
  const ex = state.twin?.execution;
  const fault = ex && ['paused', 'faulted', 'failed'].includes(ex.state) ? (ex.fault || ex.failure_reason || ex.reason || ex.state) : null;
  $('fault-banner').hidden = !fault;
  $('fault-banner').textContent = fault ? `Cell stopped: ${fault}` : '';
  if (state.geometry) renderBars();
}

// ---------- planning ----------

$('plan-start').onclick = async () => {
  if (!state.cage) return;
  try {
    const { body } = await api.send('POST', `/api/v1/cages/${state.cage.id}/plans`,
      { seed: Number($('plan-seed').value), threads: Number($('plan-threads').value) },
      { 'Idempotency-Key': `${state.cage.id}-${Date.now()}` });
    state.job = body;
    renderJob();
  } catch (e) { showError($('job-text'), e); $('job-box').hidden = false; }
};

$('plan-cancel').onclick = async () => {
  if (!state.job) return;
  try { await api.send('DELETE', `/api/v1/jobs/${state.job.id}`); } catch (e) { showError($('job-text'), e); }
  await refreshJob();
};

async function refreshJob() {
  if (!state.job) return;
  const { body } = await api.get(`/api/v1/jobs/${state.job.id}`);
  state.job = body;
  renderJob();
  if (body.state === 'succeeded' && body.plan_id) await loadPlan(body.plan_id);
}

function renderJob() {
  const j = state.job;
  $('job-box').hidden = !j;
  if (!j) return;
  const p = j.progress || {};
  const total = p.total ?? p.bars_total ?? 0, done = p.done ?? p.bars_done ?? 0;
  $('job-progress').value = j.state === 'succeeded' ? 1 : (total ? done / total : 0);
  let text = `Job ${j.id}: ${j.state}`;
  if (total) text += ` — ${done} of ${total} bars`;
  if (p.eta_s !== undefined && j.state === 'running') text += `, about ${Math.round(p.eta_s)} s left`;
  if (j.error) text += ` — ${j.error}`;
  $('job-text').textContent = text;
  $('plan-cancel').hidden = !(j.state === 'queued' || j.state === 'running') || state.role !== 'engineer';
  $('job-failures').replaceChildren(...(p.failures || []).map((f) =>
    el('li', { textContent: `bar ${f.mark ?? f.bar}: ${f.status} — ${f.reason}` })));
}

async function loadLatestPlan() {
  const id = state.cage?.latest_plan_id;
  $('plan-box').hidden = true;
  if (id) await loadPlan(id);
}

async function loadPlan(id) {
  const res = await api.get(`/api/v1/plans/${id}`);
  state.plan = res.body;
  state.planEtag = res.etag;
  renderPlan();
}

function renderPlan() {
  const p = state.plan;
  $('plan-box').hidden = !p;
  if (!p) return;
  const r = p.report || {};
  const cell = (label, value) => el('div', {}, label, el('b', { textContent: value }));
  $('plan-summary').replaceChildren(
    cell('Bars planned', `${r.bars_planned ?? '?'} / ${r.bars_total ?? '?'}`),
    cell('Success rate', r.bars_total ? `${Math.round((100 * r.bars_planned) / r.bars_total)} %` : '–'),
    cell('Verified', r.verified ? 'yes' : 'no'),
    cell('Cycle time', r.cycle_time_s !== undefined ? `${(r.cycle_time_s / 60).toFixed(1)} min` : '–'),
    cell('Ties per hour', r.ties_per_hour !== undefined ? String(Math.round(r.ties_per_hour)) : '–'),
    cell('Reused paths', String(r.bars_reused ?? 0)));
  const failures = r.failures || [];
  $('job-failures').replaceChildren(...failures.map((f) => el('li', { textContent: `bar ${f.mark ?? f.bar}: ${f.status} — ${f.reason}` })));
  for (const [fmt, a] of [['json', $('dl-json')], ['rapid', $('dl-rapid')], ['bvbs', $('dl-bvbs')]]) {
    a.href = `/api/v1/plans/${p.id}/program?format=${fmt}`;
  }
  const approved = p.approval;
  $('approve').disabled = !!approved;
  $('approval').textContent = approved ? `approved by ${approved.by} at ${approved.at} (immutable)` : '';
  playback.load(p.document || p.plan || p, state.geometry);
  const sel = $('play-bar');
  sel.replaceChildren(...playback.bars.map((b, i) => el('option', { value: String(i), textContent: `${i + 1}. ${b.mark ?? b.bar}` })));
}

$('approve').onclick = async () => {
  if (!state.plan) return;
  try {
    await api.send('POST', `/api/v1/plans/${state.plan.id}/approve`, {}, { 'If-Match': state.planEtag || '' });
    await loadPlan(state.plan.id);
  } catch (e) {
    const by = e.problem?.approved_by || e.problem?.changed_by;
    $('approval').textContent = e.status === 412
      ? `Not approved: the plan changed since you loaded it${by ? ` (${by})` : ''}. Reload and review it again.`
      : `Not approved: ${e.problem?.detail || e.message}`;
  }
};

$('play').onclick = () => { playback.toggle(); $('play').textContent = playback.playing ? 'Pause' : 'Play'; };
$('play-speed').onchange = (e) => { playback.speed = Number(e.target.value); };
$('scrub').oninput = (e) => playback.seek((Number(e.target.value) / 1000) * playback.duration);
$('play-bar').onchange = (e) => playback.jumpToBar(Number(e.target.value));
$('fit-view').onclick = () => view.fitToView();

// ---------- tabs ----------

function showTab(name) {
  for (const b of document.querySelectorAll('#tabs button')) b.classList.toggle('active', b.dataset.tab === name);
  for (const t of document.querySelectorAll('.tab')) t.hidden = t.id !== `tab-${name}`;
}
for (const b of document.querySelectorAll('#tabs button')) b.onclick = () => showTab(b.dataset.tab);

// ---------- event stream ----------

function logEvent(ev) {
  const d = ev.data || {};
  const fault = /fault|fail|estop|e_stop/.test(d.kind || ev.kind || '');
  const li = el('li', { value: ev.seq, className: fault ? 'fault' : '',
    textContent: `${ev.topic} ${ev.entity ?? ''} ${d.kind ?? ''} ${d.bar !== undefined ? 'bar ' + d.bar : ''} ${d.message ?? d.reason ?? ''}` });
  const log = $('event-log');
  log.prepend(li);
  while (log.children.length > 500) log.lastChild.remove();
}

function onEvent(ev) {
  logEvent(ev);
  const d = ev.data || {};
  if (ev.topic === 'job' && state.job && String(ev.entity) === String(state.job.id)) {
    if (d.progress) state.job.progress = d.progress;
    if (d.state) state.job.state = d.state;
    renderJob();
    if (d.state && ['succeeded', 'failed', 'cancelled'].includes(d.state)) refreshJob();
  }
  if (ev.topic === 'twin' && state.cage && d.cage_version_id === state.cage.latest_version?.id) {
    const b = (state.twin?.bars || []).find((x) => x.bar === d.bar_id);
    if (b) {
      Object.assign(b, { state: d.state, ties_done: d.ties_done, ties_total: d.ties_total });
      if (d.reason) b.failure_reason = d.reason;
      applyTwin();
    } else loadTwin();
  }
  if (ev.topic === 'execution' && state.cage) loadTwin();
  if (ev.topic === 'cage') loadCages();
}

function restartStream(after) {
  state.stream?.close();
  state.stream = new EventStream({
    after,
    onEvent,
    onStatus: (s) => { $('stream-status').textContent = s; $('stream-status').classList.toggle('live', s === 'live'); },
  });
}
$('reconnect').onclick = () => state.stream?.drop();

// ---------- start ----------

// (Re)starts the dashboard for the current token: who it is, the stream, the cages.
async function start() {
  delete document.body.dataset.ready;
  clearSession();
  if (!(await refreshSession())) {
    if (!api.token() && !devOpen && !$('login-dialog').open) openLogin();
    document.body.dataset.ready = 'signed-out';
    return;
  }
  let after = 0;
  try {
    const { body } = await api.get('/healthz');
    after = body.last_event_seq ?? 0;  // what is already in the database is loaded below
  } catch { /* the stream then replays from the start */ }
  restartStream(after);
  try {
    const { body } = await api.get('/api/v1/cells/default');
    view.setCell(body);
  } catch { /* the cell arrives with the first cage's geometry */ }
  await loadCages();
  if (state.cages.length) await openCage(state.cages[0].id);
  document.body.dataset.ready = 'signed-in';  // the first view is complete (tests wait for it)
}

(async () => {
  try {
    const { body } = await api.get('/healthz');
    devOpen = !!body.dev_open;
  } catch { /* offline: start() shows it */ }
  await start();
})();
