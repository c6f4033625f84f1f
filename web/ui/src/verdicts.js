// Shared by the acceptance views: outcome and verdict badges, the verdict table of an acceptance
// record (docs/acceptance.md "The record"), and the certificate links — shown only when the
// daemon serves certificates (a station key: the routes exist) and the acceptance names who
// authorised it (else the daemon answers 409).
import { api, ApiError, openDocument } from './api.js';
import { h, num } from './dom.js';
import { labMode } from './mode.js';

export function outcomeBadge(outcome) {
  return h('span', { class: `status outcome-${outcome}` }, String(outcome).replace('_', ' '));
}

function limit(v) {
  return typeof v === 'number' ? num(v, 4) : '–';
}

// The measurements of a record: requirement, parameter, estimate ± U, unit, limits, verdict, P.
export function verdictTable(record, id = 'verdicts') {
  const ms = record.measurements || [];
  if (!ms.length) return h('p', { class: 'muted' }, 'no measurements');
  return h('div', { class: 'wide' }, h('table', { class: 'verdicts', id },
    h('thead', {}, h('tr', {}, h('th', {}, 'requirement'), h('th', {}, 'parameter'), h('th', { class: 'num' }, 'estimate ± U'),
      h('th', {}, 'unit'), h('th', { class: 'num' }, 'lower limit'), h('th', { class: 'num' }, 'upper limit'),
      h('th', {}, 'verdict'), h('th', { class: 'num' }, 'P(conformance)'))),
    h('tbody', {}, ms.map((m) => h('tr', { dataset: { parameter: m.parameter, verdict: m.verdict } },
      h('td', {}, m.requirement), h('td', {}, m.parameter),
      h('td', { class: 'num' }, num(m.estimate, 5), typeof m.expanded_uncertainty === 'number' ? ` ± ${num(m.expanded_uncertainty, 2)}` : ''),
      h('td', {}, m.unit || ''), h('td', { class: 'num' }, limit(m.lower_limit)), h('td', { class: 'num' }, limit(m.upper_limit)),
      h('td', {}, outcomeBadge(m.verdict), m.note ? h('div', { class: 'small muted' }, m.note) : null),
      h('td', { class: 'num' }, typeof m.probability_of_conformance === 'number' ? m.probability_of_conformance.toFixed(3) : '–'))))));
}

// Whether the daemon issues certificates: asks for the JSON certificate of an acceptance that
// exists (the API has no HEAD); a 404 for it means the route is absent: no station key.
let certificates = null;  // Promise<boolean>, once per page load
export function certificatesServed(anyId) {
  if (labMode()) return Promise.resolve(false);  // the lab serves none (docs/lab.md)
  if (certificates) return certificates;
  certificates = (async () => {
    try {
      await api(`/api/v1/acceptances/${anyId}/certificate.json`);
      return true;
    } catch (e) {
      if (e instanceof ApiError && e.status === 404) return false;
      if (e instanceof ApiError && e.status === 409) return true;  // this one cannot be certified; others may
      certificates = null;  // unknown (network, 401): ask again next time
      return false;
    }
  })();
  return certificates;
}

// The links to an acceptance's certificate (PDF, HTML, JSON), fetched with the token.
export function certificateLinks(id, authorisedBy) {
  if (!authorisedBy) return h('span', { class: 'muted small', title: 'a certificate needs who authorised the acceptance' }, 'no certificate: not authorised');
  return h('span', { class: 'certs' }, [['pdf', 'PDF'], ['html', 'HTML'], ['json', 'JSON']].map(([f, label]) => {
    const path = `/api/v1/acceptances/${id}/certificate.${f}`;
    return h('a', { class: 'button small', href: path, target: '_blank', rel: 'noopener', dataset: { cert: f }, onclick: (e) => {
      e.preventDefault();
      openDocument(path, f === 'json' ? `acceptance-${id}-certificate.json` : null).catch((err) => alert(err.describe ? err.describe() : String(err)));
    } }, label);
  }));
}
