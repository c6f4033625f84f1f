// Browser test of the operator page (docs/operator-page.md): Debian's chromium, headless, driven
// by playwright-core, against a real `fogrig demo` (virtual rig + daemon, fresh tokens).
//
//   node operator_page.mjs --fogrig PATH --static-dir DIR --node-modules DIR --out DIR [--chromium PATH]
//
// It opens the page without a token (a readable 401), enters the viewer token (the header then
// says "signed in as demo viewer (viewer)"), sees the runs
// list, opens the demo's noise run and waits for its uPlot canvases (rates, temperatures, Allan
// deviation) and results; tries to start a procedure as a viewer (403), enters the operator
// token, sends a bad parameter (400 naming params.dwell_s, the field marked), starts
// multiposition, answers its mount prompt on the page (the demo runs with --manual-prompts, so
// no virtual operator answers it), and waits for the run to complete. Screenshots go to --out.
// Any console error or page exception fails the test, except the failed-resource lines of the
// three requests it makes fail on purpose.
import { mkdirSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import os from 'node:os';
import path from 'node:path';
import { arg, startChild, stopChildren } from './harness.mjs';

const fogrig = arg('--fogrig');
const staticDir = arg('--static-dir');
const out = path.resolve(arg('--out'));
const chromiumPath = arg('--chromium', '/usr/bin/chromium');
const require = createRequire(path.join(path.resolve(arg('--node-modules')), 'noop.js'));
const { chromium } = require('playwright-core');

mkdirSync(out, { recursive: true });
const tmp = mkdtempSync(path.join(os.tmpdir(), 'fogrig-browser-'));
const started = Date.now();
const log = (msg) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${msg}`);
let browser = null;

function fail(msg) {
  throw new Error(msg);
}

// Starts the demo and resolves with the page URL once it serves (after its own noise run).
async function startDemo() {
  const tokenFile = path.join(tmp, 'tokens.json');
  const [, url] = await startChild(fogrig, ['demo', '--port', '0', '--token-file', tokenFile, '--speed', 'max', '--db', path.join(tmp, 'demo.db'),
    '--param', 'duration_s=120', '--manual-prompts', '--quiet', '--static-dir', staticDir], /^operator page: (http:\/\/[0-9.:]+)\//, 'the demo');
  return { url, tokens: JSON.parse(readFileSync(tokenFile, 'utf8')) };
}

async function main() {
  const { url, tokens } = await startDemo();
  log(`demo serving at ${url}`);
  browser = await chromium.launch({ executablePath: chromiumPath, headless: true, args: ['--no-sandbox', '--disable-gpu'] });
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  page.setDefaultTimeout(20000);
  const errors = [];
  let expectFailures = 0;  // failed-resource console lines allowed for the requests made to fail
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    if (expectFailures > 0 && /status of 40[013]/.test(m.text())) {
      expectFailures--;
      return;
    }
    errors.push(`console: ${m.text()}`);
  });
  page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
  const shot = async (name) => {
    await page.screenshot({ path: path.join(out, name), fullPage: true });
    log(`screenshot ${name}`);
  };

  // 1. No token: the reads are refused, the page says why and what to do.
  expectFailures = 4;  // /runs, /procedures (filter list), /rig (the lab line) and possibly /live
  await page.goto(`${url}/`);
  await page.waitForSelector('#banner:not([hidden])');
  const banner = await page.textContent('#banner');
  if (!/401 unauthorized/.test(banner) || !/enter a valid token/.test(banner)) fail(`401 banner reads: ${banner}`);
  await shot('01-no-token.png');
  await page.waitForTimeout(300);
  expectFailures = 0;

  // 2. The viewer token: the runs list with the demo's run.
  await page.fill('#token', tokens.viewer);
  await page.click('#token-form button[type=submit]');
  await page.waitForSelector('#runs-table tr[data-run="1"]');
  // The header names who the token signs in (GET /api/v1/whoami).
  await page.waitForSelector('#token-state:text("signed in as demo viewer (viewer)")');
  const row = await page.textContent('#runs-table tr[data-run="1"]');
  if (!/noise/.test(row) || !/completed/.test(row)) fail(`run 1 row reads: ${row}`);
  await page.selectOption('#filter-status', 'failed');
  await page.waitForSelector('#runs-table td:text("no runs")');
  await page.click('a:text("clear")');
  await page.waitForSelector('#runs-table tr[data-run="1"]');
  await shot('02-runs.png');

  // 3. The run page: plots rendered by uPlot, results with truth and error.
  await page.click('#runs-table tr[data-run="1"] a');
  await page.waitForFunction(() => document.querySelectorAll('#plots .plot canvas').length >= 6, null, { timeout: 20000 });
  const plots = await page.evaluate(() => [...document.querySelectorAll('#plots .plot')].map((p) => p.dataset.plot));
  for (const kind of ['angular', 'temperatures', 'allan']) if (!plots.includes(kind)) fail(`no ${kind} plot on run 1: ${plots}`);
  const results = await page.textContent('.result[data-pipeline="noise"]');
  if (!/N_g1/.test(results) || !/±/.test(results) || !/truth/.test(results)) fail(`noise results read: ${results.slice(0, 300)}`);
  if ((await page.locator('#segments tbody tr').count()) !== 1) fail('run 1 should show its one segment');
  await shot('03-run-noise.png');
  await page.locator('#plots').screenshot({ path: path.join(out, '03-run-noise-plots.png') });
  // The report opens in a new tab, fetched with the token (a plain link could not send it).
  const [report] = await Promise.all([page.context().waitForEvent('page'), page.click('a.button:text("Report (HTML)")')]);
  await report.waitForLoadState();
  if ((await report.locator('svg').count()) < 2) fail('report.html shows no SVG plots');
  await report.close();

  // 4. Start as a viewer: 403 naming the role.
  await page.click('nav a[data-nav=start]');
  await page.waitForSelector('#procedure option[value=multiposition]', { state: 'attached' });
  await page.selectOption('#procedure', 'multiposition');
  await page.fill('#param-positions', '4');
  await page.fill('#param-dwell_s', '5');
  expectFailures = 1;
  await page.click('#start-submit');
  await page.waitForSelector('#start-error:not([hidden])');
  let err = await page.textContent('#start-error');
  if (!/^403 forbidden/.test(err) || !/operator/.test(err)) fail(`viewer start reads: ${err}`);

  // 5. The operator token; a bad parameter is a 400 naming the field, which is marked.
  await page.fill('#token', tokens.operator);
  await page.click('#token-form button[type=submit]');
  await page.waitForSelector('#token-state:text("signed in as demo operator (operator)")');
  await page.waitForSelector('#procedure option[value=multiposition]', { state: 'attached' });
  await page.selectOption('#procedure', 'multiposition');
  await page.fill('#param-positions', '4');
  await page.fill('#param-dwell_s', '0');
  expectFailures = 1;
  await page.click('#start-submit');
  await page.waitForSelector('#start-error:not([hidden])');
  err = await page.textContent('#start-error');
  if (!/^400 bad_request/.test(err) || !/dwell_s/.test(err)) fail(`bad parameter reads: ${err}`);
  if (!(await page.$('#param-dwell_s.invalid'))) fail('the bad field is not marked');
  await shot('04-start-bad-param.png');
  expectFailures = 0;

  // 6. Start it, answer the mount prompt on the page, see the run complete.
  await page.fill('#param-dwell_s', '5');
  await page.fill('#operator', 'browser test');
  await page.click('#start-submit');
  await page.waitForURL(/#\/runs\/2$/);
  try {
    await page.waitForSelector('#prompt:not([hidden]) #prompt-submit', { timeout: 20000 });
  } catch (e) {
    await shot('05-prompt-missing.png');
    throw e;
  }
  const promptText = await page.textContent('#prompt');
  if (!/Mount the IMU/.test(promptText)) fail(`prompt reads: ${promptText}`);
  await shot('05-prompt.png');
  // The live page, opened while the prompt waits, shows it too (from the run's events) and
  // answers it.
  await page.click('nav a[data-nav=live]');
  await page.waitForSelector('#live-panel #prompt:not([hidden]) #prompt-submit');
  const liveStep = await page.textContent('#live-step');
  if (!/waiting for the operator/.test(liveStep)) fail(`live step reads: ${liveStep}`);
  await page.waitForFunction(() => document.querySelectorAll('#live-panel .plot canvas').length >= 1);
  await shot('06-live-prompt.png');
  await page.click('#prompt-submit');
  await page.waitForSelector('#prompt', { state: 'hidden' });
  await page.goto(`${url}/#/runs/2`);
  try {
    await page.waitForSelector('.run-head h1 .status-completed', { timeout: 40000 });
  } catch (e) {
    // Say where the run stood (it failed once in CI with no clue: stalled run or stale page?).
    const why = await page.evaluate(async (t) => {
      const h = { headers: { Authorization: `Bearer ${t}` } };
      const run = await (await fetch('/api/v1/runs/2', h)).json();
      const ev = await (await fetch('/api/v1/runs/2/events', h)).json();
      return { status: run.status, reason: run.reason, progress: run.progress,
               events: ev.events.slice(-15).map((x) => `${x.time} ${x.source}: ${x.message}`) };
    }, tokens.viewer);
    console.log(`run 2 after 40 s: ${JSON.stringify(why, null, 1)}`);
    await shot('07-run-not-completed.png');
    throw e;
  }
  await page.waitForFunction(() => document.querySelectorAll('#plots .plot canvas').length >= 2, null, { timeout: 20000 });
  const events = await page.textContent('#events');
  if (!/run completed/.test(events)) fail('run 2 has no "run completed" event');
  await shot('07-run-completed.png');

  // The answer reached the engine from the page (not from the virtual operator).
  const ev = await page.evaluate(async (t) => (await fetch('/api/v1/runs/2/events', { headers: { Authorization: `Bearer ${t}` } })).json(), tokens.viewer);
  if (ev.events.some((e) => e.data && e.data.virtual_operator && e.data.answer)) fail('the virtual operator answered the prompt');
  const run2 = await page.evaluate(async (t) => (await fetch('/api/v1/runs/2', { headers: { Authorization: `Bearer ${t}` } })).json(), tokens.viewer);
  if (run2.status !== 'completed' || run2.operator_name !== 'browser test') fail(`run 2: ${run2.status}, operator ${run2.operator_name}`);

  // 7. Control from the live page: pause (requested at the prompt, taken at the checkpoint
  // after it), resume, stop.
  await page.click('nav a[data-nav=start]');
  await page.waitForSelector('#procedure option[value=multiposition]', { state: 'attached' });
  await page.selectOption('#procedure', 'multiposition');
  await page.fill('#param-positions', '8');
  await page.fill('#param-dwell_s', '60');
  await page.click('#start-submit');
  await page.waitForURL(/#\/runs\/3$/);
  await page.click('nav a[data-nav=live]');
  await page.waitForSelector('#live-panel #prompt:not([hidden]) #prompt-submit');
  await page.click('#btn-pause');
  await page.waitForSelector('#live-events li:text("pause requested")');
  await page.click('#prompt-submit');
  await page.waitForSelector('#live-status .status-paused');
  await page.waitForSelector('#btn-resume:not([disabled])');
  await shot('08-live-paused.png');
  await page.click('#btn-resume');
  await page.waitForSelector('#live-status .status-running');
  await page.click('#btn-stop');
  await page.waitForSelector('#live-status .status-stopped', { timeout: 30000 });
  const run3 = await page.evaluate(async (t) => (await fetch('/api/v1/runs/3', { headers: { Authorization: `Bearer ${t}` } })).json(), tokens.viewer);
  if (run3.status !== 'stopped') fail(`run 3 is ${run3.status}, not stopped`);

  // 8. Paging (one run a page): newest first, older, back to newer; the procedure filter.
  await page.goto(`${url}/#/runs?limit=1`);
  await page.waitForSelector('#runs-table tr[data-run="3"]');
  await page.click('#older');
  await page.waitForSelector('#runs-table tr[data-run="2"]');
  await page.click('#older');
  await page.waitForSelector('#runs-table tr[data-run="1"]');
  if (await page.locator('#older').count()) fail('the last page (full, one run) links to an older, empty page');
  await page.click('#newer');
  await page.waitForSelector('#runs-table tr[data-run="2"]');
  await page.click('#newer');
  await page.waitForSelector('#runs-table tr[data-run="3"]');
  await page.goto(`${url}/#/runs?procedure=multiposition&status=completed`);
  await page.waitForSelector('#runs-table tr[data-run="2"]');
  if ((await page.locator('#runs-table tbody tr').count()) !== 1) fail('the procedure and status filters show other runs');
  await page.goto(`${url}/#/runs`);
  await page.waitForSelector('#runs-table tr[data-run="1"]');
  await page.fill('#filter-text', 'browser');
  await page.click('.filters button[type=submit]');
  await page.waitForFunction(() => !document.querySelector('#runs-table tr[data-run="1"]') && document.querySelector('#runs-table tr[data-run="2"]') && document.querySelector('#runs-table tr[data-run="3"]'));
  // The text is searched over every run (the API's q), so paging goes through the matches only.
  await page.goto(`${url}/#/runs?q=browser&limit=1`);
  await page.waitForSelector('#runs-table tr[data-run="3"]');
  await page.click('#older');
  await page.waitForSelector('#runs-table tr[data-run="2"]');
  if (await page.locator('#older').count()) fail('the text search pages past its last match (run 1 is not a match)');

  // 9. The live page shows the last run's state; print media hides the controls.
  await page.click('nav a[data-nav=live]');
  await page.waitForSelector('#live-panel');
  await page.goto(`${url}/#/runs/1`);
  await page.waitForFunction(() => document.querySelectorAll('#plots .plot canvas').length >= 6);
  await page.setViewportSize({ width: 760, height: 1000 });  // about A4's printable width
  await page.emulateMedia({ media: 'print' });
  await page.waitForTimeout(300);  // the plots follow their boxes (ResizeObserver)
  await shot('09-run-print.png');

  if (errors.length) fail(`console errors:\n${errors.join('\n')}`);
  log('operator page test passed');
}

let code = 0;
try {
  await main();
} catch (e) {
  console.error(`FAILED: ${e.message}`);
  code = 1;
} finally {
  if (browser) await browser.close().catch(() => {});
  await stopChildren('SIGINT');  // the demo ends as on Ctrl-C
  rmSync(tmp, { recursive: true, force: true });
}
log(`done in ${((Date.now() - started) / 1000).toFixed(1)} s`);
process.exit(code);
