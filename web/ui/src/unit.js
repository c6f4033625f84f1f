// A unit under test: its identity, the runs that recorded it (links to the run page), its
// acceptances (outcome, sheet, date, certificate links when the daemon issues them), per
// requirement the trend of the estimate over its acceptances with ± U and the limits, and the
// calibration files its ground calibrations made (download links).
import { api, openDocument } from './api.js';
import { clear, h, statusBadge, time } from './dom.js';
import { trendPlot } from './plots.js';
import { certificateLinks, certificatesServed, outcomeBadge } from './verdicts.js';

function section(title, ...content) {
  return h('section', { class: 'card' }, h('h2', {}, title), ...content);
}

function identity(u) {
  const f = (k, v) => [h('dt', {}, k), h('dd', {}, v || '–')];
  return h('dl', { class: 'facts', id: 'unit-identity' },
    f('part number', u.part_number), f('type', u.unit_type), f('hardware', u.hardware_revision),
    f('firmware', u.firmware), f('first seen', time(u.first_seen)), f('last seen', time(u.last_seen)));
}

function runsTable(runs) {
  if (!runs.length) return h('p', { class: 'muted' }, 'no run recorded this unit');
  return h('div', { class: 'scroll' }, h('table', { id: 'unit-runs' },
    h('thead', {}, h('tr', {}, ['run', 'procedure', 'status', 'created', 'stream', 'unit name', 'serial from'].map((c) => h('th', {}, c)))),
    h('tbody', {}, runs.map((r) => h('tr', { dataset: { run: r.run_id } },
      h('td', { class: 'num' }, h('a', { href: `#/runs/${r.run_id}` }, String(r.run_id))), h('td', {}, r.procedure),
      h('td', {}, statusBadge(r.status)), h('td', {}, time(r.created_at)), h('td', { class: 'num' }, String(r.stream)),
      h('td', {}, r.unit_name || ''), h('td', {}, r.source === 'request' ? 'the run request' : 'the unit'))))));
}

function calibrationsTable(files) {
  if (!files.length) return h('p', { class: 'muted', id: 'unit-calibrations' }, 'no ground calibration of this unit made a calibration file');
  return h('table', { id: 'unit-calibrations' },
    h('thead', {}, h('tr', {}, ['run', 'stream', 'made', 'file'].map((c) => h('th', {}, c)))),
    h('tbody', {}, files.map((f) => h('tr', {},
      h('td', { class: 'num' }, h('a', { href: `#/runs/${f.run_id}` }, String(f.run_id))), h('td', { class: 'num' }, String(f.stream)),
      h('td', {}, time(f.created_at)), h('td', {}, h('a', { href: f.href, dataset: { calibration: f.run_id }, onclick: (e) => {
        e.preventDefault();  // fetched with the token, saved under a name that says whose it is
        openDocument(f.href, `run-${f.run_id}-stream-${f.stream}-calibration.json`).catch((err) => alert(err.describe ? err.describe() : String(err)));
      } }, 'calibration.json'))))));
}

function acceptancesTable(list, summaries, certs) {
  if (!list.length) return h('p', { class: 'muted' }, 'no acceptance yet (Acceptances: run one)');
  return h('table', { id: 'unit-acceptances' },
    h('thead', {}, h('tr', {}, ['acceptance', 'created', 'sheet', 'outcome', certs ? 'certificate' : null].filter(Boolean).map((c) => h('th', {}, c)))),
    h('tbody', {}, list.map((a) => h('tr', { dataset: { acceptance: a.id } },
      h('td', { class: 'num' }, h('a', { href: `#/acceptances/${a.id}` }, `#${a.id}`)), h('td', {}, time(a.created_at)),
      h('td', {}, `${a.spec.name} ${a.spec.version}`), h('td', {}, outcomeBadge(a.outcome)),
      certs ? h('td', {}, certificateLinks(a.id, summaries.get(a.id)?.authorised_by)) : null))));
}

function trends(el, requirements) {
  if (!requirements.length) return el.append(h('p', { class: 'muted' }, 'no requirement judged yet'));
  const grid = h('div', { class: 'grid3' });
  el.append(grid);
  requirements.forEach((r) => {
    const box = h('div', { class: 'plot trend', dataset: { plot: 'trend', requirement: r.requirement, parameter: r.parameter, points: r.history.length } });
    grid.append(box);
    trendPlot(box, { title: `${r.requirement} · ${r.parameter}`, unit: r.unit, history: r.history });
  });
}

export function unitView(root, serial, { showError }) {
  let cancelled = false;
  clear(root, h('p', { class: 'muted' }, `loading unit ${serial}…`));
  (async () => {
    try {
      const enc = encodeURIComponent(serial);
      const [u, acc] = await Promise.all([api(`/api/v1/units/${enc}`), api(`/api/v1/acceptances?unit=${enc}&limit=1000`)]);
      const summaries = new Map(acc.acceptances.map((a) => [a.id, a]));
      const certs = u.acceptances.length ? await certificatesServed(u.acceptances[0].id) : false;
      if (cancelled) return;
      const plots = section('Trends: each requirement over the acceptances (estimate ± U, limits dashed)');
      plots.id = 'trends';
      clear(root,
        h('div', { class: 'run-head' }, h('h1', {}, `Unit ${u.serial} `, u.acceptances[0] ? outcomeBadge(u.acceptances[0].outcome) : null), identity(u),
          h('p', { class: 'no-print' }, h('a', { class: 'button', href: `#/acceptances?unit=${enc}` }, 'Acceptances of this unit'),
            h('a', { class: 'button', href: `#/acceptances?unit=${enc}&new=1` }, 'Run an acceptance'))),
        section(`Acceptances (${u.acceptances.length})`, acceptancesTable(u.acceptances, summaries, certs),
          u.acceptances.length && !certs ? h('p', { class: 'muted small', id: 'no-certificates' }, 'this daemon issues no certificates (no station key)') : null),
        plots,
        section(`Calibration files (${(u.calibration_files || []).length})`, calibrationsTable(u.calibration_files || [])),
        section(`Runs (${u.runs.length}): every run that recorded the unit, each on its stream (stream 0: the run's rig clock); the pipelines judge every stream`, runsTable(u.runs)));
      trends(plots, u.requirements);
      showError(null);
    } catch (e) {
      if (cancelled) return;
      showError(e);
      clear(root, h('h1', {}, `Unit ${serial}`), h('p', { class: 'error' }, e.describe ? e.describe() : String(e)));
    }
  })();
  return () => { cancelled = true; };
}
