// Plots with uPlot: time series (rates, temperatures, the live rate) and the Allan deviation
// (log-log, confidence band, fitted model dashed).
import uPlot from 'uplot';

export const COLORS = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b', '#e377c2', '#17becf'];

function widthOf(el) {
  return Math.max(320, Math.floor(el.clientWidth || el.parentElement?.clientWidth || 600));
}

// Keeps a plot as wide as its container (window resizes, print).
function autosize(plot, el, height) {
  const ro = new ResizeObserver(() => plot.setSize({ width: widthOf(el), height }));
  ro.observe(el);
  return () => ro.disconnect();
}

const plots = new Set();

// Printing: the page is laid out at the paper's width (about 700 px of A4 at 96 dpi), which
// the plots (canvases of a set size) do not follow by themselves; fit them before printing
// and back to their boxes after.
function fitAll(print) {
  for (const p of plots) {
    const box = p.root.parentElement;
    const width = print ? (box.closest('.grid2, .grid3') ? 340 : 700) : widthOf(box);
    p.setSize({ width, height: p.height });
  }
}
window.addEventListener('beforeprint', () => fitAll(true));
window.addEventListener('afterprint', () => fitAll(false));

// Destroys every plot made since the last call (a view change).
export function destroyPlots() {
  for (const p of plots) p.destroy();
  plots.clear();
}

function make(el, opts, data) {
  const plot = new uPlot({ width: widthOf(el), ...opts }, data, el);
  const stop = autosize(plot, el, opts.height);
  const destroy = plot.destroy.bind(plot);
  plot.destroy = () => {
    stop();
    plots.delete(plot);
    destroy();
  };
  plots.add(plot);
  return plot;
}

// Shades the segments [{from_s, to_s, label}] behind a time plot.
function segmentShading(segments) {
  return {
    hooks: {
      drawClear: [
        (u) => {
          const ctx = u.ctx;
          ctx.save();
          segments.forEach((s, i) => {
            const x0 = u.valToPos(s.from_s, 'x', true), x1 = u.valToPos(s.to_s, 'x', true);
            ctx.fillStyle = i % 2 ? 'rgba(31,119,180,0.06)' : 'rgba(31,119,180,0.11)';
            ctx.fillRect(x0, u.bbox.top, Math.max(1, x1 - x0), u.bbox.height);
          });
          ctx.restore();
        },
      ],
    },
  };
}

// A time-series plot: x in seconds, one line per series [{label, values}].
export function timePlot(el, { title, yLabel, x, series, segments = [], height = 260 }) {
  const opts = {
    title,
    height,
    scales: { x: { time: false } },
    axes: [
      { label: 't [s]' },
      { label: yLabel, size: 70 },
    ],
    series: [{ label: 't [s]' }, ...series.map((s, i) => ({ label: s.label, stroke: COLORS[i % COLORS.length], width: 1.25, points: { show: false } }))],
    plugins: segments.length ? [segmentShading(segments)] : [],
  };
  return make(el, opts, [x, ...series.map((s) => s.values)]);
}

// A live time plot kept to the last `keep` points; push(t, values[]) appends one point.
export function livePlot(el, { title, yLabel, labels, keep = 600, height = 240 }) {
  const data = [[], ...labels.map(() => [])];
  const plot = timePlot(el, { title, yLabel, x: data[0], series: labels.map((label, i) => ({ label, values: data[i + 1] })), height });
  let pending = false;
  return {
    plot,
    push(t, values) {
      // The daemon's sample index restarts with each run's stream: start the plot afresh.
      if (data[0].length && t < data[0][data[0].length - 1]) for (const d of data) d.length = 0;
      data[0].push(t);
      values.forEach((v, i) => data[i + 1].push(v));
      if (data[0].length > keep) for (const d of data) d.splice(0, d.length - keep);
      if (!pending) {
        pending = true;
        requestAnimationFrame(() => {
          pending = false;
          if (plots.has(plot)) plot.setData(data);
        });
      }
    },
  };
}

// The Allan-deviation model of the fit (deg/h at tau_s), as web/report.cpp draws it.
export function allanModel(c, tauS) {
  const g = (k) => (c && typeof c[k] === 'number' ? c[k] : 0);
  const t = tauS / 3600;
  const q = g('Q_arcsec') / 3600, n = g('N_deg_rth'), b = g('B_dph'), k = g('K_dph_rth'), r = g('R_dph_h');
  return Math.sqrt((3 * q * q) / (t * t) + (n * n) / t + ((2 * Math.log(2)) / Math.PI) * b * b + (k * k * t) / 3 + (r * r * t * t) / 2);
}

// Allan deviation of one gyro: ADEV, its confidence interval as a band, the fit dashed.
export function allanPlot(el, { title, allan, fit, color = COLORS[0], height = 260 }) {
  const tau = allan.tau_s || [];
  const series = [{ label: 'τ [s]' }, { label: 'ADEV', stroke: color, width: 1.75, points: { show: true, size: 4 } }];
  const data = [tau, allan.adev_dph || []];
  const bands = [];
  if (allan.ci_lo_dph && allan.ci_hi_dph) {
    series.push({ label: 'CI high', stroke: color + '66', width: 0.75, dash: [2, 3], points: { show: false } });
    series.push({ label: 'CI low', stroke: color + '66', width: 0.75, dash: [2, 3], points: { show: false } });
    data.push(allan.ci_hi_dph, allan.ci_lo_dph);
    bands.push({ series: [2, 3], fill: color + '22' });
    el.classList.add('with-ci');  // app.css keeps the band's two edges out of the legend
  }
  if (fit && fit.coefficients) {
    series.push({ label: 'fit', stroke: '#333', width: 1.25, dash: [6, 4], points: { show: false } });
    data.push(tau.map((t) => allanModel(fit.coefficients, t)));
  }
  const opts = {
    title,
    height,
    scales: { x: { time: false, distr: 3 }, y: { distr: 3 } },
    axes: [{ label: 'τ [s]' }, { label: 'σ(τ) [°/h]', size: 70 }],
    series,
    bands,
  };
  return make(el, opts, data);
}

// The y range of a plot that must show every value of `values` (nulls skipped), with a margin.
function rangeOf(values) {
  const v = values.filter((x) => typeof x === 'number' && Number.isFinite(x));
  if (!v.length) return [-1, 1];
  let lo = Math.min(...v), hi = Math.max(...v);
  const pad = hi > lo ? 0.08 * (hi - lo) : Math.abs(hi) * 0.1 || 1;
  return [lo - pad, hi + pad];
}

// Draws a vertical bar lo[i]..hi[i] with caps at each x of series `idx` (the ± U of a point);
// lo and hi are indexed like the plot's data.
function errorBars(idx, lo, hi, color, el) {
  return {
    hooks: {
      draw: [
        (u) => {
          const ctx = u.ctx;
          ctx.save();
          ctx.strokeStyle = color;
          ctx.setLineDash([]);  // the limit series leave theirs set
          ctx.lineWidth = 1.5 * devicePixelRatio;
          const cap = 4 * devicePixelRatio;
          let drawn = 0;
          u.data[0].forEach((x, i) => {
            if (typeof lo[i] !== 'number' || typeof hi[i] !== 'number' || u.data[idx][i] === null) return;
            const px = u.valToPos(x, 'x', true), y0 = u.valToPos(lo[i], 'y', true), y1 = u.valToPos(hi[i], 'y', true);
            ctx.beginPath();
            ctx.moveTo(px, y0);
            ctx.lineTo(px, y1);
            ctx.moveTo(px - cap, y0);
            ctx.lineTo(px + cap, y0);
            ctx.moveTo(px - cap, y1);
            ctx.lineTo(px + cap, y1);
            ctx.stroke();
            drawn++;
          });
          ctx.restore();
          el.dataset.bars = String(drawn);  // what was drawn, for the browser test
        },
      ],
    },
  };
}

const noLine = () => null;
const flat = (n, v) => Array.from({ length: n }, () => (typeof v === 'number' ? v : null));

// A requirement's trend over a unit's acceptances: the estimate of each (x = 1..N, labelled
// with the acceptance id) with its ± U bar, the limits as horizontal lines.
// history: [{acceptance_id, estimate, expanded_uncertainty, lower_limit, upper_limit}].
export function trendPlot(el, { title, unit, history, height = 200 }) {
  const n = history.length;
  const x = history.map((_, i) => i + 1);
  const est = history.map((p) => (typeof p.estimate === 'number' ? p.estimate : null));
  const uOf = (p) => (typeof p.expanded_uncertainty === 'number' ? p.expanded_uncertainty : null);
  const lo = history.map((p, i) => (est[i] === null || uOf(p) === null ? null : est[i] - uOf(p)));
  const hi = history.map((p, i) => (est[i] === null || uOf(p) === null ? null : est[i] + uOf(p)));
  const last = history[n - 1] || {};
  const lower = flat(n, last.lower_limit), upper = flat(n, last.upper_limit);
  const ids = history.map((p) => p.acceptance_id);
  const yr = rangeOf([...est, ...lo, ...hi, last.lower_limit, last.upper_limit]);
  const opts = {
    title,
    height,
    scales: { x: { time: false, range: [0.5, n + 0.5] }, y: { range: () => yr } },
    axes: [
      { label: 'acceptance', values: (u, ticks) => ticks.map((t) => (Number.isInteger(t) && ids[t - 1] !== undefined ? `#${ids[t - 1]}` : '')), incrs: [1] },
      { label: unit, size: 70 },
    ],
    series: [
      { label: 'acceptance', value: (u, v) => (v === null || ids[v - 1] === undefined ? '–' : `#${ids[v - 1]}`) },
      { label: 'estimate', stroke: COLORS[0], paths: noLine, points: { show: true, size: 7, fill: COLORS[0] } },
      { label: 'lower limit', stroke: COLORS[1], width: 1.25, dash: [6, 4], points: { show: false } },
      { label: 'upper limit', stroke: COLORS[1], width: 1.25, dash: [6, 4], points: { show: false } },
    ],
    legend: { show: false },  // small multiples: the title and the section say what is drawn
    plugins: [errorBars(1, [null, ...lo, null], [null, ...hi, null], COLORS[0], el)],
  };
  // The limit lines span the whole plot: extend them to the x range's edges.
  const data = [[0.5, ...x, n + 0.5], [null, ...est, null], [lower[0], ...lower, lower[0]], [upper[0], ...upper, upper[0]]];
  return make(el, opts, data);
}

// An individuals control chart (fleet): the units' values in acceptance order, the centre line
// and the control limits x̄ ± 2.66·MR̄, and the requirement's limits; out-of-control points red.
// points: [{serial, estimate}], chart: {centre, lower, upper, out_of_control}.
export function individualsPlot(el, { title, unit, points, chart, lowerLimit, upperLimit, height = 240 }) {
  const n = points.length;
  const x = points.map((_, i) => i + 1);
  const est = points.map((p) => p.estimate);
  const ooc = new Set((chart && chart.out_of_control) || []);
  const series = [
    { label: 'unit', value: (u, v) => (v === null || !points[v - 1] ? '–' : points[v - 1].serial) },
    { label: 'value', stroke: COLORS[0], width: 1.25, points: { show: true, size: 7, fill: COLORS[0] } },
  ];
  const data = [x, est];
  const add = (label, v, color, dash) => {
    if (typeof v !== 'number') return;
    series.push({ label, stroke: color, width: 1.25, dash, points: { show: false } });
    data.push(flat(n, v));
  };
  if (chart) {
    add('centre', chart.centre, '#333', undefined);
    add('LCL', chart.lower, COLORS[2], [4, 3]);
    add('UCL', chart.upper, COLORS[2], [4, 3]);
  }
  add('lower limit', lowerLimit, COLORS[1], [8, 4]);
  add('upper limit', upperLimit, COLORS[1], [8, 4]);
  const yr = rangeOf(data.slice(1).flat());
  const opts = {
    title,
    height,
    scales: { x: { time: false, range: [0.5, n + 0.5] }, y: { range: () => yr } },
    axes: [
      { label: 'unit (acceptance order)', values: (u, ticks) => ticks.map((t) => (Number.isInteger(t) && points[t - 1] ? points[t - 1].serial : '')), incrs: [1] },
      { label: unit, size: 70 },
    ],
    series,
    plugins: [{
      hooks: {
        draw: [(u) => {
          const ctx = u.ctx;
          ctx.save();
          ctx.fillStyle = COLORS[1];
          for (const i of ooc) {
            if (typeof est[i] !== 'number') continue;
            ctx.beginPath();
            ctx.arc(u.valToPos(x[i], 'x', true), u.valToPos(est[i], 'y', true), 5 * devicePixelRatio, 0, 2 * Math.PI);
            ctx.fill();
          }
          ctx.restore();
        }],
      },
    }],
  };
  return make(el, opts, data);
}

// The moving ranges |xᵢ − xᵢ₋₁| of an individuals chart with their limit 3.267·MR̄.
export function movingRangePlot(el, { title, unit, points, chart, height = 160 }) {
  const mr = (chart && chart.moving_ranges) || [];
  const n = points.length;
  const x = points.map((_, i) => i + 1);
  const data = [x, [null, ...mr], flat(n, chart && chart.mr_bar), flat(n, chart && chart.mr_upper)];
  const yr = rangeOf([0, ...data.slice(1).flat()]);
  const opts = {
    title,
    height,
    scales: { x: { time: false, range: [0.5, n + 0.5] }, y: { range: () => [0, yr[1]] } },
    axes: [
      { label: 'unit (acceptance order)', values: (u, ticks) => ticks.map((t) => (Number.isInteger(t) && points[t - 1] ? points[t - 1].serial : '')), incrs: [1] },
      { label: unit, size: 70 },
    ],
    series: [
      { label: 'unit', value: (u, v) => (v === null || !points[v - 1] ? '–' : points[v - 1].serial) },
      { label: 'moving range', stroke: COLORS[3], width: 1.25, points: { show: true, size: 6, fill: COLORS[3] } },
      { label: 'MR̄', stroke: '#333', width: 1.25, points: { show: false } },
      { label: 'UCL', stroke: COLORS[2], width: 1.25, dash: [4, 3], points: { show: false } },
    ],
  };
  return make(el, opts, data);
}

// The bins of a histogram of `values`: ⌈√n⌉ bins (3 to 20) of equal width over the values
// (pure, for the fleet's histogram). Returns {centres, counts, width}.
export function histogramBins(values) {
  const v = values.filter((x) => typeof x === 'number' && Number.isFinite(x));
  const nb = Math.min(20, Math.max(3, Math.ceil(Math.sqrt(v.length))));
  let lo = v.length ? Math.min(...v) : -1, hi = v.length ? Math.max(...v) : 1;
  if (!(hi > lo)) {
    const d = Math.abs(lo) * 0.05 || 1;
    lo -= d;
    hi += d;
  }
  const width = (hi - lo) / nb;
  const centres = Array.from({ length: nb }, (_, i) => lo + (i + 0.5) * width);
  const counts = new Array(nb).fill(0);
  for (const x of v) counts[Math.min(nb - 1, Math.floor((x - lo) / width))]++;
  return { centres, counts, width };
}

// A histogram of the units' values (fleet), with the requirement's limits as red dashed
// vertical lines and the mean as a dark one; the x range takes in the limits.
// points: [{serial, estimate}].
export function histogramPlot(el, { title, unit, points, mean, lowerLimit, upperLimit, height = 240 }) {
  const { centres, counts, width } = histogramBins(points.map((p) => p.estimate));
  const edges = [centres[0] - width / 2, centres[centres.length - 1] + width / 2];
  const xr = rangeOf([...edges, lowerLimit, upperLimit]);
  el.dataset.bins = String(centres.length);
  el.dataset.count = String(counts.reduce((a, b) => a + b, 0));
  const vline = (ctx, u, v, color, dash) => {
    if (typeof v !== 'number') return;
    const px = u.valToPos(v, 'x', true);
    ctx.strokeStyle = color;
    ctx.setLineDash(dash.map((d) => d * devicePixelRatio));
    ctx.beginPath();
    ctx.moveTo(px, u.bbox.top);
    ctx.lineTo(px, u.bbox.top + u.bbox.height);
    ctx.stroke();
  };
  const opts = {
    title,
    height,
    scales: { x: { time: false, range: () => xr }, y: { range: () => [0, Math.max(...counts) + 1] } },
    axes: [{ label: unit }, { label: 'units', size: 50, incrs: [1, 2, 5, 10, 20, 50] }],
    series: [
      { label: unit, value: (u, v) => (v === null ? '–' : `${v.toPrecision(4)} ± ${(width / 2).toPrecision(2)}`) },
      { label: 'units', stroke: COLORS[0], fill: `${COLORS[0]}66`, paths: uPlot.paths.bars({ size: [0.92, Infinity], align: 0 }), points: { show: false } },
    ],
    legend: { show: false },
    plugins: [{
      hooks: {
        draw: [(u) => {
          const ctx = u.ctx;
          ctx.save();
          ctx.lineWidth = 1.5 * devicePixelRatio;
          vline(ctx, u, lowerLimit, COLORS[1], [8, 4]);
          vline(ctx, u, upperLimit, COLORS[1], [8, 4]);
          vline(ctx, u, mean, '#333', []);
          ctx.restore();
        }],
      },
    }],
  };
  return make(el, opts, [centres, counts]);
}
