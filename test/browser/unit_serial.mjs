// Browser test of the start form with a unit that gives no identity (docs/operator-page.md,
// "Start"): Debian's chromium, headless, driven by playwright-core, against a real fogrigd on the
// virtual rig (`fogrig sim` whose unit does not answer ?ID: sim config `imu.serial` "").
//
//   node unit_serial.mjs --fogrig PATH --fogrigd PATH --static-dir DIR --node-modules DIR --out DIR
//                        [--chromium PATH]
//
// Starting a noise run from the page without a serial gets the daemon's 400 naming
// `unit_serial`: the message is shown and the form's unit-serial field is marked. With the
// serial typed in, the run starts, and the API then knows the unit by that serial, linked to
// the run with source `request`. Any other console error or page exception fails it.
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
const tmp = mkdtempSync(path.join(os.tmpdir(), 'fogrig-browser-serial-'));
const started = Date.now();
const log = (msg) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${msg}`);
let browser = null;
const fail = (msg) => {
  throw new Error(msg);
};

const SERIAL = 'SN-0077';

async function main() {
  writeFileSync(path.join(tmp, 'sim.json'), JSON.stringify({ imu: { serial: '', rate_hz: 50 } }));
  const [endpointsLine] = await startChild(fogrig, ['sim', '--free-ports', '--speed', '5', '--sim-config', path.join(tmp, 'sim.json')], /^\{.*\}$/, 'fogrig sim');
  const endpoints = JSON.parse(endpointsLine);
  const token = randomBytes(32).toString('hex');
  const sha = createHash('sha256').update(token).digest('hex');
  const config = {
    db: path.join(tmp, 'station.db'),
    units: endpoints.units.map((u, i) => ({ name: `u${i + 1}`, device: u.device, baud: u.baud, rate_hz: u.rate_hz })),
    http: { port: 0, static_dir: staticDir },
    auth: { tokens: [{ name: 'op', role: 'operator', sha256: sha }] },
  };
  writeFileSync(path.join(tmp, 'fogrigd.json'), JSON.stringify(config, null, 2));
  const [daemonLine] = await startChild(fogrigd, ['--config', path.join(tmp, 'fogrigd.json')], /^\{.*"url".*\}$/, 'fogrigd');
  const url = JSON.parse(daemonLine).url;
  const get = async (p) => {
    const res = await fetch(url + p, { headers: { Authorization: `Bearer ${token}` } });
    return { status: res.status, body: await res.json() };
  };
  log(`fogrigd at ${url}`);

  browser = await chromium.launch({ executablePath: chromiumPath, headless: true, args: ['--no-sandbox', '--disable-gpu'] });
  const page = await (await browser.newContext({ viewport: { width: 1280, height: 900 } })).newPage();
  page.setDefaultTimeout(20000);
  const errors = [];
  let beforeToken = true;  // the page's first reads, before the token is entered, are 401s
  let expect400 = 1;  // the refused start
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    if (beforeToken && /status of 401/.test(m.text())) return;
    if (expect400 > 0 && /status of 400/.test(m.text())) {
      expect400--;
      return;
    }
    errors.push(`console: ${m.text()}`);
  });
  page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));

  await page.goto(`${url}/#/start?procedure=noise`);
  await page.waitForSelector('#banner:not([hidden])');
  await page.waitForTimeout(300);
  beforeToken = false;
  await page.fill('#token', token);
  await page.click('#token-form button[type=submit]');
  await page.waitForSelector('#param-duration_s');
  await page.fill('#param-duration_s', '5');

  // 1. No serial: refused, the message names the field and the form marks it.
  await page.click('#start-submit');
  await page.waitForSelector('#start-error:not([hidden])');
  const message = (await page.textContent('#start-error')) || '';
  if (!/unit_serial/.test(message) || !/no identity/.test(message)) fail(`the refusal reads: ${message}`);
  if (!(await page.$('#unit-serial.invalid'))) fail('the unit serial field is not marked after the 400 naming unit_serial');
  if ((await get('/api/v1/runs')).body.runs.length !== 0) fail('a refused start left a run');
  await page.screenshot({ path: path.join(out, 's-01-refused.png'), fullPage: true });

  // 2. With the serial the run starts; the unit is known by it, linked by the request.
  await page.fill('#unit-serial', SERIAL);
  await page.click('#start-submit');
  await page.waitForFunction(() => /^#\/runs\/\d+/.test(location.hash));
  const id = Number((await page.evaluate(() => location.hash)).match(/^#\/runs\/(\d+)/)[1]);
  const unit = await get(`/api/v1/units/${SERIAL}`);
  if (unit.status !== 200) fail(`GET /api/v1/units/${SERIAL}: ${unit.status} ${JSON.stringify(unit.body)}`);
  const link = (unit.body.runs || []).find((r) => r.run_id === id);
  if (!link) fail(`unit ${SERIAL} does not list run ${id}: ${JSON.stringify(unit.body.runs)}`);
  if (link.source !== 'request') fail(`run ${id} links ${SERIAL} with source ${link.source}`);
  await page.screenshot({ path: path.join(out, 's-02-started.png'), fullPage: true });

  if (errors.length) fail(`console errors:\n${errors.join('\n')}`);
  log(`unit serial test passed: run ${id} of ${SERIAL}`);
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
