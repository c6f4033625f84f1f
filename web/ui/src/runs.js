// The runs list: filters (procedure, status, text), paging with the API's next_before. In lab
// mode every rig's runs, the rig a column and a filter (GET /api/v1/rigs); the procedure a name
// to type (the lab has no catalogue); the text search is the API's q on both.
import { api } from './api.js';
import { clear, duration, h, statusBadge, time } from './dom.js';
import { labMode, runHash } from './mode.js';
import { rigFilter } from './rig_filter.js';

const STATUSES = ['planned', 'running', 'paused', 'completed', 'stopped', 'aborted', 'halted', 'failed', 'interrupted'];
const PAGE = 25;

function runDuration(r) {
  const p = r.progress || {};
  if (typeof p.rig_elapsed_s === 'number') return duration(p.rig_elapsed_s);
  return '–';
}

// params: URLSearchParams of the hash (#/runs?procedure=&status=&q=&before=&limit=; the lab's
// also rig=, no q).
export function runsView(root, params, { go, showError }) {
  const lab = labMode();
  const procedure = params.get('procedure') || '';
  const status = params.get('status') || '';
  const q = (params.get('q') || '').trim();
  const rig = lab ? params.get('rig') || '' : '';
  const before = params.get('before') || '';
  // The befores of the newer pages; the lab's cursors ("<created_at>,<rig>,<id>") hold commas.
  const SEP = lab ? '|' : ',';
  const pages = (params.get('pages') || '').split(SEP).filter(Boolean);

  const link = (changes) => {
    const p = new URLSearchParams(params);
    for (const [k, v] of Object.entries(changes)) {
      if (v) p.set(k, v);
      else p.delete(k);
    }
    return `#/runs?${p.toString()}`;
  };

  const procSelect = lab
    ? h('input', { name: 'procedure', id: 'filter-procedure', type: 'search', placeholder: 'any procedure', value: procedure, spellcheck: 'false' })
    : h('select', { name: 'procedure', id: 'filter-procedure' }, h('option', { value: '' }, 'any procedure'));
  const rigSelect = lab ? rigFilter(rig) : null;
  const statusSelect = h('select', { name: 'status', id: 'filter-status' }, h('option', { value: '' }, 'any status'),
    STATUSES.map((s) => h('option', { value: s, selected: s === status }, s)));
  const text = h('input', { name: 'q', id: 'filter-text', type: 'search', placeholder: 'text: id, operator, reason…', value: params.get('q') || '' });
  const form = h('form', { class: 'filters', onsubmit: (e) => {
    e.preventDefault();
    go(link({ procedure: procSelect.value.trim(), status: statusSelect.value, q: text.value.trim(), rig: lab ? rigSelect.value : '', before: '', pages: '' }));
  } }, lab ? h('label', {}, 'Rig ', rigSelect) : null, h('label', {}, 'Procedure ', procSelect), h('label', {}, 'Status ', statusSelect),
  text, h('button', { type: 'submit' }, 'Filter'),
  (procedure || status || q || rig) ? h('a', { href: '#/runs', class: 'button link' }, 'clear') : null);
  procSelect.addEventListener('change', () => form.requestSubmit());
  statusSelect.addEventListener('change', () => form.requestSubmit());
  if (rigSelect) rigSelect.addEventListener('change', () => form.requestSubmit());
  const columns = [lab ? 'rig' : null, 'id', 'procedure', 'status', 'created', 'rig time', 'progress', 'operator', 'reason'].filter(Boolean);

  const body = h('tbody', {}, h('tr', {}, h('td', { colspan: columns.length, class: 'muted' }, 'loading…')));
  const pager = h('div', { class: 'pager' });
  const note = h('p', { class: 'muted small' });
  clear(root,
    h('h1', {}, 'Runs'),
    form,
    h('table', { class: 'runs', id: 'runs-table' },
      h('thead', {}, h('tr', {}, columns.map((c) => h('th', {}, c)))),
      body),
    pager, note);

  if (!lab) {
    api('/api/v1/procedures').then((d) => {
      for (const p of d.procedures) procSelect.append(h('option', { value: p.name, selected: p.name === procedure }, p.name));
    }).catch(() => {
      if (procedure) procSelect.append(h('option', { value: procedure, selected: true }, procedure));
    });
  }

  let timer = null;
  async function load() {
    const limit = Math.min(1000, Math.max(1, Math.floor(Number(params.get('limit'))) || PAGE));
    const query = new URLSearchParams({ limit: String(limit) });
    if (procedure) query.set('procedure', procedure);
    if (status) query.set('status', status);
    if (q) query.set('q', q);  // searched by the API over every run, so paging covers the matches
    if (rig) query.set('rig', rig);
    if (before) query.set('before', before);
    try {
      const d = await api(`/api/v1/runs?${query}`);
      const runs = d.runs;
      note.textContent = q ? `runs whose id, procedure, status, operator or reason contain "${q}"` : '';
      const none = before && d.runs.length === 0 ? 'no older runs' : q ? `no run contains "${q}"` : 'no runs';
      clear(body, runs.length === 0 ? h('tr', {}, h('td', { colspan: columns.length, class: 'muted' }, none)) : runs.map((r) => {
        const frac = r.progress && typeof r.progress.fraction === 'number' ? r.progress.fraction : null;
        const href = runHash(r.id, r.rig);
        return h('tr', { class: 'clickable', dataset: { run: r.id, rig: r.rig }, onclick: () => go(href) },
          lab ? h('td', {}, r.rig) : null,
          h('td', { class: 'num' }, h('a', { href }, String(r.id))),
          h('td', {}, r.procedure, r.simulated ? h('span', { class: 'tag' }, 'sim') : null),
          h('td', {}, statusBadge(r.status)),
          h('td', {}, time(r.created_at)),
          h('td', { class: 'num' }, runDuration(r)),
          h('td', {}, frac === null ? '–' : h('progress', { max: 1, value: frac, title: `${(100 * frac).toFixed(1)} %` })),
          h('td', {}, r.operator_name || ''),
          h('td', { class: 'reason' }, r.reason || ''));
      }));
      // pages: the stack of `before` values of the newer pages ('top' = the first page).
      const prev = pages[pages.length - 1];
      clear(pager,
        prev ? h('a', { class: 'button', id: 'newer', href: link({ before: prev === 'top' ? '' : prev, pages: pages.slice(0, -1).join(SEP) }) }, '← newer') : null,
        d.next_before ? h('a', { class: 'button', id: 'older', href: link({ before: String(d.next_before), pages: [...pages, before || 'top'].join(SEP) }) }, 'older →') : null);
      showError(null);
    } catch (e) {
      showError(e);
      clear(body, h('tr', {}, h('td', { colspan: columns.length, class: 'error' }, e.describe ? e.describe() : String(e))));
    }
    if (!before) timer = setTimeout(load, 5000);  // the first page follows new runs
  }
  load();
  return () => clearTimeout(timer);
}
