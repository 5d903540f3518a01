// The dashboard: cages, upload, 3D view, bar table, planning with live progress, plan playback,
// approval and the live build view. State flows one way: API/stream -> state -> render.
import * as api from './api.js';
import { EventStream } from './stream.js';
import { CellView, STATUS_COLORS, GHOST_COLOR } from './scene.js';
import { Playback, buildTimeline } from './playback.js';
import { LiveFollower, eventFromTwin } from './live.js';

const $ = (id) => document.getElementById(id);
const el = (tag, props = {}, ...children) => {
  const e = document.createElement(tag);
  Object.assign(e, props);
  for (const c of children) e.append(c);
  return e;
};

const state = {
  role: null, cages: [], cursor: null, cage: null, geometry: null, twin: null,
  job: null, plan: null, planEtag: null, timeline: null,
  selectedBar: null, stream: null, tab: 'bars', cageTwins: new Map(), planningCages: new Set(),
};

// Planning jobs this page follows, by job id: {job (the server's job), cageId, clock (for the time
// left), bars (Map bar id -> {bar, mark, status, message, reused, seq}: the bars the planner
// finished, from the progress events' `bars_finished`), loaded (its plan was opened)}. The open
// cage's job is shown in the Plan tab; any cage's job shows in the cage list.
const tracks = new Map();

// The 3D view. A browser that cannot create a WebGL context (no GPU and WebGL blocklisted, as
// Firefox does by default on a machine without one) gets everything but the view, and says so.
function makeView() {
  try {
    return new CellView($('view3d'));
  } catch (e) {
    $('view-error').hidden = false;
    $('view-tools').hidden = true;
    $('view-error').textContent = `The 3D view is not available in this browser (${e.message}). ` +
      'Everything else works; enable WebGL to see the cage and the cell.';
    const noop = () => {};
    return { bars: new Map(), groupColor: new Map(), setCell: noop, setCage: noop, clearCage: noop, fitToView: noop,
      setBarStatus: noop, setBarVisible: noop, select: noop, setState: noop, setMovingBar: noop, setTieMarkers: noop,
      showTiesUntil: () => 0, invalidate: noop, movingBar: () => null, pixelOnBar: () => null, setGhosts: noop, ghostsShown: () => false,
      setWorkBar: noop };
  }
}
const view = makeView();
let lastFrameBar = null;
const playback = new Playback(view, {
  onFrame: (t, total, barIndex, playing) => {
    $('scrub').value = String(Math.round((t / Math.max(total, 1e-9)) * 1000));
    $('play-time').textContent = `${t.toFixed(1)} / ${total.toFixed(1)} s`;
    if (barIndex >= 0 && $('play-bar').value !== String(barIndex)) $('play-bar').value = String(barIndex);
    if (barIndex !== lastFrameBar) {
      lastFrameBar = barIndex;
      for (const tr of $('plan-bars').tBodies[0].rows) tr.classList.toggle('current', Number(tr.dataset.index) === barIndex);
    }
    if (!playing) $('play').textContent = 'Play';
  },
});
view.onBarClick = (id) => selectBar(id, 'view');

// The live build: in the Live build tab the robots follow the execution's plan in step with the
// cell's events (web/js/live.js); the bars stand in the cage as the twin says.
let liveText = 0;
const live = new LiveFollower(view, {
  barState: (id) => (state.twin?.bars || []).find((b) => b.bar === id)?.state ?? null,
  onFrame: (s) => {
    const now = performance.now();
    if (now - liveText < 250 && !s.paused && !s.finished && s.t < s.hold) return;
    liveText = now;
    $('live-follow').textContent = liveFollowText(s);
  },
});
window.rebarcell = { state, view, playback, tracks, live };  // for the end-to-end tests and for debugging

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
  $('replan').hidden = !(state.role === 'engineer' && ['paused', 'failed'].includes(state.twin?.execution?.state));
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
  live.stop();
  state.stream?.close();
  state.stream = null;
  state.cages = [];
  state.cageTwins.clear();
  state.planningCages.clear();
  state.cursor = null;
  state.cage = null;
  state.geometry = null;
  state.twin = null;
  state.job = null;
  tracks.clear();
  state.plan = null;
  state.plans = null;
  state.timeline = null;
  $('cage-title').textContent = '';
  $('upload-result').replaceChildren();
  $('bar-table').tBodies[0].replaceChildren();
  $('event-log').replaceChildren();
  $('plan-box').hidden = true;
  $('job-box').hidden = true;
  $('plan-empty').hidden = true;
  $('plans').hidden = true;
  $('legend').hidden = true;
  $('stream-status').textContent = 'offline';
  $('stream-status').classList.remove('live');
  view.clearCage();
  renderCages();
}

// ---------- cages ----------

// A cage's status in the list, from its twin (per-bar states of its latest version) and the
// planning jobs the stream reported: imported, planning, planned, approved, building, built.
function cageStatus(c) {
  if (state.planningCages.has(c.id)) return 'planning';
  const t = state.cageTwins.get(c.id);
  const n = t?.summary?.bars ?? 0;
  if (!n) return 'imported';
  const by = t.summary.by_state || {};
  const count = (k) => by[k] ?? 0;
  if (count('tied') === n) return 'built';
  const ex = t.execution?.state;
  if (['requested', 'picked', 'placed', 'tying', 'failed'].some((k) => count(k) > 0) || count('tied') > 0 ||
      ex === 'running' || ex === 'paused') return 'building';
  if (count('approved') > 0) return 'approved';
  return 'planned';
}

// Reads the twins of the listed cages (all, or the ones in `ids`) for their status.
async function refreshCageStatuses(ids = null) {
  const wanted = state.cages.filter((c) => !ids || ids.includes(c.id));
  await Promise.all(wanted.map(async (c) => {
    try {
      const { body } = await api.get(`/api/v1/cages/${c.id}/twin`);
      state.cageTwins.set(c.id, { summary: body.summary, execution: body.execution });
    } catch { /* keep what is known */ }
  }));
  renderCages();
}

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
  await refreshCageStatuses(state.cages.filter((c) => !state.cageTwins.has(c.id)).map((c) => c.id));
}
$('more-cages').onclick = () => loadCages(true);

function renderCages() {
  const tbody = $('cage-list').tBodies[0];
  tbody.replaceChildren(...state.cages.map((c) => {
    const status = el('td', { textContent: cageStatus(c) });
    const t = [...tracks.values()].find((x) => x.cageId === c.id && isActive(x));
    if (t && status.textContent === 'planning' && t.job.progress?.total) {
      const { failed } = finishedCounts(t);
      status.append(el('span', { className: 'muted', textContent: ` ${t.job.progress.done ?? 0}/${t.job.progress.total}${failed ? `, ${failed} failed` : ''}` }));
    }
    const tr = el('tr', {}, el('td', { textContent: c.name }),
      el('td', { textContent: String(c.latest_version?.bar_count ?? '') }), status);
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
  state.timeline = null;
  state.plans = null;
  state.job = openTrack();
  renderJob();
  live.stop();
  playback.unload();
  $('cage-title').textContent = `${cage.name} — ${geometry.bars.length} bars`;
  $('tab-bars').scrollTop = 0;
  if (geometry.cell) view.setCell(geometry.cell);
  view.setCage(geometry);
  view.fitToView();
  renderCages();
  renderBars();
  $('plan-list-error').replaceChildren();
  await Promise.all([loadTwin(), loadPlanList()]);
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
  // While the open cage is being planned, each bar shows how the planner finished it.
  const job = isActive(state.job) && state.job.reportsBars ? state.job : null;
  tbody.replaceChildren(...state.geometry.bars.map((b) => {
    const t = twinBars.get(b.id);
    let status = t ? (t.state === 'tying' ? `tying ${t.ties_done}/${t.ties_total}` : t.state) : 'not planned';
    let cls = `status-${t?.state ?? 'none'}`, title = t?.failure_reason ?? '';
    if (job) {
      const f = job.bars.get(b.id);
      status = !f ? 'not finished yet' : f.status === 'success' ? (f.reused ? 'planned (reused)' : 'planned') : `failed: ${f.status.replaceAll('_', ' ')}`;
      cls = !f ? 'status-none' : f.status === 'success' ? 'status-planned' : 'status-failed';
      title = f?.message ?? '';
    }
    const tr = el('tr', {},
      el('td', { textContent: String(b.id) }), el('td', { textContent: b.mark }),
      el('td', { textContent: b.group }), el('td', { textContent: b.shape }),
      el('td', { textContent: (b.diameter_m * 1000).toFixed(0) }),
      el('td', { textContent: b.length_m?.toFixed(3) ?? '' }),
      el('td', { textContent: String(b.ties ?? '') }),
      el('td', { textContent: status, className: cls, title }));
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

// A twin read races the stream: a twin event applied while the read was in flight is newer than
// the snapshot (it showed a placed bar as picked again), and of two reads only the last one
// counts. Such a snapshot is dropped and read again.
let twinRead = 0;
let twinEventsApplied = 0;
async function loadTwin() {
  if (!state.cage) return;
  const read = ++twinRead;
  const events = twinEventsApplied;
  let body = null;
  try {
    ({ body } = await api.get(`/api/v1/cages/${state.cage.id}/twin`));
  } catch { body = null; }
  if (read !== twinRead) return;
  if (events !== twinEventsApplied) { loadTwin(); return; }
  state.twin = body;
  applyTwin();
}

const barMark = (id) => state.geometry?.bars.find((b) => b.id === id)?.mark || `#${id}`;

// The twin's faults: a paused or failed execution (what happened and where: docs/api.md, "Cell
// events"), else a failed bar. Shown in the banner over the 3D view.
function currentFault() {
  const ex = state.twin?.execution;
  if (ex?.pause) {
    const p = ex.pause;
    const where = [p.bar !== null && p.bar !== undefined ? `bar ${barMark(p.bar)}` : null,
      p.tie !== null && p.tie !== undefined ? `tie ${p.tie}` : null].filter(Boolean).join(', ');
    return `Execution ${ex.id} paused: ${p.kind.replace('_', ' ')}${where ? ` at ${where}` : ''}: ${p.message}` +
      (p.at ? ` (${p.at.slice(11, 19)})` : '');
  }
  if (ex && ex.state === 'failed') return `Execution ${ex.id} failed${ex.error ? `: ${ex.error}` : ''}`;
  const failed = (state.twin?.bars || []).filter((b) => b.state === 'failed');
  if (failed.length) {
    const b = failed[0];
    return `Bar ${barMark(b.bar)} failed: ${b.failure_reason || 'no reason given'}` +
      (failed.length > 1 ? ` (and ${failed.length - 1} more)` : '');
  }
  return null;
}

function applyTwin() {
  const bars = state.twin?.bars || [];
  if (state.cage && state.twin) {
    const by = {};
    for (const b of bars) by[b.state] = (by[b.state] ?? 0) + 1;
    state.cageTwins.set(state.cage.id, { summary: { bars: bars.length, by_state: by }, execution: state.twin.execution });
    renderCages();
  }
  paintCage();
  const tied = bars.filter((b) => b.state === 'tied').length;
  const tiesDone = bars.reduce((n, b) => n + (b.ties_done || 0), 0);
  const tiesTotal = bars.reduce((n, b) => n + (b.ties_total || 0), 0);
  $('build-progress').value = bars.length ? tied / bars.length : 0;
  const inWork = bars.filter((b) => ['requested', 'picked', 'placed', 'tying'].includes(b.state));
  $('build-text').textContent = bars.length
    ? `${tied} of ${bars.length} bars tied, ${tiesDone} of ${tiesTotal} ties` +
      (inWork.length ? ` — now: ${inWork.map((b) => `${barMark(b.bar)} ${b.state}`).join(', ')}` : '')
    : 'No plan for this cage yet: nothing to build.';
  const ex = state.twin?.execution;
  $('execution-text').textContent = ex ? `execution ${ex.id} (plan ${ex.plan_id}) on cell ${ex.cell_id ?? ''}: ${ex.state}` +
    (ex.superseded_by_plan_id ? `, superseded by plan ${ex.superseded_by_plan_id}` : '') : '';
  const fault = currentFault();
  $('fault-banner').hidden = !fault;
  $('fault-banner').textContent = fault ? `⚠ FAULT — ${fault}` : '';
  $('replan').hidden = !(ex && ['paused', 'failed'].includes(ex.state) && state.role === 'engineer');
  if (state.geometry) renderBars();
  // A cage being built opens in the Live build tab, unless the user picked a tab.
  if (!tabPicked && state.tab === 'bars' && ex && ['running', 'paused'].includes(ex.state)) showTab('live');
  else syncLive();
}

// ---------- planning ----------

$('plan-start').onclick = async () => {
  if (!state.cage) return;
  const seed = Number($('plan-seed').value), threads = Number($('plan-threads').value);
  try {
    const { body } = await api.send('POST', `/api/v1/cages/${state.cage.id}/plans`, { seed, threads },
      { 'Idempotency-Key': `${state.cage.id}-${seed}-${threads}-${Date.now()}` });
    trackJob(body, state.cage.id);
  } catch (e) { $('job-box').hidden = false; showError($('job-text'), e, 'The plan was not started'); }
};

$('plan-cancel').onclick = async () => {
  if (!state.job) return;
  try { await api.send('DELETE', `/api/v1/jobs/${state.job.job.id}`); } catch (e) { showError($('job-text'), e); }
  await refreshJob();
};

// The job of the open cage that this page follows (the newest), or null.
function openTrack() {
  if (!state.cage) return null;
  let best = null;
  for (const t of tracks.values()) if (t.cageId === state.cage.id && (!best || Number(t.job.id) > Number(best.job.id))) best = t;
  return best;
}
const isActive = (t) => !!t && ['queued', 'running'].includes(t.job.state);

// Starts following a planning job: progress and finished bars from the stream (job events), the
// plan when it is done. `cageId`: the cage it plans (the job's own cage_id when it has one).
function trackJob(job, cageId) {
  const id = String(job.id);
  const t = tracks.get(id) ?? { bars: new Map(), loaded: false, clock: { since: performance.now(), done: job.progress?.done ?? 0 } };
  t.job = { ...t.job, ...job };
  t.cageId = job.cage_id ?? cageId ?? t.cageId;
  tracks.set(id, t);
  state.job = openTrack();
  if (t === state.job && isActive(t)) {
    // The plan shown before belongs to an earlier run: the view shows this one as it plans.
    if (state.plan) { state.plan = null; state.planEtag = null; renderPlan(); }
    renderPlanList();
  }
  renderJob();
  paintCage();
  return t;
}

async function refreshJob(t = state.job) {
  if (!t) return;
  const { body } = await api.get(`/api/v1/jobs/${t.job.id}`);
  t.job = { ...t.job, ...body };
  const open = t === openTrack();
  if (open) renderJob();
  if (body.state === 'succeeded' && body.plan_id && !t.loaded) {
    t.loaded = true;  // the plan is opened once
    if (open) await loadPlan(body.plan_id);
    await loadPlanList();
    if (open) renderJob();
  }
  if (open && !isActive(t)) paintCage();
  renderCages();
}

// The geometry's bar for a bar id (number or string) or mark, as the server names it.
function geometryBar(key) {
  const bars = state.geometry?.bars || [];
  return bars.find((b) => String(b.id) === String(key)) ?? bars.find((b) => b.mark === key) ?? null;
}

// One bar the planner finished (a `bars_finished` entry of a job.progress event).
function recordFinished(t, f, seq) {
  const gb = t.cageId === state.cage?.id ? geometryBar(f.bar) : null;
  const id = gb ? gb.id : f.bar;
  t.reported = (t.reported ?? 0) + 1;
  if (t.bars.has(id)) return;  // each bar is reported once; a replayed event changes nothing
  t.bars.set(id, { bar: id, mark: gb?.mark ?? f.mark ?? String(f.bar), status: f.status, message: f.message ?? '', reused: !!f.reused, seq });
}

// Planned and failed counts of the bars finished so far.
function finishedCounts(t) {
  let planned = 0, failed = 0;
  for (const b of t.bars.values()) if (b.status === 'success') planned++; else failed++;
  return { planned, failed };
}

// Estimated time left from the rate bars finished at since this page saw the job start.
function etaSeconds(t, done, total) {
  const c = t.clock;
  if (!c || done <= c.done || total <= done) return null;
  const elapsed = (performance.now() - c.since) / 1000;
  return (elapsed / (done - c.done)) * (total - done);
}

const fmtLeft = (s) => (s < 90 ? `${Math.round(s)} s` : `${Math.round(s / 60)} min`);

function renderJob() {
  const t = state.job;
  renderPlanEmpty();
  $('job-box').hidden = !t;
  if (!t) return;
  const j = t.job;
  const p = j.progress || {};
  const total = p.total ?? 0, done = p.done ?? 0;
  const finished = j.state === 'succeeded';
  $('job-progress').value = finished ? 1 : (total ? done / total : 0);
  const params = j.params || {};
  let text = `Planning job ${j.id} (seed ${params.seed ?? '?'}, ${params.threads ?? '?'} threads): ${j.state}`;
  // done counts bars the planner finished with, planned or failed.
  if (total) text += ` — ${finished ? total : done} of ${total} bars done (${Math.round((100 * (finished ? total : done)) / total)} %)`;
  const rep = state.plan && state.plan.job_id === j.id ? state.plan.report : null;
  const live = finishedCounts(t);
  if (rep) text += `: ${rep.bars_planned} planned, ${rep.bars_failed} failed${rep.bars_failed ? ' (below, with the reasons)' : ''}`;
  else if (t.bars.size) text += `: ${live.planned} planned, ${live.failed} failed`;
  const eta = j.state === 'running' ? etaSeconds(t, done, total) : null;
  if (eta !== null) text += `, about ${fmtLeft(eta)} left`;
  if (j.state === 'running' && p.note) text += ` · last: ${p.note}`;
  if (j.cancel_requested && j.state === 'running') text += ' · cancelling…';
  if (j.error) text += ` — ${j.error}`;
  $('job-text').textContent = text;
  $('job-text').className = j.state === 'failed' ? 'status-failed' : '';
  const active = isActive(t);
  $('plan-cancel').hidden = !active || state.role !== 'engineer';
  $('plan-start').disabled = active;
  // The bars that failed, as the planner finishes them, each with its reason.
  const failures = [...t.bars.values()].filter((b) => b.status !== 'success');
  $('job-failures-title').hidden = !failures.length;
  $('job-failures-title').textContent = active
    ? `Failed so far (${failures.length}):`
    : `Failed (${failures.length}):`;
  $('job-failures').replaceChildren(...failures.map((f) => {
    // The planner's reason usually starts with the status word; it is not repeated then.
    const why = !f.message ? `${f.status}: no reason given` : f.message.startsWith(f.status) ? f.message : `${f.status}: ${f.message}`;
    const li = el('li', {}, el('b', { textContent: f.mark }), ` — ${why}`);
    li.dataset.bar = f.bar;
    li.dataset.seq = f.seq;
    li.title = `${f.mark}: ${why}\n(click: show this bar)`;
    li.onclick = () => selectBar(f.bar, 'list');
    return li;
  }));
}

// Colours the cage in the 3D view: playback colours it while a plan plays in the Plan tab; else a
// job planning the open cage colours the bars as they finish (grey: not yet, group colour:
// planned, red: failed); else each bar has its build state from the twin.
function paintCage() {
  renderLegend();
  if (!state.geometry) return;
  if (state.tab === 'plan' && state.timeline && playback.timeline === state.timeline) return;
  const t = state.job;
  if (state.tab === 'live' && !(isActive(t) && t.reportsBars)) { paintLive(); return; }
  view.setGhosts(false);
  view.setWorkBar(null);
  if (isActive(t) && t.reportsBars) {
    for (const b of state.geometry.bars) {
      view.setBarVisible(b.id, true);
      const f = t.bars.get(b.id);
      view.setBarStatus(b.id, !f ? 'pending' : f.status === 'success' ? null : 'failed');
    }
    return;
  }
  const twin = new Map((state.twin?.bars || []).map((b) => [b.bar, b.state]));
  for (const b of state.geometry.bars) {
    view.setBarVisible(b.id, true);
    view.setBarStatus(b.id, twin.get(b.id) ?? null);
  }
}

// The twin's states a bar stands in the cage in (placed, being tied, tied; a failed bar where it
// failed); before that it is a ghost, or, while requested or picked, the bar the robots handle.
const IN_CAGE = ['placed', 'tying', 'tied', 'failed'];

// The Live build tab: the bars built so far solid, in the colour of their build state; the bars
// not built yet as ghosts (where they go); the bar in the fixture or carried is drawn by the
// live follower, where the robots hold it.
function paintLive() {
  view.setGhosts(true);
  const twin = new Map((state.twin?.bars || []).map((b) => [b.bar, b.state]));
  let work = null;
  for (const b of state.geometry.bars) {
    const st = twin.get(b.id);
    const inCage = IN_CAGE.includes(st);
    view.setBarVisible(b.id, inCage);
    view.setBarStatus(b.id, inCage ? st : null);
    if (work === null && (st === 'placed' || st === 'tying')) work = { id: b.id, st };
  }
  view.setWorkBar(work?.id ?? null, work ? STATUS_COLORS[work.st] : null);
  live.draw();
}

// The timeline of the plan the live build follows (the execution's plan; usually the one the Plan
// tab shows already).
async function liveTimeline(planId) {
  if (state.plan && Number(state.plan.id) === Number(planId) && state.timeline) return state.timeline;
  if (timelines.has(String(planId))) return timelines.get(String(planId));
  try {
    const { body } = await getPlan(planId);
    return timelineOf(planId, body.document);
  } catch { return null; }
}

// Starts, re-starts or stops the live follower for the open cage's execution (after a twin
// read): a new execution starts at the bar the twin says is in work; the one followed takes its
// end from the twin too (the stream's events drive it otherwise).
let liveSync = 0;
async function syncLive() {
  const ex = state.twin?.execution;
  const cage = state.cage;
  if (state.tab !== 'live' || !ex || !state.geometry) {
    if (live.active) { live.stop(); view.setMovingBar(null); view.setTieMarkers([]); view.setState(null); }
    $('live-follow').textContent = state.tab === 'live' && state.geometry && !ex ? 'No execution of this cage yet: the robots are at home.' : '';
    return;
  }
  const call = ++liveSync;
  const tl = await liveTimeline(ex.plan_id);
  if (call !== liveSync || state.cage !== cage || state.tab !== 'live' || !tl) return;
  const twin = state.twin;
  if (live.executionId !== ex.id || live.timeline !== tl) {
    live.begin(tl, ex.id, eventFromTwin(tl, twin.bars, ex), { acceptedAt: ex.accepted_at, pause: ex.pause, state: ex.state });
  } else if (ex.state === 'succeeded' && !live.finished) {
    live.finish(true);
  } else if (['failed', 'cancelled'].includes(ex.state) && !live.finished) {
    live.finish(false);
  } else if (ex.state === 'paused' && !live.paused) {
    live.pause(ex.pause?.kind ?? 'paused', ex.pause ?? {});
  }
}

// What the live view shows, in words: the bar the robots work on and what the view waits for.
function liveFollowText(s) {
  const tl = live.timeline;
  if (!tl) return '';
  const b = tl.bars[s.barIndex];
  const what = s.finished ? (s.t >= tl.duration ? 'the build is finished' : 'the execution ended')
    : s.paused ? `stopped where the cell stopped (${live.pausedBy?.replace('_', ' ') ?? 'paused'})`
      : s.t >= s.hold ? 'waiting for the cell\'s next event' : `following the plan at ${s.rate.toFixed(1)}× real time`;
  return `3D view: execution ${live.executionId}, plan ${state.twin?.execution?.plan_id ?? ''} — ` +
    `${b ? `bar ${b.mark || b.bar} (${s.barIndex + 1} of ${tl.bars.length}), ` : ''}t = ${s.t.toFixed(1)} of ${tl.duration.toFixed(0)} s of the plan; ${what}.`;
}

// The plan the open cage shows first: the one its twin's bars belong to (the approved one once a
// plan is approved), else its newest plan.
async function loadLatestPlan() {
  $('plan-box').hidden = true;
  const ids = (state.twin?.bars || []).map((b) => b.plan_id).filter((x) => x);
  if (!ids.length) ids.push(...(state.plans?.items || []).map(planItemId));
  if (ids.length) await loadPlan(Math.max(...ids));
}

// The colour key under the 3D view, for what it shows now: playback of a plan, a cage being
// planned, or the cage as built (its groups and the build states its bars are in).
function renderLegend() {
  const chip = (colour, label) => el('span', { className: 'key' }, el('i', { style: `background:${colour}` }), label);
  const groups = () => [...(view.groupColor || new Map())].map(([g, c]) => chip(`#${c.getHexString()}`, `group ${g}`));
  let items = [];
  if (state.geometry && state.tab === 'plan' && state.timeline && playback.timeline === state.timeline) {
    items = [chip('#94a3b8', 'next bar in the fixture'), chip(STATUS_COLORS.picked, 'bar carried'), chip('#ff4fd8', 'tie made'),
      ...(state.timeline.bars.some((b) => !b.planned) ? [chip(STATUS_COLORS.failed, 'failed: never installed')] : [])];
  } else if (state.geometry && state.tab === 'live' && !(isActive(state.job) && state.job.reportsBars)) {
    const present = new Set((state.twin?.bars || []).map((b) => b.state));
    items = [chip(GHOST_COLOR, 'faint: not built yet'), chip(STATUS_COLORS.requested, 'in the fixture'),
      chip(STATUS_COLORS.picked, 'carried'), chip(STATUS_COLORS.placed, 'placed'), chip(STATUS_COLORS.tying, 'being tied'),
      chip(STATUS_COLORS.tied, 'tied'), chip('#ff4fd8', 'tie made'), ...(present.has('failed') ? [chip(STATUS_COLORS.failed, 'failed')] : [])];
    items[0].firstChild.style.opacity = '0.5';
  } else if (state.geometry && isActive(state.job) && state.job.reportsBars) {
    items = [chip(STATUS_COLORS.pending, 'not finished yet'), ...groups().map((g) => { g.lastChild.textContent += ': planned'; return g; }),
      chip(STATUS_COLORS.failed, 'failed')];
  } else if (state.geometry) {
    const present = new Set((state.twin?.bars || []).map((b) => b.state));
    items = [...groups(), ...['requested', 'picked', 'placed', 'tying', 'tied', 'failed'].filter((k) => present.has(k))
      .map((k) => chip(STATUS_COLORS[k], k))];
  }
  $('legend').replaceChildren(...items);
  $('legend').hidden = !items.length;
}

// ---------- the plans of a cage (GET /cages/{id}/plans) ----------

const planItemId = (it) => Number(it.id ?? it.plan_id);
const planItemApproved = (it) => !!(it.approved === true || it.approval || it.approved_at);

// Whether the server lists a cage's plans (GET /cages/{id}/plans in its OpenAPI document; read
// once at start). Without it the list stays hidden and the plan shown comes from the twin.
let hasPlanList = false;

// Reads the open cage's plans (cursor pages; `append`: the next page).
async function loadPlanList(append = false) {
  const cage = state.cage;
  if (!cage || !hasPlanList) { renderPlanList(); return; }
  const q = append && state.plans?.cursor ? `?cursor=${encodeURIComponent(state.plans.cursor)}` : '';
  try {
    const { body } = await api.get(`/api/v1/cages/${cage.id}/plans${q}`);
    if (state.cage?.id !== cage.id) return;
    const items = append ? (state.plans?.items || []).concat(body.items) : body.items;
    state.plans = { items, cursor: body.next_cursor || null };
  } catch (e) {
    if (state.cage?.id !== cage.id) return;
    state.plans = null;
    showError($('plan-list-error'), e, 'The plans could not be listed');
  }
  renderPlanList();
}
$('more-plans').onclick = () => loadPlanList(true);

function renderPlanList() {
  const list = state.plans;
  $('plans').hidden = !state.cage || (!list && !$('plan-list-error').textContent);
  $('plans-title').textContent = state.cage ? `Plans of ${state.cage.name}` : 'Plans';
  const items = [...(list?.items || [])].sort((a, b) => planItemId(b) - planItemId(a));  // newest first
  $('plan-list').hidden = !items.length;
  $('no-plans').hidden = !!items.length || !list;
  $('plan-list').tBodies[0].replaceChildren(...items.map((it) => {
    const id = planItemId(it);
    const approved = planItemApproved(it);
    const total = it.bars_total ?? (it.bars_planned ?? 0) + (it.bars_failed ?? 0);
    const created = String(it.created_at ?? it.created ?? '');
    const badge = approved
      ? el('span', { className: 'badge immutable', textContent: 'approved · immutable', title: 'an approved plan cannot change' })
      : it.verified ? el('span', { className: 'badge verified', textContent: 'verified' })
        : el('span', { className: 'badge unverified', textContent: 'not verified', title: 'only a verified plan can be approved' });
    const tr = el('tr', {},
      el('td', { textContent: String(id), title: it.replans_execution_id ? `replans the rest of execution ${it.replans_execution_id}` : '' },
        it.replans_execution_id ? el('span', { className: 'muted', textContent: ' ↻' }) : ''),
      el('td', { textContent: created.replace('T', ' ').slice(5, 16), title: `${created}${it.job_id !== undefined ? ` · job ${it.job_id}` : ''}${it.content_hash ? ` · ${it.content_hash}` : ''}` }),
      el('td', { textContent: `${it.bars_planned ?? '?'}/${total || '?'}`, title: `${it.bars_planned ?? '?'} planned, ${it.bars_failed ?? '?'} failed` },
        it.bars_failed ? el('span', { className: 'status-failed', textContent: ` · ${it.bars_failed} failed` }) : ''),
      el('td', {}, badge));
    tr.dataset.plan = id;
    if (approved) tr.classList.add('approved');
    if (state.plan && Number(state.plan.id) === id) tr.classList.add('selected');
    tr.onclick = async () => {
      showTab('plan');
      await loadPlan(id);
    };
    return tr;
  }));
  $('more-plans').hidden = !list?.cursor;
  renderPlanEmpty();
}

// GET /plans/{id}, shared by the calls made while one is in flight (rc1-jig's plan is 39 MB:
// the Plan tab and the live build ask for the same plan when a cage opens).
const planGets = new Map();
function getPlan(id) {
  const key = String(id);
  if (!planGets.has(key)) {
    planGets.set(key, api.get(`/api/v1/plans/${id}`).finally(() => planGets.delete(key)));
  }
  return planGets.get(key);
}

// The timelines of the last plans shown (a plan's document never changes), by plan id.
const timelines = new Map();
function timelineOf(planId, doc) {
  const key = String(planId);
  if (!timelines.has(key)) {
    timelines.set(key, buildTimeline(doc));
    while (timelines.size > 2) timelines.delete(timelines.keys().next().value);
  }
  return timelines.get(key);
}

async function loadPlan(id) {
  const res = await getPlan(id);
  state.plan = res.body;
  state.planEtag = res.etag;
  $('approval').textContent = '';
  $('approval').className = '';
  $('approval').title = '';
  renderPlan();
  await loadTwin();
}

// An RFC 3339 UTC time as a person reads it: 2026-12-13 18:03:57 UTC.
const fmtStamp = (iso) => (iso ? String(iso).replace('T', ' ').replace(/(\.\d+)?Z$/, ' UTC') : '');

const fmtTime = (s) => (s === undefined || s === null ? '–' : s < 120 ? `${s.toFixed(1)} s` : `${(s / 60).toFixed(1)} min`);

// The Plan tab with neither a plan nor a job to show says so.
function renderPlanEmpty() {
  const empty = !!state.cage && !state.plan && !state.job;
  $('plan-empty').hidden = !empty;
  if (empty) {
    $('plan-empty').textContent = state.plans?.items?.length
      ? 'Pick one of this cage\'s plans in the sidebar to review it.'
      : state.role === 'engineer' ? 'This cage has no plan yet: choose a seed and a thread count, then plan it.'
        : 'This cage has no plan yet. An engineer can plan it.';
  }
}

function renderPlan() {
  const p = state.plan;
  renderPlanList();
  renderPlanEmpty();
  $('plan-box').hidden = !p;
  if (!p) { state.timeline = null; playback.unload(); return; }
  const r = p.report || {};
  const doc = p.document || {};
  const approved = p.approval;
  const badge = approved
    ? el('span', { className: 'badge immutable', textContent: 'approved · immutable' })
    : r.verified ? el('span', { className: 'badge verified', textContent: 'verified' })
      : el('span', { className: 'badge unverified', textContent: 'not verified' });
  $('plan-title').replaceChildren(`Plan ${p.id} of ${r.cage ?? state.cage?.name ?? ''} · seed ${r.seed ?? doc.seed ?? '?'}` +
    ` · ${r.threads ?? '?'} threads · ${fmtStamp(p.created_at)}`, badge);
  const cell = (label, value, title) => el('div', { title: title || '' }, label, el('b', { textContent: value }));
  const total = r.bars_total ?? 0, planned = r.bars_planned ?? 0;
  $('plan-summary').replaceChildren(
    cell('Success rate', total ? `${Math.round((100 * planned) / total)} %` : '–', 'bars planned and verified of all bars'),
    cell('Bars planned', `${planned} / ${total}`),
    cell('Failed', String(r.bars_failed ?? 0)),
    cell('Verified', r.verified ? 'yes' : 'no', 'the independent verifier accepted the whole plan'),
    cell('Cycle time', fmtTime(r.cycle_time_s), 'sum of the planned bars\' cycle times'),
    cell('Ties per hour', r.ties_per_hour !== undefined ? String(Math.round(r.ties_per_hour)) : '–', 'ties / tying time × 3600'),
    cell('Ties', String(r.ties ?? '–')),
    cell('Planning', fmtTime(r.planning_wall_s), 'wall-clock time of the planning job'));
  // Per bar: status, cycle time, ties, why it failed. Click: jump the playback there.
  const reportBars = new Map((r.bars || []).map((b) => [b.bar, b]));
  state.timeline = timelineOf(p.id, doc);
  const rows = state.timeline.bars.map((b, i) => {
    const rb = reportBars.get(b.bar) || {};
    const ok = b.planned;
    const tr = el('tr', { className: ok ? '' : 'failed' },
      el('td', { textContent: String(i + 1) }), el('td', { textContent: b.mark || `#${b.bar}` }),
      el('td', { textContent: ok ? (rb.reused_from !== undefined ? `planned (reused from ${barMark(rb.reused_from)})` : 'planned') : (rb.status || b.status),
        title: rb.reuse || '' }),
      el('td', { textContent: ok ? (rb.cycle_time_s ?? b.cycle_time_s ?? 0).toFixed(1) : '' }),
      el('td', { textContent: ok ? String(rb.ties ?? b.ties.length) : '' }),
      el('td', { className: 'reason', textContent: ok ? '' : (rb.reason || b.message || b.status) }));
    tr.dataset.bar = b.bar;
    tr.dataset.index = i;
    tr.onclick = () => { showTab('plan'); playback.pause(); playback.jumpToBar(i); view.select(b.bar); };
    return tr;
  });
  $('plan-bars').tBodies[0].replaceChildren(...rows);
  $('play-bar').replaceChildren(...state.timeline.bars.map((b, i) =>
    el('option', { value: String(i), textContent: `${i + 1}. ${b.mark || b.bar}${b.planned ? '' : ' (failed)'}` })));
  $('play').disabled = !state.timeline.duration;
  // Approval and downloads.
  $('approve').disabled = !!approved || !r.verified;
  $('approve').title = approved ? 'approved plans are immutable' : r.verified ? '' : 'only a verified plan can be approved';
  if (approved) {
    setApproval('approved', `Approved by ${approved.approved_by} at ${approved.approved_at}. The plan and its programs are immutable.`);
  } else if (!r.verified) {
    const first = (r.failed || [])[0];
    // The first reason's first clause (the whole of each reason is in the table below).
    const short = first ? String(first.reason).split(/[;(]/)[0].trim() : '';
    setApproval('refused', `Cannot be approved: not verified — ${r.bars_failed ?? '?'} of ${total} bars did not plan` +
      (first ? ` (first: ${first.mark}: ${short}${short.length < String(first.reason).length ? ' …' : ''}; every reason is in the table below)` : '') +
      '. The server refuses it (409 not-verified).');
    $('approval').title = first ? `${first.mark}: ${first.reason}` : '';
  }
  const rp = r.replan;
  if (rp) {
    const flagged = rp.flagged || [];
    $('plan-title').append(el('div', { className: 'muted', textContent: `Replan of the rest of execution ${rp.execution_id}: ${(rp.bars || []).length} bars.` }));
    if (flagged.length) {
      $('plan-title').append(el('div', { className: 'status-failed', textContent:
        `Flagged for a person before approving: ${flagged.map((f) => `${barMark(f.bar)} (${f.state})${f.reason ? ` — ${f.reason}` : ''}`).join('; ')}` }));
    }
  }
  for (const b of document.querySelectorAll('button.dl')) {
    b.disabled = !approved;
    b.title = approved ? `download the ${b.dataset.format.toUpperCase()} program` : 'programs are made when the plan is approved';
  }
  $('dl-status').textContent = approved ? '' : '(available once approved)';
  if (state.tab === 'plan') startPlayback(); else showLiveColours();
}

// In the Plan tab the 3D view plays the plan back.
function startPlayback() {
  if (!state.timeline) { paintCage(); return; }
  playback.load(state.timeline);
  renderLegend();
  view.fitToView('work');
  $('play').textContent = 'Play';
}

function setApproval(kind, text) {
  $('approval').className = kind;
  $('approval').textContent = text;
}

$('approve').onclick = async () => {
  if (!state.plan) return;
  const id = state.plan.id;
  try {
    await api.send('POST', `/api/v1/plans/${id}/approve`, undefined, { 'If-Match': state.planEtag || '' });
    await Promise.all([loadPlan(id), loadPlanList()]);
    // the stream's plan event also arrives; the plan shown is the one just reloaded
  } catch (e) {
    const pr = e.problem || {};
    let text;
    if (e.status === 412) {
      const a = pr.approval;
      text = a
        ? `Not approved by you: ${a.approved_by} approved this plan at ${a.approved_at} while you were reviewing it (your ETag ${pr.sent_etag}, now ${pr.current_etag}).`
        : `Not approved: the plan changed since you loaded it (your ETag ${pr.sent_etag}, now ${pr.current_etag}). Review it again.`;
    } else if (e.status === 409) {
      text = `Not approved (409 ${pr.type?.split(':').pop() || 'conflict'}): ${pr.detail || e.message}`;
    } else {
      text = `Not approved: ${pr.detail || e.message}`;
    }
    try { await Promise.all([loadPlan(id), loadPlanList()]); } catch { /* keep what is shown */ }
    setApproval('refused', text);
  }
};

// Downloads one program of the approved plan (the token goes in the header, so not a plain link).
for (const b of document.querySelectorAll('button.dl')) {
  b.onclick = async () => {
    const p = state.plan;
    if (!p) return;
    const fmt = b.dataset.format;
    $('dl-status').textContent = `downloading ${fmt}…`;
    try {
      const res = await fetch(`/api/v1/plans/${p.id}/program?format=${fmt}`, { headers: { Authorization: `Bearer ${api.token()}` } });
      if (!res.ok) {
        const pr = await res.json().catch(() => ({}));
        throw new api.ApiError(res.status, pr);
      }
      const blob = await res.blob();
      const a = el('a', { href: URL.createObjectURL(blob), download: `plan-${p.id}.${{ json: 'json', rapid: 'mod', bvbs: 'abs' }[fmt]}` });
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(a.href), 10000);
      $('dl-status').textContent = `${fmt}: ${blob.size} bytes`;
    } catch (e) {
      $('dl-status').textContent = `${fmt}: ${e.problem?.detail || e.message}`;
    }
  };
}

// Replans the bars not yet done from the cage as it stands in the twin (issue 11 item 4;
// POST /api/v1/executions/{id}/replan): allowed while the execution is paused or failed.
$('replan').onclick = async () => {
  const ex = state.twin?.execution;
  if (!ex) return;
  $('replan').disabled = true;
  try {
    const { body } = await api.send('POST', `/api/v1/executions/${ex.id}/replan`,
      { seed: Number($('plan-seed').value), threads: Number($('plan-threads').value) });
    $('replan-result').replaceChildren(el('div', { textContent: `Replanning the rest of execution ${ex.id}: job ${body.id} ${body.state}. The new plan opens in the Plan tab when it is done; review and approve it there.` }));
    trackJob(body, state.cage?.id);
  } catch (e) {
    showError($('replan-result'), e, 'Replanning was refused');
  } finally {
    $('replan').disabled = false;
  }
};

$('play').onclick = () => { playback.toggle(); $('play').textContent = playback.playing ? 'Pause' : 'Play'; };
$('play-speed').onchange = (e) => { playback.speed = Number(e.target.value); };
$('scrub').oninput = (e) => { playback.pause(); playback.seek((Number(e.target.value) / 1000) * playback.duration); };
$('play-bar').onchange = (e) => { playback.pause(); playback.jumpToBar(Number(e.target.value)); };
$('fit-view').onclick = () => view.fitToView(state.tab === 'plan' && state.timeline ? 'work' : 'cage');

// Outside the Plan tab the 3D view shows the cage as the twin has it (every bar, coloured by
// its build state), the robots at home.
function showLiveColours() {
  playback.pause();
  playback.unload();
  live.reattach();  // the unload took the live build's tie markers
  paintCage();
}

// ---------- tabs ----------

function showTab(name) {
  const before = state.tab;
  state.tab = name;
  for (const b of document.querySelectorAll('#tabs button')) b.classList.toggle('active', b.dataset.tab === name);
  for (const t of document.querySelectorAll('.tab')) t.hidden = t.id !== `tab-${name}`;
  if (name === before) return;
  if (before === 'live') { live.stop(); view.setWorkBar(null); syncLive(); }
  if (name === 'plan') startPlayback();
  else {
    showLiveColours();
    // The live build looks at the cage: the robots come to it when they work on it.
    if (name === 'live') { view.fitToView('cage'); syncLive(); }
  }
}
// Whether the user picked a tab (a cage being built opens the Live build tab only until then).
let tabPicked = false;
for (const b of document.querySelectorAll('#tabs button')) b.onclick = () => { tabPicked = true; showTab(b.dataset.tab); };

// ---------- event stream ----------

// One line per event, for people: what happened, to which bar, why.
function describeEvent(ev) {
  const d = ev.data || {};
  const type = d.type || ev.topic;
  const openCage = state.cage && (d.cage_id === state.cage.id || d.cage_version_id === state.cage.latest_version?.id);
  const cageName = (id) => state.cages.find((c) => c.id === id)?.name ?? `cage ${id}`;
  switch (type) {
    case 'job.progress': {
      const fin = (d.bars_finished || []).map((f) => {
        const name = (openCage ? geometryBar(f.bar)?.mark : null) ?? `bar ${f.bar}`;
        return f.status === 'success' ? `${name} planned${f.reused ? ' (reused)' : ''}` : `${name} FAILED (${f.status}): ${f.message}`;
      });
      return `job ${d.job_id}: ${d.done} of ${d.total} bars${fin.length ? ` — ${fin.join('; ')}` : d.note ? ` (last: ${d.note})` : ''}`;
    }
    case 'bar.updated': {
      const ev_ = String(d.event || d.state || '');
      let what = (ev_ === 'tie_done' || ev_ === 'tie_made') ? `tie ${d.tie_id} made (${d.ties_done}/${d.ties_total})`
        : ev_ === 'bar_done' ? 'done' : ev_.replace(/^bar_/, '');
      if (d.reason) what = d.reason.startsWith(`${ev_}: `) ? d.reason : `${what} — ${d.reason}`;
      return `bar ${openCage ? barMark(d.bar_id) : `#${d.bar_id}`}: ${what}`;
    }
    default: {
      const bits = [];
      if (d.plan_id !== undefined) bits.push(`plan ${d.plan_id}`);
      if (d.cage_id !== undefined) bits.push(`${d.plan_id !== undefined ? 'of ' : ''}${cageName(d.cage_id)}`);
      if (d.job_id !== undefined) bits.push(`job ${d.job_id}`);
      if (d.execution_id !== undefined) bits.push(`execution ${d.execution_id}`);
      if (d.kind) bits.push(d.kind);
      if (d.state && !type.endsWith(d.state)) bits.push(d.state);
      const why = d.error || d.reason || d.message;
      return `${type}${bits.length ? `: ${bits.join(', ')}` : ''}${why ? ` — ${why}` : ''}`;
    }
  }
}

function isFault(ev) {
  const d = ev.data || {};
  return /fault|fail|estop|e_stop|stop/.test(`${d.type || ''} ${d.event || ''} ${d.kind || ''} ${d.state || ''}`) &&
    !/succeeded/.test(d.state || '');
}

// The last progress logged per job: a progress event that changes nothing is not logged again.
const loggedProgress = new Map();

function logEvent(ev) {
  const d = ev.data || {};
  if (d.type === 'job.progress') {
    const key = `${d.done}/${d.total}/${(d.bars_finished || []).length}`;
    if (loggedProgress.get(d.job_id) === key && !(d.bars_finished || []).length) return;
    loggedProgress.set(d.job_id, key);
  }
  const failedBar = (d.bars_finished || []).some((f) => f.status !== 'success');
  const li = el('li', { value: ev.seq, className: isFault(ev) ? 'fault' : failedBar ? 'failed' : '', textContent: `${ev.time?.slice(11, 19) ?? ''} ${describeEvent(ev)}` });
  li.dataset.seq = ev.seq;
  li.dataset.type = d.type || ev.topic;
  if (d.plan_id !== undefined) li.dataset.plan = d.plan_id;
  const log = $('event-log');
  log.prepend(li);
  while (log.children.length > 500) log.lastChild.remove();
}

function onEvent(ev) {
  logEvent(ev);
  const d = ev.data || {};
  if (ev.topic === 'job' && d.cage_id !== undefined && d.state) {
    const before = state.planningCages.has(d.cage_id);
    if (['queued', 'running'].includes(d.state)) state.planningCages.add(d.cage_id); else state.planningCages.delete(d.cage_id);
    if (before !== state.planningCages.has(d.cage_id)) refreshCageStatuses([d.cage_id]);
  }
  if (ev.topic === 'plan' && d.cage_id !== undefined) refreshCageStatuses([d.cage_id]);
  if (ev.topic === 'plan' && d.type === 'plan.approved') refreshCageStatuses();
  if (ev.topic === 'job' && d.job_id !== undefined) {
    let t = tracks.get(String(d.job_id));
    // A planning job started elsewhere (another engineer, another tab, the BIM toolchain): this
    // page follows it from its first event on, whichever cage it plans.
    if (!t && d.type === 'job.queued' && d.cage_id !== undefined) {
      t = trackJob({ id: d.job_id, state: d.state, progress: {}, params: {} }, d.cage_id);
      refreshJob(t);
    }
    if (!t) return;
    if (d.type === 'job.progress') {
      t.job.progress = { done: d.done, total: d.total, note: d.note };
      if (Array.isArray(d.bars_finished)) t.reportsBars = true;  // the server names the finished bars
      if (t.job.state === 'queued') t.job.state = 'running';
      for (const f of d.bars_finished || []) recordFinished(t, f, ev.seq);
    } else if (d.type === 'job.requeued') {
      // Its worker died: the next attempt plans again from the start and reports every bar again.
      t.bars.clear();
      t.reported = 0;
      t.clock = { since: performance.now(), done: 0 };
      t.job.state = d.state ?? 'queued';
    } else if (d.state) {
      t.job.state = d.state;
      if (d.error) t.job.error = d.error;
    }
    if (t === state.job) {
      renderJob();
      paintCage();
      if (state.geometry) renderBars();
    }
    renderCages();
    if (d.state && ['succeeded', 'failed', 'cancelled'].includes(d.state)) refreshJob(t);
  }
  if (ev.topic === 'twin' && state.cage && d.cage_version_id === state.cage.latest_version?.id) {
    const b = (state.twin?.bars || []).find((x) => x.bar === d.bar_id);
    twinEventsApplied++;
    if (b) {
      Object.assign(b, { state: d.state, ties_done: d.ties_done, ties_total: d.ties_total });
      if (d.reason) b.failure_reason = d.reason;
      applyTwin();
    } else loadTwin();
  }
  if (ev.topic === 'execution' && state.cage) loadTwin();
  // The cell starts building the open cage: the Live build tab shows it (unless a plan plays).
  if (d.type === 'execution.started' && state.cage && d.cage_version_id === state.cage.latest_version?.id &&
      state.tab !== 'live' && !playback.playing) showTab('live');
  // The live follower moves the robots on each event of the execution it follows.
  if (live.active && d.execution_id === live.executionId) {
    const ms = Date.parse(ev.time);
    if (ev.topic === 'twin' && !d.ignored) live.event({ kind: d.event, bar: d.bar_id, tie: d.tie_id }, ms);
    else if (d.type === 'execution.accepted') live.event({ kind: 'program_accepted' }, ms);
    else if (d.type === 'execution.paused') live.pause(d.kind, { bar: d.bar_id, tie: d.tie_id });
    else if (d.type === 'execution.resumed') live.event({ kind: 'resumed' }, ms);
    else if (d.type === 'execution.succeeded') live.event({ kind: 'program_complete' }, ms);
    else if (d.type === 'execution.failed') live.pause('program_failed');
  }
  if (ev.topic === 'plan' && state.plan && String(d.plan_id) === String(state.plan.id)) loadPlan(state.plan.id);
  if (ev.topic === 'plan' && state.cage && (d.cage_id === state.cage.id ||
      (state.plans?.items || []).some((it) => planItemId(it) === Number(d.plan_id)))) loadPlanList();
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
  try {
    const { body } = await api.get('/api/v1/openapi.json');
    hasPlanList = !!body.paths?.['/api/v1/cages/{cage}/plans']?.get;
  } catch { hasPlanList = false; }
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
