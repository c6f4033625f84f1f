// Rig or lab. A rig's daemon serves this page with its controls; `fogrig lab serve` serves it
// read-only over the runs every rig pushed (docs/operator-page.md "Lab mode"). The server says
// which in GET /api/v1/health ("mode": "lab"; a rig's health has no mode); main.js sets it once,
// before the first view. In lab mode a run or an acceptance is named by its rig and its id.

let lab = false;

export function labMode() {
  return lab;
}

export function setLabMode(on) {
  lab = !!on;
  document.body.classList.toggle('lab-mode', lab);
}

const enc = encodeURIComponent;

// A run's API path: the rig's /api/v1/runs/{id}, the lab's /api/v1/rigs/{rig}/runs/{id}.
export function runApi(id, rig) {
  return lab ? `/api/v1/rigs/${enc(rig)}/runs/${id}` : `/api/v1/runs/${id}`;
}

// A run's page: #/runs/{id} on a rig, #/rigs/{rig}/runs/{id} in the lab.
export function runHash(id, rig) {
  return lab ? `#/rigs/${enc(rig)}/runs/${id}` : `#/runs/${id}`;
}

// An acceptance's record: the rig's /api/v1/acceptances/{id}, the lab's
// /api/v1/rigs/{rig}/acceptances/{id}.
export function acceptanceApi(id, rig) {
  return lab ? `/api/v1/rigs/${enc(rig)}/acceptances/${id}` : `/api/v1/acceptances/${id}`;
}

export function acceptanceHash(id, rig) {
  return lab ? `#/rigs/${enc(rig)}/acceptances/${id}` : `#/acceptances/${id}`;
}

// The lab lists a unit once per rig that knows it: one entry per serial, its rigs and the sum of
// its runs (the first rig's identity; the unit's page shows each rig's).
export function unitsBySerial(units) {
  if (!lab) return units;
  const by = new Map();
  for (const u of units) {
    const seen = by.get(u.serial);
    if (!seen) {
      by.set(u.serial, { ...u, rigs: [u.rig] });
    } else {
      seen.rigs.push(u.rig);
      seen.run_count = (seen.run_count || 0) + (u.run_count || 0);
      for (const k of ['part_number', 'unit_type', 'firmware']) if (!seen[k] && u[k]) seen[k] = u[k];
    }
  }
  return [...by.values()];
}
