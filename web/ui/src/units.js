// The units under test: serial, part, type, runs, last run, last acceptance outcome; a search
// over serial, part number, type and firmware (in the page: the API lists every unit). In lab
// mode one row per serial with the rigs that know it.
import { api } from './api.js';
import { clear, h, statusBadge, time } from './dom.js';
import { acceptanceHash, labMode, runHash, unitsBySerial } from './mode.js';
import { outcomeBadge } from './verdicts.js';

const DETAILS = 100;  // units whose last run is fetched (GET /units/{serial} each)

export function unitsView(root, params, { go, showError }) {
  const lab = labMode();
  const columns = ['serial', lab ? 'rigs' : null, 'part number', 'type', 'firmware', 'runs', 'last run', 'last acceptance'].filter(Boolean);
  const q = h('input', { id: 'units-search', type: 'search', placeholder: 'serial, part number, type, firmware…', value: params.get('q') || '' });
  const body = h('tbody', {}, h('tr', {}, h('td', { colspan: columns.length, class: 'muted' }, 'loading…')));
  const count = h('p', { class: 'muted small', id: 'units-count' });
  clear(root, h('h1', {}, 'Units under test'),
    h('form', { class: 'filters', onsubmit: (e) => e.preventDefault() }, h('label', {}, 'Search ', q)),
    h('table', { class: 'runs', id: 'units-table' },
      h('thead', {}, h('tr', {}, columns.map((c) => h('th', {}, c)))),
      body),
    count);

  let units = [];
  const lastAcceptance = new Map();  // serial -> newest acceptance summary
  const lastRun = new Map();         // serial -> newest run link
  function render() {
    const needle = q.value.trim().toLowerCase();
    const shown = units.filter((u) => !needle || [u.serial, u.part_number, u.unit_type, u.firmware].some((f) => (f || '').toLowerCase().includes(needle)));
    count.textContent = `${shown.length} of ${units.length} units`;
    if (!shown.length) return clear(body, h('tr', {}, h('td', { colspan: columns.length, class: 'muted' }, units.length ? `no unit matches "${q.value.trim()}"` : 'no units yet: a run records the units it measures')));
    clear(body, shown.map((u) => {
      const a = lastAcceptance.get(u.serial), r = lastRun.get(u.serial);
      const href = `#/units/${encodeURIComponent(u.serial)}`;
      return h('tr', { class: 'clickable', dataset: { serial: u.serial }, onclick: (e) => { if (e.target.tagName !== 'A') go(href); } },
        h('td', {}, h('a', { href }, u.serial)), lab ? h('td', { class: 'small' }, (u.rigs || []).join(', ')) : null, h('td', {}, u.part_number || '–'), h('td', {}, u.unit_type || '–'),
        h('td', {}, u.firmware || '–'), h('td', { class: 'num' }, String(u.run_count ?? '–')),
        h('td', {}, r ? [h('a', { href: runHash(r.run_id, r.rig) }, `${lab ? `${r.rig} ` : ''}${r.run_id} · ${r.procedure}`), ' ', statusBadge(r.status), h('span', { class: 'muted small' }, ` ${time(r.created_at)}`)] : '–'),
        h('td', {}, a ? [h('a', { href: acceptanceHash(a.id, a.rig) }, lab ? `${a.rig} #${a.id}` : `#${a.id}`), ' ', outcomeBadge(a.outcome), h('span', { class: 'muted small' }, ` ${a.spec.name} · ${time(a.created_at)}`)] : h('span', { class: 'muted' }, 'none')));
    }));
  }
  q.addEventListener('input', () => {
    history.replaceState(null, '', q.value.trim() ? `#/units?q=${encodeURIComponent(q.value.trim())}` : '#/units');
    render();
  });

  let cancelled = false;
  (async () => {
    try {
      const [u, acc] = await Promise.all([api('/api/v1/units'), api('/api/v1/acceptances?limit=1000')]);
      if (cancelled) return;
      units = unitsBySerial(u.units);
      for (const a of acc.acceptances) if (!lastAcceptance.has(a.unit_serial)) lastAcceptance.set(a.unit_serial, a);  // newest first
      render();
      showError(null);
      const details = await Promise.all(units.slice(0, DETAILS).map((x) => api(`/api/v1/units/${encodeURIComponent(x.serial)}`).catch(() => null)));
      if (cancelled) return;
      for (const d of details) if (d && d.runs.length) lastRun.set(d.serial, d.runs[0]);
      render();
    } catch (e) {
      if (cancelled) return;
      showError(e);
      clear(body, h('tr', {}, h('td', { colspan: columns.length, class: 'error' }, e.describe ? e.describe() : String(e))));
    }
  })();
  return () => { cancelled = true; };
}
