// Acceptances: the list (filters unit and outcome), the form that runs one (POST
// /api/v1/acceptances: a unit, a sheet of the station from GET /api/v1/specs, who authorises
// it; a 400's message shown beside the field it names) with the verdict table of the result,
// and one acceptance's page (its record and certificate links). In lab mode every rig's
// acceptances with the rig a column, no form (the lab runs none) and no certificates.
import { api } from './api.js';
import { clear, h, num, time } from './dom.js';
import { acceptanceApi, acceptanceHash, labMode, runHash, unitsBySerial } from './mode.js';
import { rigFilter } from './rig_filter.js';
import { certificateLinks, certificateListing, certificatesIssued, issuedCertificateLinks, outcomeBadge, verdictTable } from './verdicts.js';

const AUTH_KEY = 'fogrig.authorised_by';

function errorText(e) {
  return e.describe ? e.describe() : String(e);
}

// The form: each field with a message slot beside it; a 400 fills the slot of its field.
function acceptanceForm(units, specs, preset, onDone) {
  const unit = h('input', { id: 'accept-unit', name: 'unit_serial', list: 'accept-units', placeholder: 'serial', value: preset || '', spellcheck: 'false' });
  const spec = h('select', { id: 'accept-spec', name: 'spec' }, specs.map((s) => h('option', { value: s.name, disabled: !!s.error },
    s.error ? `${s.name} — does not load: ${s.error}` : `${s.name} — ${s.sheet_name} ${s.version} (${(s.part_numbers || []).join(', ')})`)));
  const by = h('input', { id: 'accept-authorised', name: 'authorised_by', placeholder: 'name (a certificate needs one)', value: sessionStorage.getItem(AUTH_KEY) || '' });
  const runs = h('input', { id: 'accept-runs', name: 'runs', placeholder: 'default: the unit\'s latest runs', spellcheck: 'false' });
  const fields = { unit_serial: unit, spec, authorised_by: by, runs };
  const slot = (name) => h('span', { class: 'field-error error', id: `accept-error-${name}`, hidden: true });
  const slots = Object.fromEntries(Object.keys(fields).map((k) => [k, slot(k)]));
  const general = h('p', { class: 'error', id: 'accept-error', hidden: true });
  const result = h('div', { id: 'accept-result' });
  const submit = h('button', { type: 'submit', class: 'primary', id: 'accept-submit' }, 'Run the acceptance');
  const row = (label, name, hint) => h('tr', { dataset: { field: name } }, h('th', {}, h('label', { for: fields[name].id }, label)),
    h('td', {}, fields[name], ' ', slots[name]), h('td', { class: 'muted small' }, hint));
  const reset = () => {
    for (const [k, el] of Object.entries(fields)) {
      el.classList.remove('invalid');
      slots[k].hidden = true;
    }
    general.hidden = true;
  };
  const form = h('form', { id: 'accept-form', novalidate: true, onsubmit: async (e) => {
    e.preventDefault();
    reset();
    const body = { unit_serial: unit.value.trim(), spec: spec.value };
    if (by.value.trim()) body.authorised_by = by.value.trim();
    sessionStorage.setItem(AUTH_KEY, by.value.trim());
    if (runs.value.trim()) body.runs = runs.value.split(/[\s,]+/).filter(Boolean).map((x) => (/^\d+$/.test(x) ? Number(x) : x));
    submit.disabled = true;
    clear(result, h('p', { class: 'muted' }, 'judging…'));
    try {
      const rec = await api('/api/v1/acceptances', { method: 'POST', body });
      clear(result, h('h3', {}, h('a', { href: `#/acceptances/${rec.id}` }, `Acceptance #${rec.id}`), ` · ${rec.unit.serial} · ${rec.spec.name} `, outcomeBadge(rec.outcome)),
        (rec.errors || []).length ? h('ul', { class: 'error' }, rec.errors.map((x) => h('li', {}, typeof x === 'string' ? x : JSON.stringify(x)))) : null,
        verdictTable(rec, 'accept-verdicts'));
      onDone(rec);
    } catch (err) {
      clear(result);
      const top = err.field ? err.field.split(/[.[]/)[0] : null;
      if (top && slots[top]) {
        fields[top].classList.add('invalid');
        slots[top].textContent = errorText(err);
        slots[top].hidden = false;
        fields[top].focus();
      } else {
        general.textContent = errorText(err);
        general.hidden = false;
      }
    } finally {
      submit.disabled = false;
    }
  } },
  h('datalist', { id: 'accept-units' }, units.map((u) => h('option', { value: u.serial }, u.part_number || ''))),
  h('table', { class: 'kv form' }, h('tbody', {},
    row('Unit', 'unit_serial', 'its serial, as it reported it'),
    row('Sheet', 'spec', specs.length ? 'the station\'s sheets (acceptance.specs_dir)' : 'this station lists no sheets'),
    row('Authorised by', 'authorised_by', 'who authorises the acceptance'),
    row('Runs', 'runs', 'run ids, comma-separated (optional)'))),
  h('p', {}, submit, h('span', { class: 'muted small' }, ' needs the operator token (POST /api/v1/acceptances)')), general, result);
  return form;
}

export function acceptancesView(root, params, { go, showError }) {
  const lab = labMode();
  const columns = [lab ? 'rig' : null, 'id', 'created', 'unit', 'sheet', 'rule', 'outcome', 'authorised by', lab ? null : 'certificate'].filter(Boolean);
  const unit = params.get('unit') || '';
  const outcome = params.get('outcome') || '';
  const rig = lab ? params.get('rig') || '' : '';
  const rigSel = lab ? rigFilter(rig) : null;
  const unitIn = h('input', { id: 'filter-unit', name: 'unit', list: 'filter-units', placeholder: 'any unit', value: unit, spellcheck: 'false' });
  const outSel = h('select', { id: 'filter-outcome', name: 'outcome' }, h('option', { value: '' }, 'any outcome'),
    ['pass', 'fail', 'error'].map((o) => h('option', { value: o, selected: o === outcome }, o)));
  const unitList = h('datalist', { id: 'filter-units' });
  const filters = h('form', { class: 'filters', onsubmit: (e) => {
    e.preventDefault();
    const p = new URLSearchParams();
    if (unitIn.value.trim()) p.set('unit', unitIn.value.trim());
    if (outSel.value) p.set('outcome', outSel.value);
    if (rigSel && rigSel.value) p.set('rig', rigSel.value);
    go(`#/acceptances${p.toString() ? `?${p}` : ''}`);
  } }, lab ? h('label', {}, 'Rig ', rigSel) : null, h('label', {}, 'Unit ', unitIn), unitList, h('label', {}, 'Outcome ', outSel), h('button', { type: 'submit' }, 'Filter'),
  unit || outcome || rig ? h('a', { href: '#/acceptances', class: 'button link' }, 'clear') : null);
  outSel.addEventListener('change', () => filters.requestSubmit());
  if (rigSel) rigSel.addEventListener('change', () => filters.requestSubmit());
  const body = h('tbody', {}, h('tr', {}, h('td', { colspan: columns.length, class: 'muted' }, 'loading…')));
  const formBox = lab ? null : h('section', { class: 'card no-print', id: 'accept-card' }, h('h2', {}, 'Run an acceptance'), h('p', { class: 'muted' }, 'loading the units and sheets…'));
  clear(root, h('h1', {}, lab ? 'Acceptances of every rig' : 'Acceptances'), formBox, filters,
    h('table', { class: 'runs', id: 'acceptances-table' },
      h('thead', {}, h('tr', {}, columns.map((c) => h('th', {}, c)))), body));

  let cancelled = false;
  async function load() {
    const q = new URLSearchParams({ limit: '200' });
    if (unit) q.set('unit', unit);
    if (outcome) q.set('outcome', outcome);
    if (rig) q.set('rig', rig);
    try {
      const d = await api(`/api/v1/acceptances?${q}`);
      const certs = d.acceptances.length ? await certificatesIssued(d.acceptances[0].id) : false;
      if (cancelled) return;
      clear(body, d.acceptances.length ? d.acceptances.map((a) => h('tr', { class: 'clickable', dataset: { acceptance: a.id, rig: a.rig }, onclick: (e) => { if (!e.target.closest('a')) go(acceptanceHash(a.id, a.rig)); } },
        lab ? h('td', {}, a.rig) : null,
        h('td', { class: 'num' }, h('a', { href: acceptanceHash(a.id, a.rig) }, `#${a.id}`)), h('td', {}, time(a.created_at)),
        h('td', {}, h('a', { href: `#/units/${encodeURIComponent(a.unit_serial)}` }, a.unit_serial)), h('td', {}, `${a.spec.name} ${a.spec.version}`),
        h('td', {}, a.decision_rule), h('td', {}, outcomeBadge(a.outcome)), h('td', {}, a.authorised_by || '–'),
        lab ? null : h('td', {}, certs ? certificateLinks(a.id, a.authorised_by) : h('span', { class: 'muted small' }, 'not issued here'))))
        : h('tr', {}, h('td', { colspan: columns.length, class: 'muted' }, unit || outcome || rig ? 'no acceptance matches' : 'no acceptances yet')));
      showError(null);
    } catch (e) {
      if (cancelled) return;
      showError(e);
      clear(body, h('tr', {}, h('td', { colspan: columns.length, class: 'error' }, errorText(e))));
    }
  }
  load();
  if (lab) {  // the units for the filter's list; no form
    api('/api/v1/units').then((u) => {
      if (!cancelled) clear(unitList, unitsBySerial(u.units).map((x) => h('option', { value: x.serial })));
    }).catch(() => {});
    return () => { cancelled = true; };
  }
  (async () => {
    let units = [], specs = [], note = null;
    try {
      units = (await api('/api/v1/units')).units;
    } catch (e) {
      note = errorText(e);
    }
    try {
      specs = (await api('/api/v1/specs')).specs;
    } catch (e) {
      if (e.status !== 404) note = errorText(e);
      else note = 'this daemon runs no acceptances (no acceptance service)';
    }
    if (cancelled) return;
    clear(unitList, units.map((u) => h('option', { value: u.serial })));
    if (!note && !specs.length) note = 'this station lists no sheets to run (the daemon\'s acceptance.specs_dir is unset or empty)';
    if (note && !specs.length) return clear(formBox, h('h2', {}, 'Run an acceptance'), h('p', { class: 'muted', id: 'accept-unavailable' }, note));
    clear(formBox, h('h2', {}, 'Run an acceptance'), acceptanceForm(units, specs, unit, () => load()));
  })();
  return () => { cancelled = true; };
}

// The certificates issued of the acceptance, newest first, each as it was handed out.
function issuedSection(listing, rig) {
  const issued = (listing && listing.certificates) || [];
  return h('section', { class: 'card' }, h('h2', {}, 'Certificates issued'), !listing
    ? h('p', { class: 'muted' }, 'cannot list the certificates issued now')
    : issued.length
      ? h('table', { id: 'issued-certificates' }, h('thead', {}, h('tr', {}, h('th', {}, 'certificate'), h('th', {}, 'issued'), h('th', {}, ''))),
        h('tbody', {}, issued.map((c) => h('tr', { dataset: { certificate: c.certificate_id } },
          h('td', {}, h('code', {}, c.certificate_id)), h('td', {}, time(c.issued_at)), h('td', {}, issuedCertificateLinks(c.certificate_id, rig))))))
      : h('p', { class: 'muted', id: 'no-certificates-issued' }, labMode() ? `rig ${rig} has issued no certificate of this acceptance` : 'none issued yet'));
}

// rig: the acceptance's rig in lab mode (else unused).
export function acceptanceView(root, id, { showError }, rig = null) {
  let cancelled = false;
  const lab = labMode();
  clear(root, h('p', { class: 'muted' }, `loading acceptance ${id}…`));
  (async () => {
    try {
      const rec = await api(acceptanceApi(id, rig));
      const listing = await certificateListing(id, rig);
      if (cancelled) return;
      const certs = Boolean(listing && listing.issuing);
      const issuedBox = h('div', { id: 'issued-box' }, issuedSection(listing, rig));
      const refreshIssued = async () => {
        const again = await certificateListing(id, rig);
        if (!cancelled) clear(issuedBox, issuedSection(again, rig));
      };
      const f = (k, v) => [h('dt', {}, k), h('dd', {}, v ?? '–')];
      const serial = rec.unit && rec.unit.serial;
      clear(root,
        h('div', { class: 'run-head' },
          h('h1', {}, `Acceptance #${rec.id} · `, lab ? [h('span', { class: 'rig', id: 'acceptance-rig' }, `rig ${rig}`), ' · '] : null, h('a', { href: `#/units/${encodeURIComponent(serial)}` }, serial), ' ', outcomeBadge(rec.outcome)),
          h('dl', { class: 'facts', id: 'acceptance-facts' },
            f('created', time(rec.created_at)), f('sheet', `${rec.spec.name} ${rec.spec.version}`), f('decision rule', `${rec.decision_rule}, k = ${num(rec.coverage_factor, 3)}`),
            f('part number', rec.unit.part_number), f('firmware', rec.unit.firmware), f('authorised by', rec.authorised_by || '–'),
            f('policy', rec.policy), f('conditional pass counts', rec.conditional_pass_counts ? 'yes' : 'no'),
            f('sheet sha256', h('code', { class: 'small' }, (rec.spec.sha256 || '').slice(0, 16) + '…'))),
          h('p', { class: 'docs no-print' }, certs ? ['Issue a certificate: ', certificateLinks(rec.id, rec.authorised_by, refreshIssued)] : h('span', { class: 'muted', id: 'no-certificates' },
            lab ? `the lab issues no certificates: rig ${rig} signs them, and those it issued are below` : 'this daemon issues no new certificates (no station key)'))),
        issuedBox,
        (rec.errors || []).length ? h('section', { class: 'card' }, h('h2', {}, 'Errors'), h('ul', { class: 'error' }, rec.errors.map((x) => h('li', {}, typeof x === 'string' ? x : JSON.stringify(x))))) : null,
        h('section', { class: 'card' }, h('h2', {}, 'Verdicts'), verdictTable(rec),
          (rec.not_assessed || []).length ? h('p', { class: 'muted' }, `not assessed (stopped on the first failure): ${rec.not_assessed.join(', ')}`) : null),
        h('div', { class: 'cols' },
          h('section', { class: 'card' }, h('h2', {}, 'Runs'), h('p', {}, (rec.runs || []).map((r) => [h('a', { class: 'button', href: runHash(r, rig) }, `run ${r}`)]))),
          h('section', { class: 'card' }, h('h2', {}, 'Equipment'), (rec.equipment || []).length
            ? h('table', {}, h('tbody', {}, rec.equipment.map((e) => h('tr', {}, h('td', {}, e.kind), h('td', {}, `${e.model} s/n ${e.serial}`), h('td', {}, `calibration due ${e.calibration_due}`)))))
            : h('p', { class: 'muted' }, 'none listed'))));
      showError(null);
    } catch (e) {
      if (cancelled) return;
      showError(e);
      clear(root, h('h1', {}, lab ? `Acceptance ${id} of rig ${rig}` : `Acceptance ${id}`), h('p', { class: 'error' }, errorText(e)));
    }
  })();
  return () => { cancelled = true; };
}
