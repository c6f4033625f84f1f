// Browser test of the acceptance pages of the operator page (docs/operator-page.md: units, a
// unit with its trends, acceptances, the fleet): Debian's chromium, headless, driven by
// playwright-core, against a real fogrigd on the virtual rig (`fogrig sim`) with three units on
// one fixture, a station key (`fogrig keygen`) and a specs directory with one quick sheet.
//
//   node acceptance_pages.mjs --fogrig PATH --fogrigd PATH --static-dir DIR --node-modules DIR --out DIR
//                             [--chromium PATH]
//
// The data is made through the product: one noise run per unit (POST /api/v1/runs with
// params.unit), one acceptance per unit (POST /api/v1/acceptances: SIM-0003, whose gyro 2 is
// noisier than the sheet allows, fails). The page then shows the units list (search), a unit's
// page (identity, runs, acceptances with certificate links that open the signed PDF/HTML, one
// trend plot per requirement with its points), the acceptances list (filters), the form (a
// 400 shown beside the field it names; a second acceptance of SIM-0001 with its verdict table,
// after which its trends have two points), an acceptance's page, and the fleet (Cpk ± its
// standard error, I-MR charts). Screenshots go to --out (a-01-units.png …). Any console error
// or page exception fails it, except the failed-resource line of the one 400 it provokes.
import { spawnSync } from 'node:child_process';
import { createHash, randomBytes } from 'node:crypto';
import { mkdirSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import os from 'node:os';
import path from 'node:path';
import { arg, startChild, stopChildren } from './harness.mjs';

const fogrig = arg('--fogrig');
const fogrigd = arg('--fogrigd');
const staticDir = path.resolve(arg('--static-dir'));
const out = path.resolve(arg('--out'));
const chromiumPath = arg('--chromium', '/usr/bin/chromium');
const require = createRequire(path.join(path.resolve(arg('--node-modules')), 'noop.js'));
const { chromium } = require('playwright-core');

mkdirSync(out, { recursive: true });
const tmp = mkdtempSync(path.join(os.tmpdir(), 'fogrig-browser-acc-'));
const started = Date.now();
const log = (msg) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${msg}`);
let browser = null;
const fail = (msg) => {
  throw new Error(msg);
};

const SERIALS = ['SIM-0001', 'SIM-0002', 'SIM-0003'];
const PART = 'FOG-S4-200';

// The rig, the station and the data, made through the product.
async function setUp() {
  const key = path.join(tmp, 'station.pem');
  const kg = spawnSync(fogrig, ['keygen', '--out', key], { encoding: 'utf8' });
  if (kg.status !== 0) fail(`fogrig keygen: ${kg.stdout}${kg.stderr}`);
  // Three units; the third's gyro 2 has 6 times the default angle random walk (beyond the sheet).
  const sim = {
    imu: { serial: SERIALS[0], rate_hz: 50 },  // 50 Hz: light on a loaded machine, ample for N
    units: [{ serial: SERIALS[1], gyros: [{ arw_deg_rth: 0.0065 }, {}, {}, {}] }, { serial: SERIALS[2], gyros: [{}, { arw_deg_rth: 0.03 }, {}, {}] }],
  };
  writeFileSync(path.join(tmp, 'sim.json'), JSON.stringify(sim));
  mkdirSync(path.join(tmp, 'specs'));
  writeFileSync(path.join(tmp, 'specs', 'noise-quick.json'), JSON.stringify({
    name: 'noise-quick', version: '1.0', description: 'angle random walk from a short noise run', part_numbers: [PART],
    procedures: ['noise'], decision_rule: 'ilac-g8',
    requirements: [{ id: 'arw', description: 'angle random walk', parameter: 'N_g*', unit: 'deg/rth', max: 0.02 }],
  }, null, 2));
  const [endpointsLine] = await startChild(fogrig, ['sim', '--free-ports', '--speed', '5', '--sim-config', path.join(tmp, 'sim.json')], /^\{.*\}$/, 'fogrig sim');
  const endpoints = JSON.parse(endpointsLine);
  const tokens = { viewer: randomBytes(32).toString('hex'), operator: randomBytes(32).toString('hex') };
  const sha = (t) => createHash('sha256').update(t).digest('hex');
  const units = endpoints.units.map((u, i) => ({ name: `u${i + 1}`, device: u.device, baud: u.baud, rate_hz: u.rate_hz }));
  const config = {
    db: path.join(tmp, 'station.db'),
    units,
    http: { port: 0, static_dir: staticDir },
    auth: { tokens: [{ name: 'page', role: 'viewer', sha256: sha(tokens.viewer) }, { name: 'qa', role: 'operator', sha256: sha(tokens.operator) }] },
    rig: { name: 'Rig B', site: { name: 'Lab 2', lat_deg: 43.6, lon_deg: 1.44 } },
    station: { id: 'rigB', key },
    acceptance: { specs_dir: path.join(tmp, 'specs') },
  };
  writeFileSync(path.join(tmp, 'fogrigd.json'), JSON.stringify(config, null, 2));
  const [daemonLine] = await startChild(fogrigd, ['--config', path.join(tmp, 'fogrigd.json')], /^\{.*"url".*\}$/, 'fogrigd');
  const url = JSON.parse(daemonLine).url;
  const call = async (method, p, body) => {
    const res = await fetch(url + p, { method, headers: { Authorization: `Bearer ${tokens.operator}`, 'Content-Type': 'application/json' }, body: body && JSON.stringify(body) });
    const data = await res.json();
    if (!res.ok) fail(`${method} ${p}: ${res.status} ${JSON.stringify(data)}`);
    return data;
  };
  log(`fogrigd at ${url}, units ${units.map((u) => u.name)}`);
  const runOf = [];
  for (const u of units) {
    const { id } = await call('POST', '/api/v1/runs', { procedure: 'noise', params: { duration_s: 20, unit: u.name }, operator: 'setup' });
    for (let i = 0; ; i++) {
      const [run, res] = await Promise.all([call('GET', `/api/v1/runs/${id}`), call('GET', `/api/v1/runs/${id}/results`)]);
      // The pipelines judge every unit's stream: done once each stream has its result.
      if (run.status === 'completed' && res.results.length >= units.length) break;
      if (!['planned', 'running'].includes(run.status) && run.status !== 'completed') fail(`run ${id} is ${run.status}: ${run.reason}`);
      if (i > 300) fail(`run ${id} did not complete in 30 s`);
      await new Promise((r) => setTimeout(r, 100));
    }
    runOf.push(id);
  }
  const outcomes = [], values = [];
  // Each run records every unit of the fixture (its streams) and the pipelines judge each; each
  // acceptance names the run whose unit (stream 0) it is, and is judged from that stream.
  for (const [i, serial] of SERIALS.entries()) {
    const rec = await call('POST', '/api/v1/acceptances', { unit_serial: serial, spec: 'noise-quick', runs: [runOf[i]], authorised_by: 'setup QA' });
    outcomes.push(rec.outcome);
    values.push(`${serial}: ${rec.measurements.map((m) => `${m.parameter} ${m.estimate?.toPrecision(3)} ± ${m.expanded_uncertainty?.toPrecision(2)} ${m.verdict}`).join(', ')}`);
  }
  log(values.join('\n'));
  log(`data: 3 noise runs, acceptances ${SERIALS.map((s, i) => `${s} ${outcomes[i]}`).join(', ')}`);
  if (outcomes.join() !== 'pass,pass,fail') fail(`the setup acceptances are ${outcomes}, not pass, pass, fail`);
  return { url, tokens };
}

async function main() {
  const { url, tokens } = await setUp();
  browser = await chromium.launch({ executablePath: chromiumPath, headless: true, args: ['--no-sandbox', '--disable-gpu'] });
  const context = await browser.newContext({ viewport: { width: 1280, height: 900 }, acceptDownloads: true });
  const page = await context.newPage();
  page.setDefaultTimeout(20000);
  const errors = [];
  let expectFailures = 0;
  let beforeToken = true;  // the page's first reads, before the token is entered, are 401s
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    if (beforeToken && /status of 401/.test(m.text())) return;
    if (expectFailures > 0 && /status of 400/.test(m.text())) {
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
  const text = async (sel) => (await page.textContent(sel)) || '';

  // 1. The units list (viewer token): every serial with its part, last run and last acceptance;
  // the search narrows it.
  await page.goto(`${url}/#/units`);
  await page.waitForSelector('#banner:not([hidden])');
  if (!/401 unauthorized/.test(await text('#banner'))) fail(`without a token the banner reads: ${await text('#banner')}`);
  await page.waitForTimeout(300);
  beforeToken = false;
  await page.fill('#token', tokens.viewer);
  await page.click('#token-form button[type=submit]');
  await page.waitForSelector(`#units-table tr[data-serial="${SERIALS[2]}"] td:nth-child(6) a`);
  for (const s of SERIALS) {
    const row = await text(`#units-table tr[data-serial="${s}"]`);
    if (!row.includes(PART) || !/noise/.test(row) || !/completed/.test(row)) fail(`units row of ${s} reads: ${row}`);
  }
  if (!/fail/.test(await text(`#units-table tr[data-serial="${SERIALS[2]}"] td:nth-child(7)`))) fail(`${SERIALS[2]}'s last acceptance is not shown as a fail`);
  await page.fill('#units-search', '0002');
  await page.waitForFunction(() => document.querySelectorAll('#units-table tbody tr').length === 1);
  if (!(await page.$(`#units-table tr[data-serial="${SERIALS[1]}"]`))) fail('the search "0002" does not keep SIM-0002');
  await page.fill('#units-search', '');
  await page.waitForFunction(() => document.querySelectorAll('#units-table tbody tr').length === 3);
  await shot('a-01-units.png');

  // 2. A unit's page: identity, its run, its acceptance with certificate links, one trend plot
  // per requirement target (N_g1..N_g4), each with the acceptance's one point.
  await page.click(`#units-table tr[data-serial="${SERIALS[0]}"] td:first-child a`);
  await page.waitForFunction(() => document.querySelectorAll('#trends .plot[data-bars] canvas').length >= 4);
  if (!(await text('#unit-identity')).includes(PART)) fail('the unit page does not show the part number');
  if ((await page.locator('#unit-runs tbody tr').count()) < 1) fail('the unit page lists no run');
  // Noise runs only: no ground calibration, so no calibration file (said, not an empty table).
  if (!(await page.locator('#unit-calibrations').innerText()).includes('no ground calibration')) fail('the unit page lists calibration files it has not got');
  const trendPoints = await page.evaluate(() => [...document.querySelectorAll('#trends .plot')].map((p) => `${p.dataset.parameter}:${p.dataset.points}:${p.dataset.bars}`));
  if (trendPoints.join() !== 'N_g1:1:1,N_g2:1:1,N_g3:1:1,N_g4:1:1') fail(`trend plots (parameter:points:±U bars): ${trendPoints}`);
  await page.waitForSelector('#unit-acceptances a[data-cert="pdf"]');
  // The certificate opens in a new tab, fetched with the token: the signed HTML names the unit.
  const [cert] = await Promise.all([context.waitForEvent('page'), page.click('#unit-acceptances a[data-cert="html"]')]);
  await cert.waitForLoadState();
  const certText = (await cert.textContent('body')) || '';
  if (!certText.includes(SERIALS[0]) || !/Acceptance test certificate/i.test(certText)) fail(`the HTML certificate reads: ${certText.slice(0, 300)}`);
  await cert.close();
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#unit-acceptances a[data-cert="json"]')]);
  const certJson = JSON.parse(await (await download.createReadStream()).toArray().then((b) => Buffer.concat(b).toString('utf8')));
  if (!certJson.signature || certJson.unit.serial !== SERIALS[0]) fail(`the JSON certificate: ${JSON.stringify(certJson).slice(0, 300)}`);
  await shot('a-02-unit.png');

  // 3. The acceptances list and its filters.
  await page.click('nav a[data-nav=acceptances]');
  await page.waitForSelector('#acceptances-table tr[data-acceptance="3"]');
  if ((await page.locator('#acceptances-table tbody tr').count()) !== 3) fail('the acceptances list does not show the three acceptances');
  await page.selectOption('#filter-outcome', 'fail');
  await page.waitForFunction(() => document.querySelectorAll('#acceptances-table tbody tr[data-acceptance]').length === 1);
  if (!(await text('#acceptances-table tbody')).includes(SERIALS[2])) fail('the fail filter does not show SIM-0003');
  await page.goto(`${url}/#/acceptances?unit=${SERIALS[1]}`);
  await page.waitForSelector('#acceptances-table tr[data-acceptance="2"]');
  if ((await page.locator('#acceptances-table tbody tr').count()) !== 1) fail('the unit filter shows other units');

  // 4. Run one as the operator: an unknown serial is a 400 shown beside the unit field; then
  // SIM-0001 again, with its verdict table.
  await page.fill('#token', tokens.operator);
  await page.click('#token-form button[type=submit]');
  await page.goto(`${url}/#/acceptances`);
  await page.waitForSelector('#accept-spec option[value="noise-quick"]', { state: 'attached' });
  await page.fill('#accept-unit', 'SN-NOT-HERE');
  await page.fill('#accept-authorised', 'browser QA');
  expectFailures = 1;
  await page.click('#accept-submit');
  await page.waitForSelector('#accept-error-unit_serial:not([hidden])');
  const msg = await text('#accept-error-unit_serial');
  if (!/^400 bad_request: unit_serial: no run .* recorded this unit/.test(msg) || !/field unit_serial/.test(msg)) fail(`the 400 beside the unit reads: ${msg}`);
  if (!(await page.$('#accept-unit.invalid'))) fail('the unit field is not marked');
  const beside = await page.evaluate(() => document.querySelector('#accept-error-unit_serial').closest('tr').dataset.field);
  if (beside !== 'unit_serial') fail(`the message sits in the row of ${beside}`);
  await shot('a-03-accept-400.png');
  expectFailures = 0;
  await page.fill('#accept-unit', SERIALS[0]);
  await page.fill('#accept-runs', '1');
  await page.click('#accept-submit');
  await page.waitForSelector('#accept-verdicts tbody tr');
  const result = await text('#accept-result');
  if (!/Acceptance #4/.test(result) || !/pass/.test(result)) fail(`the new acceptance reads: ${result.slice(0, 300)}`);
  if ((await page.locator('#accept-verdicts tbody tr').count()) !== 4) fail('the verdict table does not have N_g1..N_g4');
  if (!(await text('#accept-verdicts tr[data-parameter="N_g2"]')).includes('±')) fail('the verdict table shows no ± U');
  await page.waitForSelector('#acceptances-table tr[data-acceptance="4"]');
  await shot('a-04-accept-done.png');

  // 5. The failed acceptance's page: the verdict of the noisy gyro.
  await page.goto(`${url}/#/acceptances/3`);
  await page.waitForSelector('#verdicts tr[data-parameter="N_g2"]');
  const v = await page.evaluate(() => document.querySelector('#verdicts tr[data-parameter="N_g2"]').dataset.verdict);
  if (v !== 'fail') fail(`N_g2 of SIM-0003 is ${v}, not fail`);
  if (!/fail/.test(await text('.run-head h1'))) fail('the acceptance page does not show the outcome fail');
  await page.waitForSelector('.run-head a[data-cert="pdf"]');
  // Nothing issued of it yet; issuing a PDF lists it under "Certificates issued".
  await page.waitForSelector('#no-certificates-issued');
  const [issuedTab] = await Promise.all([context.waitForEvent('page'), page.click('.run-head a[data-cert="pdf"]')]);
  await issuedTab.close();
  await page.waitForSelector('#issued-certificates tbody tr[data-certificate^="FRC-"]');
  await shot('a-05-acceptance.png');

  // 5b. SIM-0001's acceptance lists the certificates its unit page issued (HTML, JSON), and one
  // served again is the certificate that was handed out: its id, its signature.
  await page.goto(`${url}/#/acceptances/1`);
  await page.waitForSelector('#issued-certificates tbody tr');
  const rows = await page.evaluate(() => [...document.querySelectorAll('#issued-certificates tbody tr')].map((r) => r.dataset.certificate));
  if (!rows.includes(certJson.certificate_id)) fail(`the certificates issued of acceptance 1 (${rows}) do not list ${certJson.certificate_id}`);
  const [again] = await Promise.all([page.waitForEvent('download'),
    page.click(`#issued-certificates tr[data-certificate="${certJson.certificate_id}"] a[data-issued="json"]`)]);
  const againJson = JSON.parse(await (await again.createReadStream()).toArray().then((b) => Buffer.concat(b).toString('utf8')));
  if (JSON.stringify(againJson) !== JSON.stringify(certJson)) fail('the certificate served again is not the one handed out');
  if (again.suggestedFilename() !== `${certJson.certificate_id}.json`) fail(`served again as ${again.suggestedFilename()}`);

  // 6. The unit's trends now have two points each.
  await page.goto(`${url}/#/units/${SERIALS[0]}`);
  await page.waitForFunction(() => document.querySelectorAll('#trends .plot[data-bars] canvas').length >= 4);
  const points2 = await page.evaluate(() => [...document.querySelectorAll('#trends .plot')].map((p) => `${p.dataset.points}:${p.dataset.bars}`));
  if (points2.join() !== '2:2,2:2,2:2,2:2') fail(`trend points:bars after the second acceptance: ${points2}`);
  await page.locator('#trends').screenshot({ path: path.join(out, 'a-06-trends.png') });

  // 7. The fleet of the part: a Cpk with its standard error for N_g1 (three units: two at the
  // default noise and one at 0.0065), the I-MR charts.
  await page.click('nav a[data-nav=fleet]');
  await page.waitForSelector('#fleet-table tbody tr');
  await page.selectOption('#fleet-parameter', 'N_g1');
  await page.waitForSelector('#fleet-charts .imr[data-parameter="N_g1"] canvas');
  if ((await page.locator('#fleet-table tbody tr').count()) !== 1) fail('the parameter filter shows other targets');
  const row = await text('#fleet-table tr[data-parameter="N_g1"]');
  const cpk = await text('#fleet-table tr[data-parameter="N_g1"] td[data-stat=cpk]');
  if (!/^\d+(\.\d+)? ± \d/.test(cpk)) fail(`the fleet Cpk of N_g1 reads "${cpk}" (row: ${row})`);
  if ((await text('#fleet-table tr[data-parameter="N_g1"] td[data-stat=n]')) !== '3') fail(`the fleet row does not count 3 units: ${row}`);
  const xPoints = await page.evaluate(() => document.querySelector('#fleet-charts .plot[data-plot=individuals]').dataset.points);
  if (xPoints !== '3') fail(`the individuals chart has ${xPoints} points`);
  if ((await page.locator('#fleet-charts canvas').count()) < 3) fail('no histogram, I and MR charts');
  const hist = await page.evaluate(() => ({ ...document.querySelector('#fleet-charts .plot[data-plot=histogram]').dataset }));
  if (hist.count !== '3' || !(Number(hist.bins) >= 3)) fail(`the histogram counts ${hist.count} units in ${hist.bins} bins`);
  await shot('a-07-fleet.png');

  if (errors.length) fail(`console errors:\n${errors.join('\n')}`);
  log(`acceptance pages test passed (Cpk of N_g1: ${cpk})`);
}

let code = 0;
try {
  await main();
} catch (e) {
  console.error(`FAILED: ${e.message}`);
  code = 1;
} finally {
  if (browser) await browser.close().catch(() => {});
  await stopChildren();
  rmSync(tmp, { recursive: true, force: true });
}
log(`done in ${((Date.now() - started) / 1000).toFixed(1)} s`);
process.exit(code);
