// The live view of the running procedure: progress, step, ETA, a live rate plot, the open
// prompt with an answer form, and pause/resume/stop/abort. Fed by GET /api/v1/live.
import { api } from './api.js';
import { clear, duration, h, num, statusBadge } from './dom.js';
import { onState, subscribe } from './live.js';
import { livePlot } from './plots.js';

const FINAL = new Set(['completed', 'stopped', 'aborted', 'halted', 'failed', 'interrupted']);

// Fills `el` with the panel. runId: follow this run only (the run page); null: follow whatever
// run is active (the live page). Returns the function that stops it.
export function livePanel(el, { runId = null, showError, onFinal = null, onResult = null }) {
  let run = null;           // the run record followed (GET /runs/{id})
  let prompt = null;        // the open prompt {run, step, text, choices}
  let progress = null;
  let finalStatus = null;
  const recent = [];
  let seeded = false;       // recent events filled from the API once

  const title = h('h2', {}, 'Live');
  const status = h('span', { id: 'live-status' });
  const bar = h('progress', { id: 'live-progress', max: 1, value: 0 });
  const pct = h('span', { class: 'num', id: 'live-percent' }, '');
  const facts = h('dl', { class: 'facts', id: 'live-facts' });
  const controls = h('div', { class: 'controls no-print' });
  const promptBox = h('div', { class: 'prompt', id: 'prompt', hidden: true });
  const message = h('p', { class: 'error', id: 'live-error', hidden: true });
  const plotBox = h('div', { class: 'plot', dataset: { plot: 'live' } });
  const eventsList = h('ul', { class: 'live-events small', id: 'live-events' });
  clear(el, h('section', { class: 'card live', id: 'live-panel' },
    h('div', { class: 'live-head' }, title, status),
    h('div', { class: 'progress-row' }, bar, pct),
    facts, promptBox, controls, message, plotBox, h('h3', {}, 'Recent events'), eventsList));

  let plot = null;
  let plotUnit;
  const labels = [];

  function showMessage(e) {
    message.hidden = !e;
    message.textContent = e ? (e.describe ? e.describe() : String(e)) : '';
  }

  async function control(action) {
    if (!run) return;
    if (action === 'abort' && !window.confirm(`Abort run ${run.id}? Cleanup and the safe state run; the run ends aborted.`)) return;
    try {
      await api(`/api/v1/runs/${run.id}/${action}`, { method: 'POST', body: {} });
      showMessage(null);
      addRecent(`${action} requested`);
    } catch (e) {
      showMessage(e);
    }
  }

  // The buttons are made once and only enabled/disabled: progress events re-render the panel
  // several times a second, and a button replaced under the pointer would lose the click.
  const buttons = {
    pause: h('button', { id: 'btn-pause', onclick: () => control('pause') }, 'Pause'),
    resume: h('button', { id: 'btn-resume', onclick: () => control('resume') }, 'Resume'),
    stop: h('button', { id: 'btn-stop', onclick: () => control('stop') }, 'Stop'),
    abort: h('button', { id: 'btn-abort', class: 'danger', onclick: () => control('abort') }, 'Abort'),
  };
  controls.append(...Object.values(buttons));

  function renderControls() {
    const st = finalStatus || (progress && progress.state) || (run && run.status);
    const paused = st === 'paused' || (run && run.status === 'paused');
    controls.hidden = !run || !!finalStatus;
    buttons.pause.disabled = paused;
    buttons.resume.disabled = !paused;
  }

  function renderPrompt() {
    promptBox.hidden = !prompt || !!finalStatus;
    if (promptBox.hidden) return;
    const step = run && run.plan ? (run.plan.steps || []).find((s) => s.id === prompt.step) : null;
    const choices = prompt.choices && prompt.choices.length ? prompt.choices : ['done'];
    const select = h('select', { name: 'answer', id: 'prompt-answer' }, choices.map((c) => h('option', { value: c }, c)));
    const form = h('form', { id: 'prompt-form', onsubmit: async (e) => {
      e.preventDefault();
      try {
        await api(`/api/v1/runs/${prompt.run}/prompt`, { method: 'POST', body: { answer: select.value } });
        addRecent(`answered '${select.value}'`);
        prompt = null;
        showMessage(null);
        renderPrompt();
        renderProgress();
      } catch (err) {
        showMessage(err);
      }
    } }, h('label', {}, 'Answer ', select), h('button', { type: 'submit', class: 'primary', id: 'prompt-submit' }, 'Send answer'));
    clear(promptBox,
      h('h3', {}, 'Operator prompt', step && step.title ? `: ${step.title}` : ''),
      h('p', { class: 'prompt-text' }, prompt.text || ''),
      prompt.action ? h('p', { class: 'muted small' }, `action: ${JSON.stringify(prompt.action)}`) : null,
      form);
  }

  function renderProgress() {
    if (!run) {
      title.textContent = 'Live';
      clear(status, h('span', { class: 'muted' }, 'no run is active — ', h('a', { href: '#/start' }, 'start a procedure')));
      bar.value = 0;
      pct.textContent = '';
      clear(facts);
      renderControls();
      return;
    }
    title.replaceChildren(`Live · `, h('a', { href: `#/runs/${run.id}` }, `run ${run.id}`), ` · ${run.procedure}`);
    const p = progress || run.progress || {};
    const st = finalStatus || (p.state === 'paused' || p.state === 'suspended' ? p.state : run.status);
    clear(status, statusBadge(st));
    const frac = typeof p.fraction === 'number' ? p.fraction : 0;
    bar.value = frac;
    pct.textContent = `${(100 * frac).toFixed(1)} %`;
    clear(facts,
      h('dt', {}, 'step'), h('dd', { id: 'live-step' }, p.step ? `${(p.step_index ?? 0) + 1}/${p.steps ?? '?'} ${p.step}: ${p.step_title || ''}`
        : prompt ? `${prompt.step}: waiting for the operator` : '–'),
      h('dt', {}, 'ETA'), h('dd', { id: 'live-eta' }, finalStatus ? 'done' : duration(p.eta_s)),
      h('dt', {}, 'rig time'), h('dd', {}, `${duration(p.rig_elapsed_s)} of ${duration(p.plan_duration_s)}`),
      h('dt', {}, 'speed'), h('dd', {}, typeof p.speed === 'number' && p.speed > 0 ? `${num(p.speed, 3)}× real time` : '–'));
    renderControls();
  }

  function addRecent(text, level = 'info') {
    recent.unshift({ text, level, at: new Date() });
    recent.length = Math.min(recent.length, 12);
    renderRecent();
  }

  function renderRecent() {
    clear(eventsList, recent.map((r) => h('li', { class: `level-${r.level}` }, h('span', { class: 'muted' }, r.at.toLocaleTimeString()), ' ', r.text)));
  }

  // follow() is called from live events, the stream's (re)opening and the first load, and its
  // fetches may complete out of order: only the latest call applies what it read, else an older
  // read (a run still paused) could overwrite a newer one (resumed) and hide the Stop button.
  let followSeq = 0;
  async function follow(id) {
    const seq = ++followSeq;
    try {
      const fetched = await api(`/api/v1/runs/${id}`);
      // A page opened while a prompt waits missed its live event: the run's events tell
      // (an "operator prompt" of a step that has not ended since).
      const ev = await api(`/api/v1/runs/${id}/events?limit=10000`);
      if (seq !== followSeq) return;
      run = fetched;
      finalStatus = FINAL.has(run.status) ? run.status : null;
      progress = run.progress || null;
      if (!seeded) {
        seeded = true;
        for (const e of ev.events.slice(-10)) recent.unshift({ text: `${e.source}: ${e.message}`, level: e.level, at: new Date(e.time) });
        renderRecent();
      }
      if (!finalStatus && !prompt) {
        let open = null;
        for (const e of ev.events) {
          const step = e.data && e.data.step;
          if (!step) continue;
          if (e.source === 'engine' && e.message.startsWith('operator prompt')) {
            open = { run: run.id, step, text: e.message.replace(/^operator prompt: /, ''), choices: e.data.choices, action: e.data.action, recovered: true };
          } else if (open && step === open.step && e.data.outcome) {
            open = null;
          }
        }
        if (open && !prompt) prompt = open;
      }
      showMessage(null);
    } catch (e) {
      if (seq !== followSeq) return;
      showMessage(e);
    }
    renderProgress();
    renderPrompt();
  }

  async function findActive() {
    try {
      for (const st of ['running', 'paused', 'planned']) {
        const d = await api(`/api/v1/runs?status=${st}&limit=1`);
        if (d.runs.length) return follow(d.runs[0].id);
      }
      renderProgress();
    } catch (e) {
      showError(e);
      showMessage(e);
    }
  }

  function onEvent(type, d) {
    if (type === 'samples') {
      const rates = d.rate_dps || {};
      // One unit's gyros: a daemon with several units tags its samples; an lv6 unit's
      // accelerometer channels (a1..a3) are not rates.
      if (d.unit !== undefined) {
        if (plotUnit === undefined) plotUnit = d.unit;
        if (d.unit !== plotUnit) return;
      }
      if (!plot) {
        const gyros = Object.keys(rates).filter((k) => /^g\d+$/.test(k));
        labels.push(...(gyros.length ? gyros : Object.keys(rates)));
        plot = livePlot(plotBox, { title: 'Live angular rate (20-sample means)', yLabel: '°/h', labels });
      }
      plot.push(d.t_s, labels.map((k) => (typeof rates[k] === 'number' ? rates[k] * 3600 : null)));
      return;
    }
    const id = d && (d.run ?? (d.progress && d.progress.run));
    if (runId !== null && id !== runId) return;
    if (type === 'progress') {
      if (!run || run.id !== id) {
        if (!run || finalStatus) { prompt = null; finalStatus = null; follow(id); }
        return;
      }
      progress = d.progress;
      renderProgress();
      if (prompt && prompt.recovered && progress.step && progress.step !== prompt.step) { prompt = null; renderPrompt(); }
    } else if (type === 'prompt') {
      prompt = d;
      addRecent(`prompt: ${d.text}`, 'warning');
      if (!run || run.id !== d.run) follow(d.run);
      else {
        renderPrompt();
        renderProgress();
      }
    } else if (type === 'event') {
      addRecent(`${d.source}: ${d.message}`, d.level);
      // Paused and resumed at a checkpoint: no progress event says so, the run's status does.
      if (run && d.source === 'engine' && /^run (paused|resumed)/.test(d.message || '')) follow(run.id);
    } else if (type === 'state') {
      finalStatus = d.status;
      prompt = null;
      addRecent(`run ${d.run} ${d.status}`, d.status === 'completed' ? 'info' : 'warning');
      renderProgress();
      renderPrompt();
      if (onFinal) onFinal(d);
    } else if (type === 'result') {
      addRecent(`result stored: ${d.pipeline}`);
      if (onResult) onResult(d);
    }
  }

  const unsubscribe = subscribe(onEvent);
  // What happened before the stream was open (a prompt, the end of the run) is read from the
  // API again each time it opens: the first load below may have raced the connection.
  const stopState = onState((st) => {
    if (st !== 'open') return;
    // A panel that follows any run and shows one that has ended looks for the active run again.
    if (runId !== null) follow(runId);
    else if (run && !finalStatus) follow(run.id);
    else findActive();
  });
  if (runId !== null) follow(runId);
  else findActive();
  return () => {
    stopState();
    unsubscribe();
  };
}

export function liveView(root, { showError }) {
  const box = h('div', {});
  clear(root, h('h1', {}, 'Live'), box);
  return livePanel(box, { showError });
}
