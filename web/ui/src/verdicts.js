// Shared by the acceptance views: outcome and verdict badges, the verdict table of an acceptance
// record (docs/acceptance.md "The record"), and the certificate links: those that issue a new
// certificate — shown only when the daemon issues them (a station key) and the acceptance names
// who authorised it (else the daemon answers 409) — and those of the certificates issued.
import { api, ApiError, openDocument } from './api.js';
import { h, num } from './dom.js';
import { acceptanceApi, labMode } from './mode.js';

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

// The certificates issued of an acceptance and whether this server issues new ones (a daemon
// with a station key; never the lab): GET …/acceptances/{id}/certificates, which issues nothing.
// Resolves with {certificates, issuing}, or null when it cannot tell (network, 401).
export async function certificateListing(id, rig = null) {
  try {
    return await api(`${acceptanceApi(id, rig)}/certificates`);
  } catch (e) {
    if (e instanceof ApiError && e.status === 404) return { certificates: [], issuing: false };
    return null;
  }
}

// Whether the daemon issues certificates, asked once per page load of an acceptance that
// exists (any will do: issuing is the server's, not the acceptance's).
let issuing = null;  // Promise<boolean>
export function certificatesIssued(anyId) {
  if (labMode()) return Promise.resolve(false);  // the lab never signs (docs/lab.md)
  if (issuing) return issuing;
  issuing = certificateListing(anyId).then((l) => {
    if (!l) issuing = null;  // unknown: ask again next time
    return Boolean(l && l.issuing);
  });
  return issuing;
}

// The links to one issued certificate (PDF, HTML, JSON) as it was handed out, fetched with the
// token: the rig's GET /api/v1/certificates/{cid}.*, the lab's /api/v1/rigs/{rig}/certificates/….
export function issuedCertificateLinks(certificateId, rig = null) {
  const base = labMode() ? `/api/v1/rigs/${encodeURIComponent(rig)}/certificates/` : '/api/v1/certificates/';
  return h('span', { class: 'certs' }, [['pdf', 'PDF'], ['html', 'HTML'], ['json', 'JSON']].map(([f, label]) => {
    const path = `${base}${encodeURIComponent(certificateId)}.${f}`;
    return h('a', { class: 'button small', href: path, target: '_blank', rel: 'noopener', dataset: { issued: f }, onclick: (e) => {
      e.preventDefault();
      openDocument(path, f === 'json' ? `${certificateId}.json` : null).catch((err) => alert(err.describe ? err.describe() : String(err)));
    } }, label);
  }));
}

// The links to an acceptance's certificate (PDF, HTML, JSON), fetched with the token.
// Each one issues (and records) a new certificate; onIssued, when given, is called after.
export function certificateLinks(id, authorisedBy, onIssued = null) {
  if (!authorisedBy) return h('span', { class: 'muted small', title: 'a certificate needs who authorised the acceptance' }, 'no certificate: not authorised');
  return h('span', { class: 'certs' }, [['pdf', 'PDF'], ['html', 'HTML'], ['json', 'JSON']].map(([f, label]) => {
    const path = `/api/v1/acceptances/${id}/certificate.${f}`;
    return h('a', { class: 'button small', href: path, target: '_blank', rel: 'noopener', dataset: { cert: f }, onclick: (e) => {
      e.preventDefault();
      openDocument(path, f === 'json' ? `acceptance-${id}-certificate.json` : null)
        .then(() => { if (onIssued) setTimeout(onIssued, 500); })  // without a token the tab fetches it: give it a moment
        .catch((err) => alert(err.describe ? err.describe() : String(err)));
    } }, label);
  }));
}
