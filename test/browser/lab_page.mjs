// Browser test of the operator page in lab mode (docs/operator-page.md "Lab mode"): Debian's
// chromium, headless, driven by playwright-core, against a `fogrig lab serve` someone else started
// over a pushed lab (lab_api/serve_page_test.cpp: rig-a and rig-b, units SN-1 on both, part
// FOG-X, acceptances with measurements, a viewer token).
//
//   node lab_page.mjs --url URL --token VIEWER --node-modules DIR --out DIR [--chromium PATH]
//
// It opens the page without a token (a readable 401), enters the viewer token, sees the runs of
// both rigs with the rig a column, filters by rig, opens a run of each (segments, events,
// results, the uPlot canvases of its decimated samples, report links under the lab's run path),
// the units (SN-1 once, on both rigs), SN-1's page (each rig's identity, runs, calibration files),
// the acceptances and one record, and the fleet of FOG-X. On every view: no live view, no control
// that changes anything. Every request the page sends must be a GET; every API answer after the
// token must be a 200. Prints one JSON line {"api_paths": [...]} (the paths it asked for, ids
// as written); any console error or page exception fails it.
import { mkdirSync } from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';
import { arg } from './harness.mjs';

const url = arg('--url').replace(/\/$/, '');
const token = arg('--token');
const out = path.resolve(arg('--out'));
const chromiumPath = arg('--chromium', '/usr/bin/chromium');
const require = createRequire(path.join(path.resolve(arg('--node-modules')), 'noop.js'));
const { chromium } = require('playwright-core');

mkdirSync(out, { recursive: true });
const started = Date.now();
const log = (msg) => console.error(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${msg}`);

function fail(msg) {
  throw new Error(msg);
}

// Buttons and links a read-only page must not have (the rig's controls).
const CONTROLS = /^(start|stop|pause|resume|abort|send answer|run the acceptance|run an acceptance|start a procedure|live)\b/i;

async function noControls(page, where) {
  const bad = await page.evaluate((re) => {
    const rx = new RegExp(re, 'i');
    const found = [];
    for (const el of document.querySelectorAll('button, a.button, nav a, input[type=submit]')) {
      if (rx.test(el.textContent.trim())) found.push(el.textContent.trim());
    }
    for (const sel of ['#live-panel', '#prompt-form', '#accept-form', '#accept-card', '#start-submit', '[data-nav=live]', '[data-nav=start]', '[data-cert]']) {
      if (document.querySelector(sel)) found.push(sel);
    }
    return found;
  }, CONTROLS.source);
  if (bad.length) fail(`${where}: controls on the lab's page: ${bad.join(', ')}`);
}

async function main() {
  const browser = await chromium.launch({ executablePath: chromiumPath, headless: true, args: ['--no-sandbox', '--disable-gpu'] });
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
    page.setDefaultTimeout(20000);
    const errors = [];
    let tokenEntered = false;
    let allowedFailures = 0;  // failed-resource console lines of the 401s before the token
    const apiPaths = new Set();
    page.on('console', (m) => {
      if (m.type() !== 'error') return;
      if (!tokenEntered && /status of 401/.test(m.text()) && allowedFailures-- > 0) return;
      errors.push(`console: ${m.text()}`);
    });
    page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
    page.on('request', (r) => {
      const u = new URL(r.url());
      if (u.origin !== new URL(url).origin) return;  // blob: documents opened from a fetch
      if (r.method() !== 'GET') errors.push(`the page sent ${r.method()} ${u.pathname}`);
      if (u.pathname.startsWith('/api/')) apiPaths.add(u.pathname + u.search);
    });
    page.on('response', (r) => {
      const u = new URL(r.url());
      if (!u.pathname.startsWith('/api/') || !tokenEntered) return;
      if (r.status() !== 200) errors.push(`${r.status()} for GET ${u.pathname}${u.search}`);
    });
    const shot = async (name) => {
      await page.screenshot({ path: path.join(out, name), fullPage: true });
      log(`screenshot ${name}`);
    };

    // 1. No token: health says lab mode (open), the reads are refused and the page says why.
    allowedFailures = 6;
    await page.goto(`${url}/`);
    await page.waitForSelector('#banner:not([hidden])');
    const banner = await page.textContent('#banner');
    if (!/401 unauthorized/.test(banner) || !/enter a valid token/.test(banner)) fail(`401 banner reads: ${banner}`);
    const health = await page.textContent('#health');
    if (!/lab serve/.test(health) || !/read-only/.test(health)) fail(`the header reads: ${health}`);
    await noControls(page, 'no token');
    await page.waitForTimeout(300);
    await shot('lab-01-no-token.png');

    // 2. The viewer token: every rig's runs, the rig a column; the rig filter.
    tokenEntered = true;
    await page.fill('#token', token);
    await page.click('#token-form button[type=submit]');
    await page.waitForSelector('#runs-table tr[data-rig="rig-a"]');
    await page.waitForSelector('#runs-table tr[data-rig="rig-b"]');
    await page.waitForSelector('#token-state:text("token accepted (viewer)")');
    const head = await page.textContent('#runs-table thead');
    if (!/^rig/.test(head.trim())) fail(`the runs table's first column is not the rig: ${head}`);
    await page.waitForSelector('#filter-rig option[value="rig-b"]', { state: 'attached' });
    await page.selectOption('#filter-rig', 'rig-b');
    await page.waitForFunction(() => {
      const rows = [...document.querySelectorAll('#runs-table tbody tr[data-rig]')];
      return rows.length > 0 && rows.every((r) => r.dataset.rig === 'rig-b');
    });
    await noControls(page, 'runs');
    await shot('lab-02-runs.png');
    await page.click('a:text("clear")');
    await page.waitForSelector('#runs-table tr[data-rig="rig-a"]');
    // The text search (the API's q) over every rig: the one run still running is rig-a's run 2.
    await page.fill('#filter-text', 'RUNNING');
    await page.press('#filter-text', 'Enter');
    await page.waitForFunction(() => {
      const rows = [...document.querySelectorAll('#runs-table tbody tr[data-rig]')];
      return rows.length === 1 && rows[0].dataset.rig === 'rig-a' && rows[0].dataset.run === '2';
    });
    if (!/[?&]q=RUNNING/.test(page.url())) fail(`the search is not in the page's address: ${page.url()}`);
    await page.click('a:text("clear")');
    await page.waitForSelector('#runs-table tr[data-rig="rig-b"]');

    // 3. A run of each rig: its segments, events, results, plots from decimated samples, and
    // the report links under the lab's path of that run.
    for (const [rig, id] of [['rig-a', 1], ['rig-b', 1]]) {
      await page.click(`#runs-table tr[data-rig="${rig}"][data-run="${id}"] a`);
      await page.waitForSelector('#run-rig');
      if ((await page.textContent('#run-rig')) !== `rig ${rig}`) fail(`run page of ${rig} names ${await page.textContent('#run-rig')}`);
      await page.waitForFunction(() => document.querySelectorAll('#plots .plot canvas').length >= 1, null, { timeout: 20000 });
      if ((await page.locator('#segments tbody tr').count()) < 1) fail(`${rig} run ${id} shows no segment`);
      if ((await page.locator('#events tbody tr').count()) < 1) fail(`${rig} run ${id} shows no event`);
      await page.waitForSelector('.result');
      const docs = await page.evaluate(() => [...document.querySelectorAll('.docs a.button')].map((a) => a.getAttribute('href')));
      const base = `/api/v1/rigs/${rig}/runs/${id}/`;
      if (docs.length !== 3 || !docs.every((d) => d.startsWith(base))) fail(`report links of ${rig} run ${id}: ${docs}`);
      await noControls(page, `${rig} run ${id}`);
      await shot(`lab-03-run-${rig}.png`);
      // The report, fetched with the token and opened from a blob.
      if (rig === 'rig-a') {
        const [report] = await Promise.all([page.context().waitForEvent('page'), page.click('a.button:text("Report (HTML)")')]);
        await report.waitForLoadState();
        if ((await report.locator('svg').count()) < 1) fail('report.html shows no SVG plot');
        await report.close();
      }
      await page.goBack();
      await page.waitForSelector('#runs-table tr[data-rig]');
    }

    // 4. The units: SN-1 once, on both rigs; its page across rigs.
    await page.click('nav a[data-nav=units]');
    await page.waitForSelector('#units-table tr[data-serial="SN-1"]');
    if ((await page.locator('#units-table tr[data-serial="SN-1"]').count()) !== 1) fail('SN-1 is listed more than once');
    const rigsCell = await page.textContent('#units-table tr[data-serial="SN-1"] td:nth-child(2)');
    if (rigsCell !== 'rig-a, rig-b') fail(`SN-1's rigs read: ${rigsCell}`);
    await noControls(page, 'units');
    await page.click('#units-table tr[data-serial="SN-1"] a');
    await page.waitForSelector('#unit-rigs');
    if ((await page.locator('#unit-rigs tbody tr').count()) !== 2) fail('SN-1 page: not one identity per rig');
    if ((await page.locator('#unit-runs tbody tr[data-rig="rig-b"]').count()) < 1) fail('SN-1 page: no run of rig-b');
    const cal = await page.evaluate(() => [...document.querySelectorAll('#unit-calibrations a[data-calibration]')].map((a) => a.getAttribute('href')));
    if (!cal.length || !cal.every((h) => /^\/api\/v1\/rigs\/rig-[ab]\/runs\/\d+\/calibration\.json\?stream=\d+$/.test(h))) fail(`calibration links: ${cal}`);
    await page.waitForFunction(() => document.querySelectorAll('#trends .plot canvas').length >= 1);
    // A calibration file: fetched with the token, saved (a download).
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('#unit-calibrations a[data-calibration]')]);
    if (!/^rig-[ab]-run-\d+-stream-\d+-calibration\.json$/.test(download.suggestedFilename())) fail(`calibration file name: ${download.suggestedFilename()}`);
    await noControls(page, 'unit SN-1');
    await shot('lab-04-unit.png');

    // 5. The acceptances of every rig and one record.
    await page.click('nav a[data-nav=acceptances]');
    await page.waitForSelector('#acceptances-table tr[data-rig="rig-b"]');
    await noControls(page, 'acceptances');
    // The rig filter: rig-a's acceptances only (the API's rig), then every rig's again.
    await page.waitForSelector('#filter-rig option[value="rig-a"]', { state: 'attached' });
    await page.selectOption('#filter-rig', 'rig-a');
    await page.waitForFunction(() => {
      const rows = [...document.querySelectorAll('#acceptances-table tbody tr[data-rig]')];
      return rows.length === 2 && rows.every((r) => r.dataset.rig === 'rig-a');
    });
    await page.selectOption('#filter-rig', '');
    await page.waitForSelector('#acceptances-table tr[data-rig="rig-b"]');
    await page.click('#acceptances-table tr[data-rig="rig-b"] a');
    await page.waitForSelector('#verdicts');
    if ((await page.textContent('#acceptance-rig')) !== 'rig rig-b') fail('the acceptance page does not name rig-b');
    await page.waitForSelector('#no-certificates');
    // rig-b issued this acceptance's certificate: listed, and it opens from the lab (a new tab).
    await page.waitForSelector('#issued-certificates tr[data-certificate="FRC-rig-b-1-20261220T153000Z"]');
    const [certTab] = await Promise.all([page.context().waitForEvent('page'),
      page.click('#issued-certificates a[data-issued="html"]')]);
    await certTab.waitForLoadState();
    if (!/FRC-rig-b-1-20261220T153000Z/.test((await certTab.textContent('body')) || '')) fail('the certificate opened from the lab is not rig-b\'s');
    await certTab.close();
    await noControls(page, 'acceptance');
    await shot('lab-05-acceptance.png');

    // 6. The fleet of FOG-X (SN-1 and SN-7, judged on both rigs).
    await page.click('nav a[data-nav=fleet]');
    await page.waitForSelector('#fleet-part option[value="FOG-X"]', { state: 'attached' });
    await page.selectOption('#fleet-part', 'FOG-X');
    await page.waitForSelector('#fleet-table tbody tr');
    // One rig's fleet: its units' acceptances only (rig-b judged SN-1 alone), then back to every rig.
    await page.selectOption('#filter-rig', 'rig-b');
    await page.waitForSelector('#fleet-part option[value="FOG-X"]', { state: 'attached' });
    await page.selectOption('#fleet-part', 'FOG-X');
    await page.waitForFunction(() => /^FOG-X on rig rig-b: 1 units \(SN-1\)/.test(document.querySelector('#fleet-summary').textContent));
    await page.selectOption('#filter-rig', '');
    await page.waitForSelector('#fleet-part option[value="FOG-X"]', { state: 'attached' });
    await page.selectOption('#fleet-part', 'FOG-X');
    await page.waitForSelector('#fleet-table tbody tr');
    await page.waitForFunction(() => document.querySelectorAll('#fleet-charts .plot canvas').length >= 1);
    await noControls(page, 'fleet');
    await shot('lab-06-fleet.png');

    // 7. A rig's page address (#/start, #/live) in the lab: the runs list, nothing else.
    await page.goto(`${url}/#/start`);
    await page.waitForSelector('#runs-table tr[data-rig]');
    await noControls(page, '#/start');

    if (errors.length) fail(`errors:\n${errors.join('\n')}`);
    console.log(JSON.stringify({ api_paths: [...apiPaths].sort() }));
  } finally {
    await browser.close();
  }
}

main().then(() => process.exit(0), (e) => {
  console.error(`lab_page.mjs: ${e.stack || e.message}`);
  process.exit(1);
});
