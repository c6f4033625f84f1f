// The lab's rig filter (runs, acceptances, fleet): a select of every rig the lab store knows
// (GET /api/v1/rigs), "every rig" first and `selected` chosen. The given rig is an option from
// the start, so the filter reads right before the list arrives (and when it cannot).
import { api } from './api.js';
import { clear, h } from './dom.js';

export function rigFilter(selected) {
  const sel = h('select', { name: 'rig', id: 'filter-rig' }, h('option', { value: '' }, 'every rig'),
    selected ? h('option', { value: selected, selected: true }, selected) : null);
  api('/api/v1/rigs').then((d) => {
    clear(sel, h('option', { value: '' }, 'every rig'),
      d.rigs.map((g) => h('option', { value: g.rig, selected: g.rig === selected }, `${g.rig} (${g.runs} runs)`)));
  }).catch(() => {});  // the view below says why
  return sel;
}
