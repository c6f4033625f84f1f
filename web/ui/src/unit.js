// A unit under test: its identity, the runs that recorded it (links to the run page), its
// acceptances (outcome, sheet, date, certificate links when the daemon issues them), per
// requirement the trend of the estimate over its acceptances with ± U and the limits, and the
// calibration files its ground calibrations made (download links). In lab mode across rigs:
// each rig's identity of it, every entry with its rig, no certificates, nothing to run.
import { api, openDocument } from './api.js';
import { clear, h, statusBadge, time } from './dom.js';
import { acceptanceHash, labMode, runHash } from './mode.js';
import { trendPlot } from './plots.js';
import { certificateLinks, certificatesIssued, outcomeBadge } from './verdicts.js';

function section(title, ...content) {
  return h('section', { class: 'card' }, h('h2', {}, title), ...content);
}

function identity(u) {
  const f = (k, v) => [h('dt', {}, k), h('dd', {}, v || '–')];
  return h('dl', { class: 'facts', id: 'unit-identity' },
    f('part number', u.part_number), f('type', u.unit_type), f('hardware', u.hardware_revision),
    f('firmware', u.firmware), f('first seen', time(u.first_seen)), f('last seen', time(u.last_seen)));
}

// The lab's unit: each rig's identity reply of it (part number, firmware… as that rig has it).
function rigIdentities(rigs) {
  return h('table', { id: 'unit-rigs' },
    h('thead', {}, h('tr', {}, ['rig', 'part number', 'type', 'hardware', 'firmware', 'first seen', 'last seen', 'runs'].map((c) => h('th', {}, c)))),
    h('tbody', {}, rigs.map((u) => h('tr', { dataset: { rig: u.rig } },
      h('td', {}, u.rig), h('td', {}, u.part_number || '–'), h('td', {}, u.unit_type || '–'), h('td', {}, u.hardware_revision || '–'),
      h('td', {}, u.firmware || '–'), h('td', {}, time(u.first_seen)), h('td', {}, time(u.last_seen)), h('td', { class: 'num' }, String(u.run_count ?? '–'))))));
}

function runsTable(runs) {
  if (!runs.length) return h('p', { class: 'muted' }, 'no run recorded this unit');
  const lab = labMode();
  return h('div', { class: 'scroll' }, h('table', { id: 'unit-runs' },
    h('thead', {}, h('tr', {}, [lab ? 'rig' : null, 'run', 'procedure', 'status', 'created', 'stream', 'unit name', 'serial from'].filter(Boolean).map((c) => h('th', {}, c)))),
    h('tbody', {}, runs.map((r) => h('tr', { dataset: { run: r.run_id, rig: r.rig } },
      lab ? h('td', {}, r.rig) : null,
      h('td', { class: 'num' }, h('a', { href: runHash(r.run_id, r.rig) }, String(r.run_id))), h('td', {}, r.procedure),
      h('td', {}, statusBadge(r.status)), h('td', {}, time(r.created_at)), h('td', { class: 'num' }, String(r.stream)),
      h('td', {}, r.unit_name || ''), h('td', {}, r.source === 'request' ? 'the run request' : 'the unit'))))));
}

function calibrationsTable(files) {
  if (!files.length) return h('p', { class: 'muted', id: 'unit-calibrations' }, 'no ground calibration of this unit made a calibration file');
  const lab = labMode();
  return h('table', { id: 'unit-calibrations' },
    h('thead', {}, h('tr', {}, [lab ? 'rig' : null, 'run', 'stream', 'made', 'file'].filter(Boolean).map((c) => h('th', {}, c)))),
    h('tbody', {}, files.map((f) => h('tr', {},
      lab ? h('td', {}, f.rig) : null,
      h('td', { class: 'num' }, h('a', { href: runHash(f.run_id, f.rig) }, String(f.run_id))), h('td', { class: 'num' }, String(f.stream)),
      h('td', {}, time(f.created_at)), h('td', {}, h('a', { href: f.href, dataset: { calibration: f.run_id }, onclick: (e) => {
        e.preventDefault();  // fetched with the token, saved under a name that says whose it is
        openDocument(f.href, `${lab ? `${f.rig}-` : ''}run-${f.run_id}-stream-${f.stream}-calibration.json`).catch((err) => alert(err.describe ? err.describe() : String(err)));
      } }, 'calibration.json'))))));
}

function acceptancesTable(list, summaries, certs) {
  const lab = labMode();
  if (!list.length) return h('p', { class: 'muted' }, lab ? 'no rig has judged it yet' : 'no acceptance yet (Acceptances: run one)');
  return h('table', { id: 'unit-acceptances' },
    h('thead', {}, h('tr', {}, [lab ? 'rig' : null, 'acceptance', 'created', 'sheet', 'outcome', certs ? 'certificate' : null].filter(Boolean).map((c) => h('th', {}, c)))),
    h('tbody', {}, list.map((a) => h('tr', { dataset: { acceptance: a.id, rig: a.rig } },
      lab ? h('td', {}, a.rig) : null,
      h('td', { class: 'num' }, h('a', { href: acceptanceHash(a.id, a.rig) }, `#${a.id}`)), h('td', {}, time(a.created_at)),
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
      const lab = labMode();
      // The lab's identity: the first rig's (each rig's in its table below).
      const who = lab ? { ...(u.rigs[0] || {}), ...u } : u;
      const summaries = new Map(acc.acceptances.map((a) => [a.id, a]));
      const certs = u.acceptances.length ? await certificatesIssued(u.acceptances[0].id) : false;
      if (cancelled) return;
      const plots = section('Trends: each requirement over the acceptances (estimate ± U, limits dashed)');
      plots.id = 'trends';
      clear(root,
        h('div', { class: 'run-head' }, h('h1', {}, `Unit ${u.serial} `, u.acceptances[0] ? outcomeBadge(u.acceptances[0].outcome) : null), identity(who),
          h('p', { class: 'no-print' }, h('a', { class: 'button', href: `#/acceptances?unit=${enc}` }, 'Acceptances of this unit'),
            lab ? null : h('a', { class: 'button', href: `#/acceptances?unit=${enc}&new=1` }, 'Run an acceptance'))),
        lab ? section(`Rigs (${u.rigs.length}): the unit as each rig knows it`, rigIdentities(u.rigs)) : null,
        section(`Acceptances (${u.acceptances.length})`, acceptancesTable(u.acceptances, summaries, certs),
          u.acceptances.length && !certs ? h('p', { class: 'muted small', id: 'no-certificates' },
            lab ? 'the lab serves no certificates: the rig that judged the unit signs them' : 'this daemon issues no certificates (no station key)') : null),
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
