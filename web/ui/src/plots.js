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
    const width = print ? (box.closest('.grid2') ? 340 : 700) : widthOf(box);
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
