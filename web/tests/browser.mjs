// The pit-lane page in a real browser (Debian's chromium, driven by playwright-core) against a real
// pitlane-server on a free port with a temporary database: load, trim, attitude drawing, sweep
// plots, a refused request shown at its field, optimisation with workshop terms, save, history and
// diff, keyboard use. Screenshots go to --screenshots (in the build folder).
//
//   node web/tests/browser.mjs --server build/server/pitlane-server [--web DIR] [--screenshots DIR]

import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, mkdirSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';

// Said plainly when the machine lacks what the test needs (scripts/setup.sh installs both).
let chromium;
try {
  ({ chromium } = await import('playwright-core'));
} catch (e) {
  console.error(`web.browser: playwright-core is missing (run npm ci in web/): ${e.message}`);
  process.exit(1);
}

const args = Object.fromEntries(
  process.argv.slice(2).reduce((acc, a, i, all) => (a.startsWith('--') ? [...acc, [a.slice(2), all[i + 1]]] : acc), []));
const SERVER = args.server;
const SHOTS = args.screenshots ?? path.resolve('web-screenshots');
const CHROMIUM = process.env.PITLANE_CHROMIUM ?? '/usr/bin/chromium';
if (!SERVER) {
  console.error('usage: browser.mjs --server PATH [--web DIR] [--screenshots DIR]');
  process.exit(2);
}
if (!existsSync(CHROMIUM)) {
  console.error(`web.browser: no browser at ${CHROMIUM} (apt-get install chromium, or set PITLANE_CHROMIUM)`);
  process.exit(1);
}

let passed = 0;
let failed = 0;
function check(ok, what, detail = '') {
  if (ok) {
    passed++;
    console.log(`ok   ${what}`);
  } else {
    failed++;
    console.log(`FAIL ${what}${detail ? ': ' + detail : ''}`);
  }
}

const G = 9.80665;
const fmt = (v) => {
  const a = Math.abs(v);
  const s = v.toFixed(a >= 1000 ? 0 : a >= 100 ? 1 : a >= 10 ? 2 : 3);
  return /^-0(\.0*)?$/.test(s) ? s.slice(1) : s;
};

function startServer(db, extra = []) {
  const argv = ['--db', db, '--port', '0', '--threads', '8', ...extra];
  if (args.web) argv.push('--web', args.web);
  const proc = spawn(SERVER, argv, { stdio: ['ignore', 'ignore', 'pipe'] });
  let log = '';
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`the server did not start: ${log}`)), 15000);
    proc.stderr.on('data', (d) => {
      log += d;
      const m = /listening on (http:\/\/[^/\s]+)\//.exec(log);
      if (m) {
        clearTimeout(timer);
        resolve({ proc, base: m[1], log: () => log });
      }
    });
    proc.on('exit', (code) => reject(new Error(`the server exited (${code}): ${log}`)));
  });
}

async function json(base, method, route, body) {
  const res = await fetch(base + '/api/v1' + route, {
    method,
    headers: body ? { 'Content-Type': 'application/json' } : {},
    body: body ? JSON.stringify(body) : undefined,
  });
  const doc = await res.json();
  if (!res.ok) throw new Error(`${method} ${route}: ${res.status} ${JSON.stringify(doc)}`);
  return doc;
}

const t0 = Date.now();
const work = mkdtempSync(path.join(tmpdir(), 'pitlane-web-'));
mkdirSync(SHOTS, { recursive: true });
const server = await startServer(path.join(work, 'web-test.db'));
let context;
try {
  const { base } = server;
  // A second setup to compare with: the reference one with more fork preload.
  const second = await json(base, 'POST', '/vehicles/1/setups', {
    name: 'more fork support', parent_id: 1,
    values: { ...(await json(base, 'GET', '/setups/1')).values, 'fork.spring.preload': 435 },
  });
  const track = await json(base, 'GET', '/tracks/1');
  // A track with a condition that has no equilibrium: the front wheel lifts.
  const limits = await json(base, 'POST', '/tracks', {
    name: 'limits', conditions: [{ name: 'rest', speed: 0, ax: 0, ay: 0 }, { name: 'launch', speed: 20, ax: 15, ay: 0 }] });

  // The page must not be served what it should not be.
  for (const p of ['/package.json', '/node_modules/chart.js/package.json', '/../CMakeLists.txt', '/Makefile', '/cmake_install.cmake', '/CMakeFiles/'])
    check((await fetch(base + p)).status === 404, `${p} is not served`);

  context = await chromium.launchPersistentContext(path.join(work, 'profile'), {
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync'],
    viewport: { width: 1366, height: 768 },
  });
  const outside = [];
  await context.route('**/*', (route) => {
    const u = new URL(route.request().url());
    if (u.origin === base || u.protocol === 'data:') return route.continue();
    outside.push(u.href);
    return route.abort();
  });
  const page = context.pages()[0] ?? (await context.newPage());
  const consoleErrors = [];
  page.on('console', (m) => {
    // A refused request is logged by the browser itself as a failed resource; the page shows it.
    if (m.type() === 'error' && !/status of 4\d\d/.test(m.text())) consoleErrors.push(m.text());
  });
  page.on('pageerror', (e) => consoleErrors.push(e.message));
  const shot = (name, fullPage = false) => page.screenshot({ path: path.join(SHOTS, `${name}.png`), fullPage });

  // --- load and trim ------------------------------------------------------------------------------
  await page.goto(base + '/');
  await page.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
  check(await page.title() !== '', 'the page loads with a title');
  check(!(await page.isVisible('#token-form')) && !(await page.isVisible('#panel-sweep')), 'an open server asks for no token; hidden views stay hidden');
  const conds = await page.$$eval('#trim-table th.cond .cond-name', (e) => e.map((x) => x.textContent));
  check(conds.length === track.conditions.length && conds.every((c, i) => c === track.conditions[i].name),
    `the trim table has the track's ${track.conditions.length} conditions`, JSON.stringify(conds));

  await page.selectOption('#compare', String(second.id));
  await page.waitForFunction(() => document.querySelectorAll('#trim-table td.b[data-quantity]').length > 0);
  const apiA = (await json(base, 'POST', '/trim', { setup_id: 1, track_id: 1 })).trims;
  const apiB = (await json(base, 'POST', '/trim', { setup_id: second.id, track_id: 1 })).trims;
  const cells = async (row, cls) => page.$$eval(`#trim-table tr[data-row="${row}"] td.${cls}`, (e) => e.map((x) => x.textContent));
  const wbA = await cells('wheelbase', 'a'), wbB = await cells('wheelbase', 'b');
  check(wbA.length === track.conditions.length && wbA.every((s, i) => s === fmt(apiA[i].quantities.wheelbase * 1000)),
    'wheelbase [mm] of the setup matches the API at every condition', JSON.stringify(wbA));
  check(wbB.length === track.conditions.length && wbB.every((s, i) => s === fmt(apiB[i].quantities.wheelbase * 1000)),
    'the compare column shows the second setup', JSON.stringify(wbB));
  const casterA = await cells('caster', 'a');
  check(casterA.every((s, i) => s === fmt(apiA[i].quantities.caster * 180 / Math.PI)), 'caster is shown in degrees', JSON.stringify(casterA));
  const ftDelta = await cells('front_travel', 'delta');
  const expectDelta = apiA.map((a, i) => (apiB[i].quantities.front_travel - a.quantities.front_travel) * 1000);
  check(ftDelta.some((s) => Math.abs(Number(s)) > 0.5) && ftDelta.every((s, i) => Math.abs(Number(s) - expectDelta[i]) < 0.01 * Math.abs(expectDelta[i]) + 0.002),
    'the Δ column is the difference of the two setups (front travel, mm)', JSON.stringify(ftDelta));
  await shot('1-trim');

  // --- attitude drawing ---------------------------------------------------------------------------
  // From the trim table: "draw" at a braking condition opens the drawing there.
  const firstBraking = track.conditions.findIndex((c) => c.ax < 0);
  await page.click(`#trim-table button[data-draw="${firstBraking}"]`);
  await page.waitForSelector('#bike[data-drawn="true"]');
  check(await page.$eval('#tab-drawing', (t) => t.getAttribute('aria-selected')) === 'true' &&
    await page.$eval('#bike', (s) => s.dataset.condition) === track.conditions[firstBraking].name,
    'a condition\'s "draw" button opens the drawing at that condition');
  const parts = ['front-wheel', 'rear-wheel', 'front-contact', 'rear-contact', 'steering-axis', 'normal-trail', 'caster-arc', 'fork',
    'swingarm', 'shock', 'rocker', 'rod', 'chain', 'squat-line', 'transfer-line', 'cog'];
  const present = await page.$$eval('#bike-trimmed [data-part]', (e) => e.map((x) => x.dataset.part));
  const missing = parts.filter((p) => !present.includes(p));
  check(missing.length === 0, 'the drawing has wheels, contacts, steering axis, caster, normal trail, fork, swingarm, shock, linkage, chain, squat line, centre of mass', missing.join(', '));
  check(await page.$('#bike-static') !== null, 'the static attitude is drawn behind');
  const geometry = () => page.evaluate(() => {
    const fork = document.querySelector('#bike-trimmed [data-part="fork"]');
    const shock = document.querySelector('#bike-trimmed [data-part="shock"]');
    const bar = document.querySelector('#bike .scale-bar');
    const n = (e, a) => Number(e.getAttribute(a));
    return { forkTop: n(fork, 'y2'), caster: document.querySelector('[data-part="caster-label"]').textContent,
      shockLength: Math.hypot(n(shock, 'x2') - n(shock, 'x1'), n(shock, 'y2') - n(shock, 'y1')),
      pxPerMm: (n(bar, 'x2') - n(bar, 'x1')) / 100 };
  });
  const braking = await geometry();
  const brakingName = await page.$eval('#drawing-condition', (s) => s.selectedOptions[0].textContent);
  await shot('2-attitude-braking');
  const staticIndex = track.conditions.findIndex((c) => c.speed === 0 && c.ax === 0);
  await page.selectOption('#drawing-condition', String(staticIndex));
  const still = await geometry();
  const iBrake = track.conditions.findIndex((c) => c.name === brakingName);
  const expectedDrop = (apiA[staticIndex].quantities.pitch - apiA[iBrake].quantities.pitch);
  check(braking.forkTop - still.forkTop > 10, `the fork top is lower under braking (${brakingName}) than static`,
    `static ${still.forkTop}, braking ${braking.forkTop}`);
  check(braking.caster !== still.caster && braking.caster.includes(fmt(apiA[iBrake].quantities.caster * 180 / Math.PI).slice(0, 4)),
    'the caster label follows the condition', `${still.caster} / ${braking.caster}`);
  check(expectedDrop < 0, 'the API pitches the bike nose-down under braking (sanity of the comparison)');
  // To scale: the drawn shock shortens by its travel (the 100 mm bar gives the scale).
  const travel = (apiA[iBrake].quantities.rear_shock_travel - apiA[staticIndex].quantities.rear_shock_travel) * 1000;
  const drawn = (still.shockLength - braking.shockLength) / still.pxPerMm;
  check(Math.abs(drawn - travel) < 0.2, 'the drawn shock length changes by the shock travel', `drawn ${drawn.toFixed(2)} mm, trim ${travel.toFixed(2)} mm`);

  // In the turn, the bike is drawn upright in its own plane, at true lengths: the drawn shock is its
  // extended length less its travel, as it is static.
  const shockLength = (await json(base, 'GET', '/vehicles/1')).vehicle.shock.length * 1000;
  const turn = track.conditions.findIndex((c) => c.ay !== 0);
  check(turn >= 0 && Math.abs(apiA[turn].quantities.roll) > 0.3, 'the track has a leaned condition (sanity of the next check)');
  for (const i of [staticIndex, turn]) {
    await page.selectOption('#drawing-condition', String(i));
    const g = await geometry();
    const expected = shockLength - apiA[i].quantities.rear_shock_travel * 1000;
    check(Math.abs(g.shockLength / g.pxPerMm - expected) < 0.5, `the shock is drawn at its true length at ${track.conditions[i].name}`,
      `${(g.shockLength / g.pxPerMm).toFixed(2)} mm drawn, ${expected.toFixed(2)} mm`);
  }
  await shot('2b-attitude-turn');

  // --- sweep --------------------------------------------------------------------------------------
  await page.click('#tab-sweep');
  await page.waitForFunction(() => document.querySelectorAll('#sweep-charts figure.chart').length >= 7 &&
    [...document.querySelectorAll('#sweep-charts canvas')].every((c) => window.Chart?.getChart(c)), null, { timeout: 20000 });
  const charts = await page.$$eval('#sweep-charts canvas', (cs) => cs.map((c) => {
    const ch = window.Chart.getChart(c);
    return {
      q: c.parentElement.dataset.quantity,
      series: ch.data.datasets.length,
      points: ch.data.datasets.map((d) => d.data.filter((p) => p.y !== null && Number.isFinite(p.y)).length),
      width: c.width, height: c.height,
      inked: (() => { const g = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; let n = 0; for (let i = 3; i < g.length; i += 4) if (g[i]) n++; return n; })(),
    };
  }));
  const wanted = ['front_travel', 'rear_shock_travel', 'wheelbase', 'normal_trail', 'caster', 'squat_angle', 'transfer_angle'];
  check(wanted.every((q) => charts.some((c) => c.q === q)), 'the sweep plots front travel, rear shock travel, wheelbase, normal trail, caster, squat and transfer angles',
    charts.map((c) => c.q).join(','));
  check(charts.every((c) => c.series === 4 && c.points.every((n) => n >= 10)), 'each plot has a line for each of the 4 ay values, with points',
    JSON.stringify(charts.map((c) => c.points)));
  check(charts.every((c) => c.width > 200 && c.height > 120 && c.inked > 2000), 'the charts are drawn', JSON.stringify(charts.map((c) => [c.width, c.height, c.inked])));
  // Front travel rises with braking (ax < 0) in the plot's data, as in the paper's figure.
  const ft = await page.evaluate(() => {
    const c = document.querySelector('#sweep-charts figure[data-quantity="front_travel"] canvas');
    const d = window.Chart.getChart(c).data.datasets[0].data.filter((p) => p.y !== null);
    return [d[0], d[d.length - 1]];
  });
  check(ft[0].x < ft[1].x && ft[0].y > ft[1].y, 'front travel is larger under braking than under drive', JSON.stringify(ft));
  await shot('3-sweep');

  // A refused sweep: the server's message next to the field it names.
  await page.fill('#sweep-speed', '-20');
  await page.click('#run-sweep');
  await page.waitForSelector('#sweep-speed[aria-invalid="true"]');
  const speedError = await page.evaluate(() => {
    const input = document.getElementById('sweep-speed');
    const id = input.getAttribute('aria-describedby');
    const note = document.getElementById(id);
    return { text: note?.textContent, nextToField: note?.previousElementSibling === input.closest('label') };
  });
  check(/negative/.test(speedError.text ?? '') && speedError.nextToField, 'a refused speed is explained next to the speed field', JSON.stringify(speedError));
  await shot('4-sweep-error');
  await page.fill('#sweep-speed', '144');
  await page.click('#run-sweep');
  await page.waitForFunction(() => !document.querySelector('#sweep-speed[aria-invalid]'));
  check(await page.$('#sweep-form .field-error') === null, 'the message goes once the value is right');

  // --- optimize -----------------------------------------------------------------------------------
  await page.click('#tab-optimize');
  await page.selectOption('#setup', '1');
  await page.waitForFunction(() => document.querySelectorAll('#opt-independents-table tbody tr').length > 0);
  // Bounds outside the adjustable's range: refused by the server, said at the bound.
  const preloadRow = '#opt-independents-table tr[data-path="fork.spring.preload"]';
  await page.fill(`${preloadRow} input[id$="-max"]`, '5000');
  await page.click('#run-optimize');
  await page.waitForSelector(`${preloadRow} [aria-invalid="true"]`);
  const boundError = await page.$eval(`${preloadRow} .field-error`, (e) => e.textContent);
  check(/range/.test(boundError), 'an out-of-range bound is explained in its row', boundError);
  await shot('5-optimize-error');
  await page.fill(`${preloadRow} input[id$="-max"]`, '2000');
  // Like the paper's case 1: 4 mm more normal trail under braking, with fork preload and position.
  // A target of our own (typed in mm); the track's targets are left out.
  for (const box of await page.$$('#opt-targets-body input[type="checkbox"]')) await box.setChecked(false);
  await page.click('#opt-add-target');
  const brakeName = track.conditions[iBrake].name;
  const goal = apiA[iBrake].quantities.normal_trail * 1000 + 4;
  const added = (await page.$$('#opt-targets-body tr')).at(-1);
  await (await added.$('select[id$="-cond"]')).selectOption(brakeName);
  await (await added.$('select[id$="-qty"]')).selectOption('normal_trail');
  await (await added.$('input[id$="-value"]')).fill(goal.toFixed(2));
  for (const p of ['fork.spring.preload', 'fork.offset_z', 'shock.spring.preload'])
    await page.setChecked(`#opt-independents-table tr[data-path="${p}"] input[type="checkbox"]`, p !== 'shock.spring.preload');
  const optimizeReply = page.waitForResponse((r) => /\/optimize$/.test(new URL(r.url()).pathname) && r.request().method() === 'POST');
  await page.click('#run-optimize');
  const apiOptimized = await (await optimizeReply).json();
  await page.waitForSelector('#optimize-result:not([hidden])', { timeout: 20000 });
  const status = await page.$eval('#opt-summary', (e) => e.dataset.status);
  check(status === 'optimal', 'the optimisation reaches the target', status);
  const changes = await page.$$eval('#opt-changes tbody tr', (rs) => rs.map((r) => ({
    path: r.dataset.path, after: r.querySelector('td.after').textContent, workshop: r.querySelector('td.workshop').textContent })));
  const preload = changes.find((c) => c.path === 'fork.spring.preload');
  const clamps = changes.find((c) => c.path === 'fork.offset_z');
  check(/^[+-]\d+\.\d mm of preload at \d+\.\d N\/mm$/.test(preload?.workshop ?? ''), 'the preload change is said in mm at the spring rate', preload?.workshop);
  check(/^fork \d+\.\d mm (higher|lower) in the clamps/.test(clamps?.workshop ?? ''), 'the fork position is said as higher or lower in the clamps', clamps?.workshop);
  const achieved = await page.$eval('#opt-measures tbody tr td.after', (e) => Number(e.textContent));
  check(Math.abs(achieved - Number(goal.toFixed(2))) < 0.05, `the normal trail after is the ${goal.toFixed(2)} mm target`, String(achieved));
  const effects = await page.$$eval('#opt-effects tr[data-row="normal_trail"] td:not(.unit)', (e) => e.map((x) => x.textContent));
  check(effects.length === track.conditions.length && effects.some((t) => t.includes('→')),
    'the side effects at every condition are shown before → after', JSON.stringify(effects));
  // Sensitivities: one row per target and adjustable, the API's d(target)/d(adjustable) in display
  // units (normal trail in mm per N of preload, per mm of fork position).
  const sens = await page.$$eval('#opt-sensitivities tbody tr', (rs) => rs.map((r) => ({
    path: r.dataset.path, quantity: r.dataset.quantity, value: Number(r.querySelector('td.value').textContent),
    unit: r.querySelector('td.unit').textContent })));
  check(sens.length === apiOptimized.sensitivities.length && sens.length === 2, 'a sensitivity per target and adjustable', JSON.stringify(sens));
  const perUnit = { 'fork.spring.preload': 1, 'fork.offset_z': 1e-3 };  // display unit in SI: N, mm
  const sensOk = apiOptimized.sensitivities.every((s) => {
    const shown = sens.find((x) => x.path === s.path && x.quantity === s.quantity);
    const expected = s.value * 1000 * perUnit[s.path];  // normal trail in mm
    return shown && shown.unit === 'mm' && Math.abs(shown.value - expected) <= 5e-3 * Math.abs(expected);
  });
  check(sensOk, 'the sensitivities are the API\'s, in mm per unit of each adjustable', JSON.stringify({ sens, api: apiOptimized.sensitivities }));
  await shot('6-optimize');

  await page.fill('#save-name', 'T1 braking trail (web test)');
  await page.click('#save-setup');
  await page.waitForSelector('#save-result[data-saved-id]');
  const savedId = Number(await page.$eval('#save-result', (e) => e.dataset.savedId));
  const saved = await json(base, 'GET', `/setups/${savedId}`);
  check(saved.parent_id === 1 && saved.name === 'T1 braking trail (web test)', 'the saved setup exists with the base as its parent', JSON.stringify(saved));
  check(Math.abs(saved.values['fork.offset_z'] * 1000 - Number(clamps.after)) < 0.05 &&
    Math.abs(saved.values['fork.spring.preload'] - Number(preload.after)) < 0.5, 'it holds the settable values shown', JSON.stringify(saved.values));
  const trimSaved = (await json(base, 'POST', '/trim', { setup_id: savedId, track_id: 1 })).trims;
  check(Math.abs(trimSaved.find((t) => t.condition.name === brakeName).quantities.normal_trail * 1000 - Number(goal.toFixed(2))) < 0.1,
    'trimmed by the API, the saved setup has the target normal trail');
  check(await page.$eval('#setup', (s) => s.value) === String(savedId), 'the new setup becomes the current one');

  // Limits and holds: a ceiling on the braking normal trail 2 mm under the target (so the target
  // cannot be reached and the closest setup sits on the ceiling) and the static front travel held.
  await page.click('#opt-add-limit');
  const limitTr = (await page.$$('#opt-limits-body tr')).at(-1);
  await (await limitTr.$('select[id$="-cond"]')).selectOption(brakeName);
  await (await limitTr.$('select[id$="-qty"]')).selectOption('normal_trail');
  const ceiling = Number(goal.toFixed(2)) - 2;
  await (await limitTr.$('input[id$="-max"]')).fill(ceiling.toFixed(2));
  await page.click('#opt-add-hold');
  const holdTr = (await page.$$('#opt-holds-body tr')).at(-1);
  const staticName = track.conditions.find((c) => c.speed === 0).name;
  await (await holdTr.$('select[id$="-cond"]')).selectOption(staticName);
  await (await holdTr.$('select[id$="-qty"]')).selectOption('front_travel');
  const limitedReply = page.waitForResponse((r) => /\/optimize$/.test(new URL(r.url()).pathname) && r.request().method() === 'POST');
  await page.click('#run-optimize');
  const limitedResponse = await limitedReply;
  const limitedRequest = limitedResponse.request().postDataJSON();
  const limited = await limitedResponse.json();
  await page.waitForFunction(() => document.querySelectorAll('#opt-measures tbody tr').length === 3);
  check(limitedRequest.constraints?.length === 1 && Math.abs(limitedRequest.constraints[0].max - ceiling / 1000) < 1e-9 &&
    limitedRequest.hold?.length === 1 && limitedRequest.hold[0].quantity === 'front_travel' && limitedRequest.hold[0].condition === staticName,
    'the limit (in m) and the hold are sent with the request', JSON.stringify({ constraints: limitedRequest.constraints, hold: limitedRequest.hold }));
  const measured = await page.$$eval('#opt-measures tbody tr', (rs) => rs.map((r) => ({
    cls: r.className, before: Number(r.querySelector('td:nth-of-type(2)').textContent), after: Number(r.querySelector('td.after').textContent) })));
  check(limited.status === 'targets_unreachable' && await page.$eval('#opt-summary', (e) => e.dataset.status) === 'targets_unreachable',
    'a limit under the target makes it unreachable, and the page says so', limited.status);
  // The continuous optimum sits on the limit and keeps the hold exactly; the settable values (the
  // hardware's steps, all three adjustables here, nothing continuous left to make up) respect the
  // limit and keep the held travel to within what those steps allow.
  check(measured[0].cls === 'unmet' && measured[1].cls === 'met' && measured[1].after <= ceiling + 0.01 &&
    Math.abs(measured[2].after - measured[2].before) < 0.05,
    'the settable setup respects the limit and keeps the held travel to a step', JSON.stringify(measured));
  const [lc, lh] = [limited.constraints[0], limited.holds[0]];
  check(Math.abs(lc.achieved_continuous * 1000 - ceiling) < 1e-3 && Math.abs(lh.achieved_continuous - lh.initial) < 1e-6 &&
    lc.achieved * 1000 <= ceiling + 1e-3 && Math.abs(measured[2].after - lh.achieved * 1000) < 0.01,
    'the API agrees: the continuous optimum on the limit with the hold kept, the page shows the settable one', JSON.stringify({ lc, lh }));
  await shot('6b-optimize-limits');

  // --- history and diff ---------------------------------------------------------------------------
  await page.click('#tab-history');
  await page.waitForFunction((id) => document.querySelector('#history-list li')?.dataset.setup === String(id), savedId);
  const history = await page.$$eval('#history-list li', (l) => l.map((x) => x.dataset.setup));
  check(history.join(',') === `${savedId},1`, 'the history is the new setup then its parent', history.join(','));
  await page.waitForSelector('#diff-table tbody tr[data-path]');
  const diffPaths = await page.$$eval('#diff-table tbody tr[data-path]', (r) => r.map((x) => x.dataset.path));
  const apiDiff = await json(base, 'GET', `/setups/1/diff/${savedId}`);
  check(diffPaths.join(',') === apiDiff.differences.map((d) => d.path).join(',') && diffPaths.includes('fork.offset_z'),
    'the diff lists the changed values', diffPaths.join(','));
  await shot('7-history');

  // --- a condition without equilibrium ---------------------------------------------------------------
  await page.click('#tab-trim');
  await page.selectOption('#track', String(limits.id));
  await page.waitForFunction(() => document.querySelector('#trim-table th.cond .cond-name')?.textContent === 'rest');
  const launch = await page.$$eval('#trim-table tr[data-row="wheelbase"] td.failed', (e) => e.map((x) => x.textContent));
  const flags = await page.$eval('#trim-flags', (e) => e.textContent).catch(() => '');
  check(launch.length >= 1 && launch.every((t) => t === 'wheelie') && /launch: .*front/i.test(flags),
    'a condition without equilibrium says why, in words (wheelie, where the limit lies)', `${JSON.stringify(launch)} ${flags}`);
  await shot('8-trim-wheelie', true);
  await page.selectOption('#track', '1');

  // --- keyboard and labels ------------------------------------------------------------------------
  await page.focus('#tab-history');
  await page.keyboard.press('ArrowLeft');
  check(await page.$eval('#tab-optimize', (t) => t.getAttribute('aria-selected')) === 'true' &&
    await page.evaluate(() => document.activeElement.id) === 'tab-optimize', 'the tabs move with the arrow keys');
  const unlabelled = await page.$$eval('input, select, button', (els) => els.filter((e) => {
    if (e.closest('[hidden]')) return false;
    const named = e.labels?.length || e.getAttribute('aria-label') || e.getAttribute('aria-labelledby') || (e.tagName === 'BUTTON' && e.textContent.trim());
    return !named;
  }).map((e) => e.id || e.outerHTML.slice(0, 60)));
  check(unlabelled.length === 0, 'every control has a label', unlabelled.join(' | '));
  const clickableDivs = await page.$$eval('div[onclick], span[onclick], div[role="button"]', (e) => e.length);
  check(clickableDivs === 0, 'buttons are buttons');

  check(consoleErrors.length === 0, 'no console errors', consoleErrors.join(' | '));
  check(outside.length === 0, 'nothing is fetched from outside the server', outside.join(' '));

  // --- a team server (--tokens): the page asks for a token, then works with it ----------------------
  const made = spawnSync(SERVER, ['--new-token', 'pit', '--role', 'engineer'], { encoding: 'utf8' });
  const token = /\(engineer\): ([0-9a-f]{64})/.exec(made.stderr)?.[1];
  writeFileSync(path.join(work, 'tokens.txt'), made.stdout);
  const team = await startServer(path.join(work, 'team.db'), ['--tokens', path.join(work, 'tokens.txt')]);
  try {
    await context.unroute('**/*');
    const tp = await context.newPage();
    await tp.goto(team.base + '/');
    await tp.waitForSelector('#token-form:not([hidden])');
    check(/401|token|Unauthorized|authori/i.test(await tp.$eval('#trim-error', (e) => e.textContent)), 'without a token the page says so and asks for one');
    await tp.fill('#token', token ?? '');
    await tp.click('#token-form button');
    await tp.waitForSelector('body[data-ready="true"]', { timeout: 15000 });
    check((await tp.$$('#trim-table td[data-quantity="wheelbase"]')).length === track.conditions.length, 'with the token the page trims on the team server');
    await tp.close();
  } finally {
    team.proc.kill('SIGTERM');
    await new Promise((r) => (team.proc.exitCode !== null ? r() : team.proc.on('exit', r)));
  }
} catch (e) {
  check(false, 'the test ran to its end', e.stack || String(e));
} finally {
  await context?.close().catch(() => {});
  server.proc.kill('SIGTERM');
  await new Promise((r) => (server.proc.exitCode !== null ? r() : server.proc.on('exit', r)));
  rmSync(work, { recursive: true, force: true });
}
console.log(`web.browser: ${passed} passed, ${failed} failed (${((Date.now() - t0) / 1000).toFixed(1)} s); screenshots in ${SHOTS}`);
process.exit(failed ? 1 : 0);
