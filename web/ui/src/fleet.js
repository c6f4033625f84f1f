// The fleet of a part number (GET /api/v1/fleet): per requirement target the count, mean,
// standard deviation, the deviation net of the measurement uncertainty and Cpk, each with its
// standard error, a histogram of the units' values with the sheet's limits, and the individuals
// chart (I-MR) with its control limits and the sheet's.
import { api } from './api.js';
import { clear, h, num } from './dom.js';
import { labMode, unitsBySerial } from './mode.js';
import { rigFilter } from './rig_filter.js';
import { histogramPlot, individualsPlot, movingRangePlot } from './plots.js';

const MAX_CHARTS = 12;  // beyond, pick a requirement or parameter to see its charts

function est(e, digits = 4) {
  if (!e) return '–';
  return `${num(e.value, digits)} ± ${num(e.std_error, 2)}`;
}

function limits(t) {
  const lo = typeof t.lower_limit === 'number' ? num(t.lower_limit) : '−∞';
  const hi = typeof t.upper_limit === 'number' ? num(t.upper_limit) : '+∞';
  return `${lo} … ${hi}`;
}

export function fleetView(root, params, { go, showError }) {
  const part = params.get('part') || '';
  const requirement = params.get('requirement') || '';
  const parameter = params.get('parameter') || '';
  const lab = labMode();
  const rig = lab ? params.get('rig') || '' : '';  // the lab: one rig's acceptances only
  const rigSel = lab ? rigFilter(rig) : null;
  const partSel = h('select', { id: 'fleet-part', name: 'part' }, h('option', { value: '' }, 'pick a part number'));
  const reqSel = h('select', { id: 'fleet-requirement', name: 'requirement' }, h('option', { value: '' }, 'every requirement'));
  const parSel = h('select', { id: 'fleet-parameter', name: 'parameter' }, h('option', { value: '' }, 'every parameter'));
  const submit = (changes) => {
    const p = new URLSearchParams();
    const v = { part: partSel.value, requirement: reqSel.value, parameter: parSel.value, rig: rigSel ? rigSel.value : '', ...changes };
    for (const [k, x] of Object.entries(v)) if (x) p.set(k, x);
    go(`#/fleet${p.toString() ? `?${p}` : ''}`);
  };
  partSel.addEventListener('change', () => submit({ requirement: '', parameter: '' }));
  reqSel.addEventListener('change', () => submit({ parameter: '' }));
  parSel.addEventListener('change', () => submit({}));
  if (rigSel) rigSel.addEventListener('change', () => submit({ part: '', requirement: '', parameter: '' }));
  const summary = h('p', { class: 'muted', id: 'fleet-summary' });
  const table = h('div', { id: 'fleet-stats' });
  const charts = h('section', { class: 'card', id: 'fleet-charts', hidden: true });
  clear(root, h('h1', {}, 'Fleet'),
    h('form', { class: 'filters', onsubmit: (e) => { e.preventDefault(); submit({}); } },
      lab ? h('label', {}, 'Rig ', rigSel) : null, h('label', {}, 'Part ', partSel), h('label', {}, 'Requirement ', reqSel), h('label', {}, 'Parameter ', parSel)),
    summary, table, charts);

  let cancelled = false;
  (async () => {
    try {
      const units = unitsBySerial((await api(`/api/v1/units${rig ? `?rig=${encodeURIComponent(rig)}` : ''}`)).units);  // the lab's: once per serial
      if (cancelled) return;
      const parts = [...new Set(units.map((u) => u.part_number).filter(Boolean))].sort();
      for (const p of parts) partSel.append(h('option', { value: p, selected: p === part }, `${p} (${units.filter((u) => u.part_number === p).length} units)`));
      if (!part) {
        if (parts.length === 1) return submit({ part: parts[0] });
        summary.textContent = parts.length ? 'pick a part number: its units\' newest acceptances give the figures' : 'no unit has reported a part number yet';
        return showError(null);
      }
      // The targets of the part, for the selects (the whole part), then the chosen ones.
      const base = new URLSearchParams({ part });
      if (rig) base.set('rig', rig);
      const all = await api(`/api/v1/fleet?${base}`);
      if (cancelled) return;
      const reqs = [...new Set(all.targets.map((t) => t.requirement))];
      for (const r of reqs) reqSel.append(h('option', { value: r, selected: r === requirement }, r));
      for (const t of all.targets.filter((x) => !requirement || x.requirement === requirement))
        parSel.append(h('option', { value: t.parameter, selected: t.parameter === parameter }, t.parameter));
      const q = new URLSearchParams(base);
      if (requirement) q.set('requirement', requirement);
      if (parameter) q.set('parameter', parameter);
      const d = requirement || parameter ? await api(`/api/v1/fleet?${q}`) : all;
      if (cancelled) return;
      summary.textContent = `${part}${rig ? ` on rig ${rig}` : ''}: ${d.units.length} units (${d.units.join(', ')}), ${d.acceptances} acceptances; each unit counts with its newest acceptance of a requirement. Figures ± their standard errors; spread net = the units' own, the measurement uncertainty taken out.`;
      clear(table, h('div', { class: 'wide card' }, h('table', { class: 'fleet', id: 'fleet-table' },
        h('thead', {}, h('tr', {}, ['requirement', 'parameter', 'unit', 'limits', 'n', 'mean', 'std dev', 'rms u', 'spread net of u', 'Cpk', 'notes'].map((c) => h('th', {}, c)))),
        h('tbody', {}, d.targets.map((t) => h('tr', { dataset: { requirement: t.requirement, parameter: t.parameter } },
          h('td', {}, t.requirement), h('td', {}, t.parameter), h('td', {}, t.unit), h('td', { class: 'num' }, limits(t)),
          h('td', { class: 'num', dataset: { stat: 'n' } }, String(t.count)), h('td', { class: 'num' }, est(t.mean, 5)), h('td', { class: 'num' }, est(t.std_dev)),
          h('td', { class: 'num' }, num(t.rms_std_error)), h('td', { class: 'num', dataset: { stat: 'net' } }, est(t.net_std_dev)),
          h('td', { class: 'num cpk', dataset: { stat: 'cpk' } }, est(t.cpk, 3)), h('td', { class: 'small muted' }, (t.notes || []).join('; '))))))));
      const plotted = d.targets.filter((t) => t.points.length >= 2);
      charts.hidden = false;
      clear(charts, h('h2', {}, 'Histograms (the sheet\'s limits red dashed, the mean dark) and individuals charts (I-MR): centre, control limits x̄ ± 2.66·MR̄ (green), the sheet\'s limits (red dashed); out-of-control points red'));
      if (plotted.length > MAX_CHARTS) {
        charts.append(h('p', { class: 'muted' }, `${plotted.length} targets: pick a requirement or parameter to see their charts`));
      } else if (!plotted.length) {
        charts.append(h('p', { class: 'muted' }, 'a chart needs two units or more'));
      }
      for (const t of plotted.length > MAX_CHARTS ? [] : plotted) {
        const grid = h('div', { class: 'grid3 imr', dataset: { requirement: t.requirement, parameter: t.parameter } });
        charts.append(h('h3', {}, `${t.requirement} · ${t.parameter} [${t.unit}]`), grid);
        const hbox = h('div', { class: 'plot', dataset: { plot: 'histogram' } });
        const xbox = h('div', { class: 'plot', dataset: { plot: 'individuals', points: t.points.length } });
        const mbox = h('div', { class: 'plot', dataset: { plot: 'moving-range' } });
        grid.append(hbox, xbox, mbox);
        histogramPlot(hbox, { title: `${t.parameter}: histogram`, unit: t.unit, points: t.points, mean: t.mean && t.mean.value, lowerLimit: t.lower_limit, upperLimit: t.upper_limit });
        individualsPlot(xbox, { title: `${t.parameter}: individuals`, unit: t.unit, points: t.points, chart: t.chart, lowerLimit: t.lower_limit, upperLimit: t.upper_limit });
        movingRangePlot(mbox, { title: `${t.parameter}: moving range`, unit: t.unit, points: t.points, chart: t.chart });
      }
      showError(null);
    } catch (e) {
      if (cancelled) return;
      showError(e);
      clear(table, h('p', { class: 'error', id: 'fleet-error' }, e.describe ? e.describe() : String(e)));
    }
  })();
  return () => { cancelled = true; };
}
