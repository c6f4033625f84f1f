// A run: conditions, segments, events, plots (rates, temperatures, Allan deviation with CIs and
// fits), results and the report links. An active run also shows its live panel. In lab mode
// the run of a rig (/api/v1/rigs/{rig}/runs/{id}), as far as the rig has pushed it: no live panel.
import { api, openDocument } from './api.js';
import { clear, duration, h, kv, num, statusBadge, time } from './dom.js';
import { livePanel } from './live_view.js';
import { labMode, runApi } from './mode.js';
import { allanPlot, COLORS, timePlot } from './plots.js';

const MAX_POINTS = 800;
const ACTIVE = new Set(['planned', 'running', 'paused']);

function section(title, ...content) {
  return h('section', { class: 'card' }, h('h2', {}, title), ...content);
}

function header(run, base) {
  const name = run.rig ? `${run.rig}-run-${run.id}` : `run-${run.id}`;
  const docs = [
    ['report.html', 'Report (HTML)', null],
    ['report.json', 'report.json', `${name}.json`],
    ['report.csv', 'results.csv', `${name}.csv`],
  ];
  return h('div', { class: 'run-head' },
    h('h1', {}, `Run ${run.id} · `, run.rig ? [h('span', { class: 'rig', id: 'run-rig' }, `rig ${run.rig}`), ' · '] : null, `${run.procedure} `,
      statusBadge(run.status), run.simulated ? h('span', { class: 'tag' }, 'virtual rig') : null),
    h('dl', { class: 'facts' },
      h('dt', {}, 'created'), h('dd', {}, time(run.created_at)),
      h('dt', {}, 'started'), h('dd', {}, time(run.started_at)),
      h('dt', {}, 'ended'), h('dd', {}, time(run.ended_at)),
      h('dt', {}, 'rig time'), h('dd', {}, duration(run.progress && run.progress.rig_elapsed_s)),
      h('dt', {}, 'operator'), h('dd', {}, run.operator_name || '–'),
      run.reason ? [h('dt', {}, 'reason'), h('dd', {}, run.reason)] : null),
    h('p', { class: 'docs no-print' }, docs.map(([file, label, download]) => {
      const path = `${base}/${file}`;
      return h('a', { class: 'button', href: path, target: '_blank', rel: 'noopener', onclick: (e) => {
        e.preventDefault();
        openDocument(path, download).catch((err) => alert(err.describe ? err.describe() : String(err)));
      } }, label);
    })));
}

function conditions(run) {
  const rows = [];
  for (const [k, v] of Object.entries(run.params || {})) rows.push(h('tr', {}, h('th', {}, k), h('td', {}, typeof v === 'object' ? JSON.stringify(v) : String(v))));
  const plan = run.plan || {};
  if (plan.rate_hz) rows.push(h('tr', {}, h('th', {}, 'sample rate'), h('td', {}, `${plan.rate_hz} Hz`)));
  if (plan.steps) rows.push(h('tr', {}, h('th', {}, 'plan'), h('td', {}, `${plan.steps.length} steps, pipelines ${(plan.pipelines || []).join(', ') || '–'}`)));
  const rig = run.rig_config || {};
  if (rig.imu) rows.push(h('tr', {}, h('th', {}, 'IMU'), h('td', {}, `${rig.imu.device || ''} ${rig.imu.rate_hz ? rig.imu.rate_hz + ' Hz' : ''}`)));
  if (typeof rig.ambient_c === 'number') rows.push(h('tr', {}, h('th', {}, 'ambient'), h('td', {}, `${rig.ambient_c} °C`)));
  return section('Conditions', h('table', { class: 'kv' }, h('tbody', {}, rows)));
}

function segmentsTable(segments, rate) {
  if (!segments.length) return section('Segments', h('p', { class: 'muted' }, 'no segments'));
  return section(`Segments (${segments.length})`, h('div', { class: 'scroll' }, h('table', { id: 'segments' },
    h('thead', {}, h('tr', {}, ['label', 'kind', 'samples', 'length', 'conditions'].map((c) => h('th', {}, c)))),
    h('tbody', {}, segments.map((s) => {
      const n = s.last_sample === null ? null : s.last_sample - s.first_sample + 1;
      return h('tr', {},
        h('td', {}, s.label), h('td', {}, s.kind),
        h('td', { class: 'num' }, `${s.first_sample} … ${s.last_sample === null ? 'open' : s.last_sample}`),
        h('td', { class: 'num' }, n === null || !rate ? '–' : duration(n / rate)),
        h('td', { class: 'small' }, kv(s.conditions)));
    })))));
}

function eventsTable(events) {
  return section(`Events (${events.length})`, h('div', { class: 'scroll events' }, h('table', { id: 'events' },
    h('thead', {}, h('tr', {}, ['time', 'sample', 'level', 'source', 'message'].map((c) => h('th', {}, c)))),
    h('tbody', {}, events.map((e) => h('tr', { class: `level-${e.level}` },
      h('td', { class: 'nowrap' }, time(e.time)), h('td', { class: 'num' }, e.sample === null ? '' : String(e.sample)),
      h('td', {}, e.level), h('td', {}, e.source), h('td', {}, e.message)))))));
}

function errorCell(p) {
  if (typeof p.truth !== 'number' || typeof p.estimate !== 'number') return '–';
  const err = typeof p.error === 'number' ? p.error : p.estimate - p.truth;
  if (p.truth === 0) return num(err, 3);
  return `${num(err, 3)} (${(100 * err / Math.abs(p.truth)).toFixed(1)} %)`;  // the sign of the error
}

function resultsSection(results) {
  if (!results.length) return section('Results', h('p', { class: 'muted' }, 'no pipeline results yet'));
  return section('Results', results.map((r) => {
    const res = r.result || {};
    const params = res.parameters || [];
    const simulated = params.some((p) => typeof p.truth === 'number');
    return h('div', { class: 'result', dataset: { pipeline: r.pipeline } },
      h('h3', {}, `${r.pipeline} `, h('span', { class: 'muted small' }, `v${r.version} · ${time(r.created_at)}`)),
      res.error ? h('p', { class: 'error' }, `error: ${typeof res.error === 'string' ? res.error : JSON.stringify(res.error)}`) : null,
      res.verdict ? h('p', { class: 'verdict' }, res.verdict) : null,
      params.length ? h('div', { class: 'wide' }, h('table', { class: 'results' },
        h('thead', {}, h('tr', {}, h('th', {}, 'parameter'), h('th', { class: 'num' }, 'estimate ± SE'), h('th', {}, 'unit'),
          simulated ? [h('th', { class: 'num' }, 'truth'), h('th', { class: 'num' }, 'error')] : null)),
        h('tbody', {}, params.map((p) => h('tr', {},
          h('td', {}, p.name),
          h('td', { class: 'num' }, num(p.estimate, 5), typeof p.std_error === 'number' ? ` ± ${num(p.std_error, 2)}` : ''),
          h('td', {}, p.unit || ''),
          simulated ? [h('td', { class: 'num' }, num(p.truth, 5)), h('td', { class: 'num' }, errorCell(p))] : null))))) : null,
      (res.tests || []).length ? h('table', { class: 'tests' },
        h('thead', {}, h('tr', {}, ['test', 'statistic', 'critical 5 %', 'critical 1 %', 'verdict'].map((c) => h('th', {}, c)))),
        h('tbody', {}, res.tests.map((t) => h('tr', {},
          h('td', {}, t.name), h('td', { class: 'num' }, num(t.statistic)), h('td', { class: 'num' }, num(t.critical_5)),
          h('td', { class: 'num' }, num(t.critical_1)),
          h('td', {}, t.significant_1 ? 'significant at 1 %' : t.significant_5 ? 'significant at 5 %' : 'not significant'))))) : null);
  }));
}

// x (s) and the mean of each bucket of one channel.
async function channel(base, stream, name) {
  const d = await api(`${base}/samples?stream=${stream}&channel=${encodeURIComponent(name)}&max_points=${MAX_POINTS}`);
  const x = d.from.map((f, i) => (f + d.to[i]) / 2 / d.rate_hz);
  return { x, mean: d.mean, min: d.min, max: d.max, unit: d.unit };
}

async function streamPlots(el, base, streams, segments) {
  for (const s of streams) {
    if (s.samples === 0) continue;
    const layout = s.layout || {};
    const names = layout.channel_names || [];
    const rateNames = names.slice(0, layout.rate_channels || names.length);
    const tempNames = Array.from({ length: layout.temp_channels || 0 }, (_, i) => `t${i + 1}`);
    const rate = layout.rate_hz || 1;
    const segs = segments.filter((g) => g.stream === s.stream && g.last_sample !== null)
      .map((g) => ({ from_s: g.first_sample / rate, to_s: g.last_sample / rate, label: g.label }));
    for (const [group, title] of [[rateNames, 'Angular rate'], [tempNames, 'Temperatures']]) {
      if (!group.length) continue;
      const chans = await Promise.all(group.map((n) => channel(base, s.stream, n)));
      // One plot per unit: an lv6 unit's channels 4..6 are accelerations (m/s^2).
      const units = [...new Set(chans.map((c) => c.unit))];
      for (const unit of units) {
        const idx = group.map((_, i) => i).filter((i) => chans[i].unit === unit);
        const first = chans[idx[0]];
        const name = unit === 'm/s^2' ? 'Acceleration' : title;
        const box = h('div', { class: 'plot', dataset: { plot: name.split(' ')[0].toLowerCase() } });
        el.append(box);
        // Every channel of a stream has the same buckets; take the x of the first.
        timePlot(box, {
          title: `${name} (bucket means) · stream ${s.stream} (${layout.unit_type || ''}), shaded: segments`,
          yLabel: unit,
          x: first.x,
          series: idx.map((i) => ({ label: group[i], values: chans[i].x.length === first.x.length ? chans[i].mean : first.x.map(() => null) })),
          segments: segs,
        });
      }
    }
  }
}

function allanPlots(el, results) {
  for (const r of results) {
    const res = r.result || {};
    const gyros = (res.diagnostics && res.diagnostics.gyros) || res.gyros;
    if (!gyros || typeof gyros !== 'object') continue;
    const entries = Object.entries(gyros).filter(([, g]) => g && g.allan && (g.allan.tau_s || []).length);
    if (!entries.length) continue;
    const grid = h('div', { class: 'grid2' });
    el.append(h('h3', {}, `Allan deviation (${r.pipeline}): confidence band, fitted model dashed`), grid);
    entries.forEach(([name, g], i) => {
      const box = h('div', { class: 'plot', dataset: { plot: 'allan' } });
      grid.append(box);
      allanPlot(box, { title: name, allan: g.allan, fit: g.fit, color: COLORS[i % COLORS.length], height: 240 });
    });
  }
}

// rig: the run's rig in lab mode (else unused).
export function runView(root, id, { go, showError }, rig = null) {
  let stopLive = null;
  let cancelled = false;
  const base = runApi(id, rig);
  const lab = labMode();
  clear(root, h('p', { class: 'muted' }, `loading run ${id}${lab ? ` of rig ${rig}` : ''}…`));
  (async () => {
    try {
      const [run, seg, ev, res, str] = await Promise.all([
        api(base), api(`${base}/segments`), api(`${base}/events?limit=10000`),
        api(`${base}/results`), api(`${base}/streams`)]);
      if (cancelled) return;
      const rate = (run.plan && run.plan.rate_hz) || (str.streams[0] && str.streams[0].layout.rate_hz);
      const plots = h('section', { class: 'card', id: 'plots' }, h('h2', {}, 'Plots'));
      const live = h('div', { id: 'run-live' });
      if (lab && ACTIVE.has(run.status)) {
        live.append(h('p', { class: 'muted', id: 'run-lab-note' },
          `${run.status} on rig ${rig}: the lab shows what the rig has pushed so far (reload for more); its live view and controls are on the rig's own page`));
      }
      clear(root, header(run, base), live, h('div', { class: 'cols' }, conditions(run), segmentsTable(seg.segments, rate)),
        plots, resultsSection(res.results), eventsTable(ev.events));
      if (!lab && ACTIVE.has(run.status)) {
        // The run ended or a result was stored: show the final page once things settle (the
        // pipelines run after the final state).
        let timer = null;
        const settle = () => {
          clearTimeout(timer);
          timer = setTimeout(() => go(location.hash), 1200);
        };
        const stop = livePanel(live, { runId: run.id, showError, onFinal: settle, onResult: settle });
        // And a slow poll of the run's state, should the live stream miss the final event (e.g.
        // the run ended while the stream was connecting).
        const poll = setInterval(async () => {
          try {
            const now = await api(base);
            if (!ACTIVE.has(now.status)) settle();
          } catch (e) {
            // the next poll or the live stream tells
          }
        }, 3000);
        stopLive = () => {
          clearTimeout(timer);
          clearInterval(poll);
          stop();
        };
      }
      await streamPlots(plots, base, str.streams, seg.segments);
      allanPlots(plots, res.results);
      if (!plots.querySelector('.plot')) plots.append(h('p', { class: 'muted' }, 'no samples stored'));
      showError(null);
    } catch (e) {
      if (!cancelled) {
        showError(e);
        clear(root, h('h1', {}, lab ? `Run ${id} of rig ${rig}` : `Run ${id}`), h('p', { class: 'error' }, e.describe ? e.describe() : String(e)));
      }
    }
  })();
  return () => {
    cancelled = true;
    if (stopLive) stopLive();
  };
}
