// The operator page: a hash router over its views (runs, a run, live, start; units, a unit,
// acceptances, an acceptance, fleet), the API token (kept in sessionStorage, sent as
// Authorization: Bearer) and the daemon's health. Served by `fogrig lab serve` (health says
// "mode": "lab") it is the lab's read-only page: runs and acceptances of every rig, named
// #/rigs/{rig}/runs/{id} and #/rigs/{rig}/acceptances/{id}, no live view and nothing that
// starts, stops or answers anything (mode.js).
import { acceptancesView, acceptanceView } from './acceptances.js';
import { api, setToken, token } from './api.js';
import { fleetView } from './fleet.js';
import { liveView } from './live_view.js';
import { onState, reconnect } from './live.js';
import { labMode, setLabMode } from './mode.js';
import { destroyPlots } from './plots.js';
import { runView } from './run.js';
import { runsView } from './runs.js';
import { startView } from './start.js';
import { unitView } from './unit.js';
import { unitsView } from './units.js';

const view = document.getElementById('view');
const banner = document.getElementById('banner');
let cleanup = null;

function showError(e) {
  banner.hidden = !e;
  banner.textContent = e ? (e.describe ? e.describe() : String(e)) : '';
}

function go(hash) {
  if (location.hash === hash) route();
  else location.hash = hash;
}

function route() {
  if (cleanup) cleanup();
  cleanup = null;
  destroyPlots();
  showError(null);
  const hash = location.hash.replace(/^#/, '') || '/runs';
  const [path, query] = hash.split('?');
  const params = new URLSearchParams(query || '');
  const parts = path.split('/').filter(Boolean);
  const ctx = { go, showError, params };
  // The lab's #/rigs/{rig}/runs/{id} and #/rigs/{rig}/acceptances/{id}.
  const rig = labMode() && parts[0] === 'rigs' && parts[1] && parts[3] ? decodeURIComponent(parts[1]) : null;
  const nav = rig ? parts[2] : parts[0];
  for (const a of document.querySelectorAll('[data-nav]')) a.classList.toggle('active', a.dataset.nav === nav);
  if (rig && parts[2] === 'runs') cleanup = runView(view, Number(parts[3]), ctx, rig);
  else if (rig && parts[2] === 'acceptances') cleanup = acceptanceView(view, Number(parts[3]), ctx, rig);
  else if (labMode() && (parts[0] === 'live' || parts[0] === 'start' || (parts[0] === 'runs' && parts[1]) || (parts[0] === 'acceptances' && parts[1]))) {
    cleanup = runsView(view, new URLSearchParams(), ctx);  // a rig's page address: the lab has no such view
  }
  else if (parts[0] === 'runs' && parts[1]) cleanup = runView(view, Number(parts[1]), ctx);
  else if (parts[0] === 'live') cleanup = liveView(view, ctx);
  else if (parts[0] === 'start') cleanup = startView(view, ctx);
  else if (parts[0] === 'units' && parts[1]) cleanup = unitView(view, decodeURIComponent(parts[1]), ctx);
  else if (parts[0] === 'units') cleanup = unitsView(view, params, ctx);
  else if (parts[0] === 'acceptances' && parts[1]) cleanup = acceptanceView(view, Number(parts[1]), ctx);
  else if (parts[0] === 'acceptances') cleanup = acceptancesView(view, params, ctx);
  else if (parts[0] === 'fleet') cleanup = fleetView(view, params, ctx);
  else cleanup = runsView(view, params, ctx);
  window.scrollTo(0, 0);
}

// Who the token names (GET /api/v1/whoami): "signed in as otto (operator)". The lab has no
// whoami: whether its list of rigs answers says whether the token (or none) is let in.
async function tokenState() {
  const el = document.getElementById('token-state');
  el.textContent = token() ? 'token set (this tab)' : 'no token';
  if (labMode()) {
    try {
      await api('/api/v1/rigs');
      el.textContent = token() ? 'token accepted (viewer)' : 'no token needed here';
    } catch (e) {
      if (e.status === 401) el.textContent = token() ? 'token refused' : 'no token: enter the viewer token';
    }
    return;
  }
  try {
    const w = await api('/api/v1/whoami');
    if (w.name) el.textContent = `signed in as ${w.name} (${w.role})`;
    else if (!w.auth_enabled) el.textContent = 'no tokens on this daemon';
  } catch (e) {
    if (token()) el.textContent = e.status === 401 ? 'token refused' : 'token set (this tab)';
  }
}

document.getElementById('token-form').addEventListener('submit', (e) => {
  e.preventDefault();
  const input = document.getElementById('token');
  setToken(input.value.trim());
  input.value = '';
  tokenChanged();
});
document.getElementById('token-clear').addEventListener('click', () => {
  setToken('');
  tokenChanged();
});

function tokenChanged() {
  tokenState();
  route();
  if (labMode()) return;
  reconnect();
  labRefused = false;
  labLine();
}

// The server's health; resolves with it (null when unreachable).
async function health() {
  const el = document.getElementById('health');
  try {
    const h = await api('/api/v1/health');
    if (h.mode === 'lab') {
      el.textContent = `fogrig lab serve ${h.version} · read-only, every rig · up ${Math.round(h.uptime_s)} s`;
      el.title = `lab store ${h.lab_id}`;
    } else {
      el.textContent = `fogrigd ${h.version} · up ${Math.round(h.uptime_s)} s`;
      el.title = `database ${h.db}`;
    }
    el.classList.remove('error');
    return h;
  } catch (e) {
    el.textContent = e.describe ? e.describe() : String(e);
    el.classList.add('error');
    return null;
  }
}

// Lab mode: the page shows nothing of a rig's own (the live view, starting a procedure, the lab
// uploader's line) and says whose page it is.
function enterLabMode() {
  setLabMode(true);
  document.title = 'fogrig lab';
  for (const a of document.querySelectorAll('[data-nav="live"], [data-nav="start"]')) a.remove();
  document.querySelector('.brand').textContent = 'fogrig lab';
  document.getElementById('token').placeholder = 'viewer token';
}

// The rig's lab uploader (GET /api/v1/rig "lab"): one line, shown only when it is configured.
// Refused (401/403): not asked again until the token changes.
let labRefused = false;
async function labLine() {
  const el = document.getElementById('lab');
  if (labRefused || labMode()) return;
  try {
    const lab = (await api('/api/v1/rig')).lab;
    if (!lab || !lab.enabled) { el.hidden = true; return; }
    const ago = lab.last_upload ? `${Math.round((Date.now() - Date.parse(lab.last_upload)) / 1000)} s ago` : 'never';
    const backlog = lab.backlog ? `${lab.backlog.rows} rows, ${(lab.backlog.chunk_bytes / 1e6).toFixed(1)} MB` : '?';
    const failing = lab.consecutive_failures > 0;
    el.textContent = `lab ${lab.rig_id}: ${failing ? 'failing' : lab.connected ? 'connected' : 'connecting'} · uploaded ${ago} · backlog ${backlog}`;
    el.title = lab.last_error ? `last error (${lab.last_error.time}): ${lab.last_error.message}` : 'no upload error';
    el.classList.toggle('error', failing);
    el.hidden = false;
  } catch (e) {
    el.hidden = true;
    labRefused = e.status === 401 || e.status === 403;
  }
}

onState((s) => {
  const el = document.getElementById('health');
  el.dataset.live = s;
});

// Health first: it says whether this is a rig's page or the lab's, before any view asks for
// anything (unreachable: the rig's page, whose views then say so).
(async () => {
  const h = await health();
  if (h && h.mode === 'lab') enterLabMode();
  window.addEventListener('hashchange', route);
  tokenState();
  setInterval(health, 10000);
  if (!labMode()) {
    labLine();
    setInterval(labLine, 5000);
  }
  route();
})();
