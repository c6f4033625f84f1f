// Start a procedure: the catalogue of GET /api/v1/procedures, a form from each parameter
// schema, POST /api/v1/runs. A 400 marks the field the daemon named. A unit that gives no
// identity needs its serial in the request: the daemon's 400 names `unit_serial` (the run's
// unit) or `unit_serials.<name>` (another unit on the fixture), and the form then asks for it
// beside the message (docs/operator-page.md).
import { api } from './api.js';
import { clear, h } from './dom.js';

const OPERATOR_KEY = 'fogrig.operator';

function input(p) {
  const id = `param-${p.name}`;
  if (p.type === 'boolean') return h('input', { id, name: p.name, type: 'checkbox', checked: !!p.default });
  const attrs = { id, name: p.name, value: p.default ?? '' };
  if (p.type === 'number' || p.type === 'integer') {
    Object.assign(attrs, { type: 'number', step: p.type === 'integer' ? 1 : 'any', min: p.min, max: p.max, class: 'num' });
  } else {
    attrs.type = 'text';
  }
  return h('input', attrs);
}

function value(p, el) {
  if (p.type === 'boolean') return el.checked;
  const raw = el.value.trim();
  if (raw === '') return undefined;
  if (p.type === 'number' || p.type === 'integer') {
    const v = Number(raw);
    return Number.isFinite(v) ? v : raw;  // the daemon names a non-number
  }
  return raw;
}

export function startView(root, { go, showError, params }) {
  const select = h('select', { id: 'procedure', name: 'procedure' });
  const fields = h('div', { class: 'params' });
  const description = h('p', { class: 'muted' });
  const operator = h('input', { id: 'operator', name: 'operator', type: 'text', placeholder: 'your name (optional)', value: sessionStorage.getItem(OPERATOR_KEY) || '' });
  const message = h('p', { class: 'error', id: 'start-error', hidden: true });
  const serial = h('input', { id: 'unit-serial', name: 'unit_serial', type: 'text', placeholder: 'as on its label; only if the unit gives no identity' });
  const serials = h('tbody', { id: 'unit-serials' });  // one row per other unit the daemon asked for
  const serialOf = new Map();  // unit name -> its input
  function askSerialOf(name) {
    if (!serialOf.has(name)) {
      const el = h('input', { id: `unit-serial-${name}`, name: `unit_serials.${name}`, type: 'text', placeholder: `serial of unit ${name}` });
      serialOf.set(name, el);
      serials.append(h('tr', { dataset: { unit: name } }, h('th', {}, h('label', { for: el.id }, `Serial of unit ${name}`)), h('td', {}, el)));
    }
    return serialOf.get(name);
  }
  const submit = h('button', { type: 'submit', class: 'primary', id: 'start-submit' }, 'Start');
  let catalogue = [];
  let inputs = new Map();

  function show(name) {
    const proc = catalogue.find((p) => p.name === name);
    inputs = new Map();
    if (!proc) return clear(fields);
    description.textContent = proc.description || '';
    clear(fields, h('table', { class: 'kv form' }, h('tbody', {}, proc.params.map((p) => {
      const el = input(p);
      inputs.set(p.name, { p, el });
      const range = p.min !== undefined || p.max !== undefined ? ` (${p.min ?? ''}…${p.max ?? ''})` : '';
      return h('tr', { dataset: { param: p.name } },
        h('th', {}, h('label', { for: el.id }, p.name)),
        h('td', {}, el, ' ', h('span', { class: 'muted' }, p.unit || '')),
        h('td', { class: 'muted small' }, `${p.description || ''}${range}; default ${JSON.stringify(p.default)}`));
    }))));
  }

  function markField(field) {
    for (const { el } of inputs.values()) el.classList.remove('invalid');
    for (const el of [select, serial, ...serialOf.values()]) el.classList.remove('invalid');
    if (!field) return;
    const name = field.replace(/^params\./, '');
    const hit = inputs.get(name);
    const other = field.match(/^unit_serials\.(.+)$/);
    const el = hit ? hit.el : field === 'unit_serial' ? serial : other ? askSerialOf(other[1]) : field === 'procedure' ? select : null;
    if (!el) return;
    el.classList.add('invalid');
    if (el !== select) el.focus();
  }

  const form = h('form', { id: 'start-form', novalidate: true, onsubmit: async (e) => {
    e.preventDefault();
    const proc = catalogue.find((p) => p.name === select.value);
    if (!proc) return;
    const body = { procedure: proc.name, params: {} };
    for (const [name, { p, el }] of inputs) {
      const v = value(p, el);
      if (v !== undefined) body.params[name] = v;
    }
    if (operator.value.trim()) body.operator = operator.value.trim();
    if (serial.value.trim()) body.unit_serial = serial.value.trim();
    for (const [name, el] of serialOf) {
      if (!el.value.trim()) continue;
      body.unit_serials = body.unit_serials || {};
      body.unit_serials[name] = el.value.trim();
    }
    sessionStorage.setItem(OPERATOR_KEY, operator.value.trim());
    submit.disabled = true;
    try {
      const r = await api('/api/v1/runs', { method: 'POST', body });
      message.hidden = true;
      markField(null);
      go(`#/runs/${r.id}`);
    } catch (err) {
      message.hidden = false;
      message.textContent = err.describe ? err.describe() : String(err);
      markField(err.field);
    } finally {
      submit.disabled = false;
    }
  } },
  h('p', {}, h('label', {}, 'Procedure ', select)), description, fields,
  h('p', {}, h('label', {}, 'Operator ', operator)),
  h('p', {}, h('label', {}, 'Unit serial ', serial)),
  h('table', { class: 'kv form' }, serials),
  h('p', {}, submit, h('span', { class: 'muted small' }, ' needs the operator token (POST /api/v1/runs)')), message);

  clear(root, h('h1', {}, 'Start a procedure'), h('section', { class: 'card' }, form));
  select.addEventListener('change', () => show(select.value));
  api('/api/v1/procedures').then((d) => {
    catalogue = d.procedures;
    clear(select, catalogue.map((p) => h('option', { value: p.name }, `${p.name} — ${p.title}`)));
    const wanted = params.get('procedure');
    if (wanted && catalogue.some((p) => p.name === wanted)) select.value = wanted;
    show(select.value);
    showError(null);
  }).catch((e) => {
    showError(e);
    clear(fields, h('p', { class: 'error' }, e.describe ? e.describe() : String(e)));
  });
  return () => {};
}
